"""Cost of one evaluation of the nonlinear equations of motion (for the record; no test).

Usage: ``python benchmarks/derivatives.py``
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

from bicycle import BenchmarkParameters, model


def median_us(fn: Callable[[], object], repeat: int = 25, number: int = 400) -> float:
    """Median over ``repeat`` batches of the mean time of one call, in microseconds."""
    batches = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        batches.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(batches)


def main() -> None:
    """Print the timings."""
    p = BenchmarkParameters.benchmark()
    s = model.initial_state(p, speed=5.0, roll=0.3, steer=0.2, roll_rate=0.5, steer_rate=-0.4)
    wh = model.whipple(p)
    y = model.to_reduced(s)
    rhs = model.reduced_rhs(wh)
    rows = [
        ("bicycle.model.derivatives(params, state)", lambda: model.derivatives(p, s)),
        ("Whipple.accelerations (numeric core)",
         lambda: wh.accelerations(s.roll, s.pitch, s.steer, s.roll_rate, s.steer_rate,
                                  s.rear_wheel_rate)),
        ("Whipple.pitch (Newton from 0)", lambda: wh.pitch(s.roll, s.steer)),
        ("ODE right-hand side (pitch solve + accelerations)", lambda: rhs(0.0, y)),
    ]
    print(f"{'call':52s} median [us]")
    for name, fn in rows:
        print(f"{name:52s} {median_us(fn):8.1f}")


if __name__ == "__main__":
    main()
