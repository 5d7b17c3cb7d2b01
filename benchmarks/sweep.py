"""Wall time of 100 lane-change cases on a local Dask cluster with 1 and with 2 workers.

Usage: ``python benchmarks/sweep.py [--cases 100] [--ssp dist/BicycleRider.ssp]``.  The
cases are the bundled lane change (10 s at 10 ms) over 100 speeds from 3 to 7 m/s
(the rider's target speed tied to it).  Prints, per worker count, the wall time
of the whole sweep (the cluster's start included), the cases per second and the
speed-up.  For the record; no test asserts timings.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cosim.sweep import parse_sweep, run_cases

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=100)
    parser.add_argument("--ssp", type=Path, default=ROOT / "dist" / "BicycleRider.ssp")
    args = parser.parse_args()
    sweep = parse_sweep({"scenario": "lane-change",
                         "axes": {"bicycle.speed_start": {"from": 3.0, "to": 7.0, "num": args.cases}},
                         "ties": {"rider.targetSpeed": "bicycle.speed_start"}},
                        "bench", "benchmarks/sweep.py")
    times = {}
    for workers in (1, 2):
        start = time.perf_counter()
        rows = run_cases(sweep, args.ssp, workers=workers)
        times[workers] = time.perf_counter() - start
        statuses = {r["status"] for r in rows}
        print(f"{workers} worker{'s' if workers > 1 else ''}: {len(rows)} cases in {times[workers]:.1f} s, "
              f"{len(rows) / times[workers]:.2f} cases/s (statuses: {', '.join(sorted(statuses))})")
    print(f"speed-up with 2 workers: {times[1] / times[2]:.2f}x")


if __name__ == "__main__":
    main()
