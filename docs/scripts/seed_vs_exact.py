"""Print the markdown table of docs/seed-vs-exact.md: the seed model against the exact model.

Usage::

    .venv/bin/python docs/scripts/seed_vs_exact.py

The bicycle is the paper's example (``FrosaliRicciParameters.paper_example``:
l = 1.02 m, h = 0.3 m, its masses and inertias) with zero caster, no fork
offset and both wheels 0.3 m, so zero trail.  At each roll and steer angle the
bicycle runs at 4 m/s with zero roll and steer rates and no inputs.  The exact
model (``bicycle.model``) has its pitch from the holonomic constraint; the seed
model (``bicycle.seed_model``) has none.
"""

from __future__ import annotations

import dataclasses
import math

from bicycle import FrosaliRicciParameters, model, seed_model

SPEED = 4.0  # m/s
ROLLS = (0.1, 0.3, 0.5)  # rad
STEERS = (0.1, 0.3, 0.5)  # rad


def zero_caster_bicycle() -> FrosaliRicciParameters:
    """The paper's example with eps = 0, d = 0 and R = Rf = 0.3 m."""
    return dataclasses.replace(FrosaliRicciParameters.paper_example(), R=0.3, Rf=0.3, eps=0.0, d=0.0)


def compare(params: FrosaliRicciParameters, roll: float, steer: float,
            speed: float = SPEED) -> dict[str, float]:
    """Exact pitch, yaw-rate ratio and the accelerations of both models at one state."""
    bench = params.to_benchmark()
    exact = model.initial_state(bench, speed=speed, roll=roll, steer=steer)
    _, acc_exact = model.accelerations(bench, exact)
    yaw_exact = model.derivatives(bench, exact).yaw
    seed_state = seed_model.SeedState(roll=roll, steer=steer, rear_wheel_rate=speed / params.R)
    _, acc_seed = seed_model.accelerations(params, seed_state)
    return {
        "pitch": exact.pitch,
        "yaw_ratio": yaw_exact / (speed * math.tan(steer) / params.l),
        "roll_exact": acc_exact[0], "roll_seed": acc_seed[0],
        "steer_exact": acc_exact[1], "steer_seed": acc_seed[1],
        "forward_exact": bench.rR * (acc_exact[2] + acc_exact[4]),
        "forward_seed": params.R * acc_seed[2],
    }


def table(params: FrosaliRicciParameters) -> str:
    """The markdown table."""
    lines = [
        "| roll [rad] | steer [rad] | exact pitch [mrad] | exact yaw rate / (v tan ψ / l) "
        "| roll acc. exact / seed [rad/s²] | Δ roll acc. | steer acc. exact / seed [rad/s²] "
        "| Δ steer acc. | forward acc. exact / seed [m/s²] |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for roll in ROLLS:
        for steer in STEERS:
            c = compare(params, roll, steer)
            lines.append(
                f"| {roll:.1f} | {steer:.1f} | {c['pitch'] * 1e3:.3f} | {c['yaw_ratio']:.4f} "
                f"| {c['roll_exact']:.3f} / {c['roll_seed']:.3f} "
                f"| {c['roll_exact'] - c['roll_seed']:+.3f} "
                f"| {c['steer_exact']:.2f} / {c['steer_seed']:.2f} "
                f"| {c['steer_exact'] - c['steer_seed']:+.2f} "
                f"| {c['forward_exact']:.4f} / {c['forward_seed']:.4f} |")
    return "\n".join(lines)


def main() -> int:
    """Print the table."""
    print(table(zero_caster_bicycle()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
