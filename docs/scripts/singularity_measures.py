"""Which measure of the rolling constraints' closeness to singular predicts the dependent speeds best.

Usage: ``python docs/scripts/singularity_measures.py [--grid 41]``.  For the
benchmark bicycle (and lambda = 1.5), over a grid of roll and steer in the
configuration domain (pitch solved), it computes three measures of the
dependent-speed block A_d of the rolling constraints, each scaled by its
upright value:

* ``det``: det A_d (the event function of docs/falls.md);
* ``sigma``: the smallest singular value of A_d;
* ``rcond``: the reciprocal condition number of A_d;

and the quantity a fall event must foresee: the gain of the dependent speeds
(yaw rate, pitch rate, front wheel rate) per unit independent speed, the
2-norm of ``C = -A_d^-1 A_i``.  It prints the correlation of log(gain) with
log(|measure|) for each (the closer to -1, the better the measure predicts
how large the speeds become), and the table of docs/falls.md.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from bicycle import BenchmarkParameters, model
from bicycle.eom import PitchError, Whipple


def block(wh: Whipple, roll: float, steer: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_d, C) at a configuration (pitch solved)."""
    pitch = wh.pitch(roll, steer)
    a = np.array(wh.gen.constraint(roll, pitch, steer, wh.k), dtype=float).reshape(3, 6)
    a_d = a[:, 3:6]
    c = np.array(wh._speed_map(roll, pitch, steer)[1], dtype=float).reshape(3, 3)  # noqa: SLF001
    return a_d, c


def measures(a_d: np.ndarray) -> tuple[float, float, float]:
    """(det, smallest singular value, reciprocal condition number) of A_d."""
    s = np.linalg.svd(a_d, compute_uv=False)
    return float(np.linalg.det(a_d)), float(s[-1]), float(s[-1] / s[0])


def survey(params: BenchmarkParameters, n: int) -> None:
    """Print the correlations for one bicycle."""
    wh = model.whipple(params, "python")
    upright = measures(block(wh, 0.0, 0.0)[0])
    rows = []
    for roll in np.linspace(0.0, 1.55, n):
        for steer in np.linspace(0.0, 1.55, n):
            try:
                a_d, c = block(wh, float(roll), float(steer))
            except (PitchError, ZeroDivisionError):
                continue
            m = measures(a_d)
            gain = float(np.linalg.norm(c, 2))
            if math.isfinite(gain) and all(v != 0.0 for v in m):
                rows.append((*(abs(v / u) for v, u in zip(m, upright)), gain))
    data = np.log(np.array(rows))
    print(f"lambda = {params.lam:.4g}: {len(rows)} configurations with a pitch solution")
    for i, name in enumerate(("det", "sigma", "rcond")):
        r = np.corrcoef(data[:, i], data[:, 3])[0, 1]
        print(f"  correlation of log(gain) with log|{name}|: {r:+.3f}")


def table(params: BenchmarkParameters) -> None:
    """docs/falls.md's table: det ratio / smallest-singular-value ratio."""
    wh = model.whipple(params, "python")
    upright = measures(block(wh, 0.0, 0.0)[0])
    steers = (0.0, 0.5, 1.0, 1.2, 1.4, 1.55)
    print("| roll \\ steer [rad] | " + " | ".join(f"{s:g}" for s in steers) + " |")
    print("|---" * (len(steers) + 1) + "|")
    for roll in (0.0, 0.5, 1.0, 1.2):
        cells = []
        for steer in steers:
            m = measures(block(wh, roll, steer)[0])
            cells.append(f"{m[0] / upright[0]:.3f} / {m[1] / upright[1]:.3f}")
        print(f"| {roll:g} | " + " | ".join(cells) + " |")


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=41, help="points per axis of the roll-steer grid")
    n = parser.parse_args().grid
    benchmark = BenchmarkParameters.benchmark()
    survey(benchmark, n)
    survey(benchmark.replace(lam=1.5), n)
    table(benchmark)


if __name__ == "__main__":
    main()
