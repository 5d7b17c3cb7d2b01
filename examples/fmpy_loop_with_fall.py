"""Your own controller as a Python loop on fmpy's FMU2Slave, and what to do when the bicycle falls.

Usage::

    python examples/fmpy_loop_with_fall.py [BICYCLE_FMU] [--let-go 4.0] [--csv ride.csv]

A "steer into the fall" law balances the benchmark bicycle at 3 m/s (below
its weave speed, where it cannot balance itself); at ``--let-go`` seconds
the controller lets go and the bicycle falls.  The fall is how a Bicycle.fmu
run ends: ``fmi2DoStep`` returns fmi2Discard (fmpy raises FMICallException),
``fallen`` is true, the outputs hold the state at the fall instant, and
``fmi2LastSuccessfulTime`` is that instant.  The loop keeps its rows.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime

from cosim.system.dist import find_fmu

OUT = ["roll", "rollRate", "steer", "steerRate", "speed"]


def steer_into_the_fall(roll: float, roll_rate: float, steer: float, steer_rate: float) -> float:
    """Steer torque [N m]: turn the front wheel towards the lean (roll and steer positive left)."""
    return 60.0 * roll + 20.0 * roll_rate - 10.0 * steer - 1.0 * steer_rate


def main(argv: list[str] | None = None) -> int:
    """Ride, let go, fall; write the rows and say when and how the run ended."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu", nargs="?", type=Path, help="Bicycle.fmu (default: as bicycle-cosim finds it)")
    parser.add_argument("--let-go", type=float, default=4.0, help="when the controller stops [s]")
    parser.add_argument("--csv", type=Path, default=Path("ride.csv"))
    args = parser.parse_args(argv)
    fmu_path = args.fmu or find_fmu("Bicycle.fmu")  # ./dist, else the user's cache (built there once)

    md = read_model_description(fmu_path)
    ref = {v.name: v.valueReference for v in md.modelVariables}
    bike = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu_path), instanceName="bicycle",
                     modelIdentifier=md.coSimulation.modelIdentifier)
    bike.instantiate()
    bike.setupExperiment(startTime=0.0)
    bike.setReal([ref["speed_start"], ref["rollRate_start"]], [3.0, 0.2])
    bike.enterInitializationMode()
    bike.exitInitializationMode()
    h, rows = 0.01, []
    try:
        for k in range(2000):  # 20 s at most
            t = k * h  # not t += h: no drift from the communication points
            roll, roll_rate, steer, steer_rate, speed = bike.getReal([ref[n] for n in OUT])
            torque = steer_into_the_fall(roll, roll_rate, steer, steer_rate) if t < args.let_go else 0.0
            rows.append((t, roll, steer, speed, torque))
            bike.setReal([ref["steerTorque"]], [torque])
            bike.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    except FMICallException as err:  # fmi2Discard (a fall), or fmi2Error / fmi2Fatal
        if not bike.getBoolean([ref["fallen"]])[0]:
            raise  # not a fall: the FMU's logged message says what
        end = bike.getRealStatus(fmi2LastSuccessfulTime)  # the fall instant; the outputs hold it
        roll, steer, speed = bike.getReal([ref["roll"], ref["steer"], ref["speed"]])
        rows.append((end, roll, steer, speed, 0.0))
        print(f"the bicycle fell at t = {end:.6f} s (roll {roll:.4f} rad; fmpy: {err})")
    bike.terminate()
    bike.freeInstance()
    with args.csv.open("w", newline="") as f:
        csv.writer(f).writerows([("time", "roll", "steer", "speed", "steerTorque"), *rows])
    print(f"{len(rows)} rows in {args.csv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
