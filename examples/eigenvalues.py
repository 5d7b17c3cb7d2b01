"""Linearize the bicycle about upright, straight running and plot its eigenvalues against speed.

Usage::

    python examples/eigenvalues.py [--out eigenvalues.png]

Uses the physics package alone (no FMU): ``bicycle.linear.eigenvalues`` for
the benchmark bicycle of Meijaard et al. (2007) from 0 to 10 m/s, and the
weave and capsize speeds that bound its self-stable range (Table 2: 4.29 and
6.02 m/s).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from bicycle import BenchmarkParameters, linear
from matplotlib.figure import Figure


def main(argv: list[str] | None = None) -> int:
    """Compute, plot and print the weave and capsize speeds."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("eigenvalues.png"))
    args = parser.parse_args(argv)

    params = BenchmarkParameters.benchmark()
    speeds = np.linspace(0.0, 10.0, 201)
    roots = np.array([np.sort_complex(linear.eigenvalues(params, v)) for v in speeds])
    weave, capsize = linear.weave_speed(params), linear.capsize_speed(params)

    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    ax.plot(speeds, roots.real, "k.", markersize=2)
    ax.plot(speeds, np.abs(roots.imag), ".", color="tab:blue", markersize=1.5)
    ax.axvspan(weave, capsize, color="tab:green", alpha=0.15, label="self-stable")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set(xlabel="speed v [m/s]", ylabel="eigenvalue [1/s]", ylim=(-10, 10),
           title="benchmark bicycle: real parts (black), |imaginary| (blue)")
    ax.legend(loc="lower left")
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"weave speed {weave:.6f} m/s, capsize speed {capsize:.6f} m/s; plot {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
