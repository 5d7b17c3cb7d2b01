"""The bicycle and the rider co-simulated by hand on fmpy's FMU2Slave: what ``cosim`` does, in short.

Usage::

    python examples/cosim_by_hand.py [BICYCLE_FMU] [RIDER_FMU] [--csv lane_change.csv]

The FMUs default to those bicycle-cosim finds (``./dist``, else the user's
cache, built there once: :func:`cosim.system.dist.find_fmu`).

Gauss-Seidel at 10 ms: each step the bicycle advances with the rider's
torques, then the rider with the bicycle's new outputs.  The scenario is
``cosim``'s ``lane-change`` (3.5 m to the left at 5 m/s from t = 1 s), so
the rows equal ``python -m cosim run lane-change``'s.
"""

from __future__ import annotations

import argparse
import csv
import shutil
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.system.dist import find_fmu

SENSED = ["x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed"]  # bicycle -> rider
DRIVEN = ["steerTorque", "driveTorque"]                                         # rider -> bicycle


def open_fmu(path: Path, name: str, start: dict[str, float]) -> tuple[FMU2Slave, dict[str, int], str]:
    """Instantiate ``path`` into Initialization Mode with these start values; its references by name."""
    md = read_model_description(path)
    folder = extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=10.0)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setReal([refs[k] for k in start], list(start.values()))
    fmu.enterInitializationMode()
    return fmu, refs, folder


def main(argv: list[str] | None = None) -> int:
    """Run the lane change for 10 s and write time, x, y, roll and steer as CSV."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bicycle", nargs="?", type=Path, help="Bicycle.fmu (default: as bicycle-cosim finds)")
    parser.add_argument("rider", nargs="?", type=Path, help="Rider.fmu (default: as bicycle-cosim finds)")
    parser.add_argument("--csv", type=Path, default=Path("lane_change.csv"))
    args = parser.parse_args(argv)
    args.bicycle = args.bicycle or find_fmu("Bicycle.fmu")
    args.rider = args.rider or find_fmu("Rider.fmu")

    bike, b, b_dir = open_fmu(args.bicycle, "bicycle", {"speed_start": 5.0})
    rider, r, r_dir = open_fmu(args.rider, "rider", {"targetSpeed": 5.0, "laneOffset": 3.5,
                                                     "maneuverStart": 1.0})
    rider.setInteger([r["maneuver"]], [1])

    def bike_to_rider() -> None:
        rider.setReal([r[n] for n in SENSED], bike.getReal([b[n] for n in SENSED]))

    def rider_to_bike() -> None:
        bike.setReal([b[n] for n in DRIVEN], rider.getReal([r[n] for n in DRIVEN]))

    bike.exitInitializationMode()  # the bicycle first: its outputs do not depend on its inputs
    bike_to_rider()
    rider.exitInitializationMode()
    rider_to_bike()
    t, h, rows = 0.0, 0.01, []
    recorded = [b[n] for n in ("x", "y", "roll", "steer")]
    rows.append([t, *bike.getReal(recorded)])
    for k in range(1000):
        bike.doStep(t, h)
        bike_to_rider()
        rider.doStep(t, h)
        rider_to_bike()
        t = (k + 1) * h
        rows.append([t, *bike.getReal(recorded)])
    for fmu, folder in ((bike, b_dir), (rider, r_dir)):
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)

    with args.csv.open("w", newline="") as f:
        csv.writer(f).writerows([["time", "x", "y", "roll", "steer"], *rows])
    print(f"y = {rows[-1][2]:.3f} m at t = {rows[-1][0]:.2f} s; results {args.csv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
