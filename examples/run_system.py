"""The system package (both FMUs, connected) run from Python with the ``cosim`` API, one parameter changed.

Usage::

    python examples/run_system.py [SSP] [--out results/example] [--roll-scale 0.05]

SSP defaults to the scenario's system as bicycle-cosim finds it
(``./dist/BicycleRider.ssp``, else the user's cache, built there once).
Runs the bundled ``lane-change`` scenario twice, as it is and with the rider's LQR roll weight changed
(``rider.lqrRollScale``), and compares how far each deviates from the lane.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from cosim.run import run_scenario


def main(argv: list[str] | None = None) -> int:
    """Run both lane changes and print the peak roll and the final lateral position of each."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ssp", nargs="?", type=Path, help="system package (default: as bicycle-cosim finds)")
    parser.add_argument("--out", type=Path, default=Path("results/example"))
    parser.add_argument("--roll-scale", type=float, default=0.05,
                        help="the changed rider.lqrRollScale [rad] (default 0.05; the FMU's is 0.1)")
    args = parser.parse_args(argv)

    for label, overrides in (("as bundled", []), ("changed", [f"rider.lqrRollScale={args.roll_scale}"])):
        result, files = run_scenario("lane-change", ssp=args.ssp, set=overrides,
                                     out=args.out / label.split()[0], plot=False)
        roll, y = result.series("bicycle.roll"), result.series("bicycle.y")
        print(f"{label:>10}: {result.status}, peak roll {np.abs(roll).max():.4f} rad, "
              f"y = {y[-1]:.3f} m at t = {result.t[-1]:.2f} s ({files.csv})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
