"""Wall time of the slowest fmi2DoStep while Bicycle.fmu falls: every step returns within a second.

Usage: ``python benchmarks/fall_steps.py [--fmu dist/Bicycle.fmu]``.  Releases
the bicycle through fmpy at roll_start ±0.8, ±1.0, ±1.2 and ±1.5 rad (rollLimit
pi/2) at 0.5, 2, 5 and 8 m/s, for the benchmark bicycle and with lambda = 1.5,
and steps 10 ms until it falls (fmi2Discard) or 6 s pass.  Prints, per set,
the slowest step and the fall status of every release.  For the record; the
tests count right-hand-side evaluations per step instead (tests/test_falls.py).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from _slave import initialized  # noqa: E402

ROLLS = (0.8, -0.8, 1.0, -1.0, 1.2, -1.2, 1.5, -1.5)
SPEEDS = (0.5, 2.0, 5.0, 8.0)
H = 0.01
HORIZON = 6.0


def release(md, folder: str, starts: dict[str, float]) -> tuple[float, str, float]:  # noqa: ANN001
    """(slowest step [s], how it ended, end time) of one release."""
    fmu = initialized(md, folder, starts, quiet=True)
    fallen = {v.name: v.valueReference for v in md.modelVariables}["fallen"]
    slowest, how, t = 0.0, "rode to the horizon", 0.0
    try:
        for k in range(round(HORIZON / H)):
            begin = time.perf_counter()
            try:
                fmu.doStep(k * H, H)
            except FMICallException as err:
                slowest = max(slowest, time.perf_counter() - begin)
                t = fmu.getRealStatus(2)  # fmi2LastSuccessfulTime
                fell = err.status == fmi2Discard and fmu.getBoolean([fallen])[0]
                how = "fell" if fell else f"status {err.status}, not fallen"
                break
            slowest = max(slowest, time.perf_counter() - begin)
            t = (k + 1) * H
    finally:
        fmu.terminate()
        fmu.freeInstance()
    return slowest, how, t


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", type=Path, default=ROOT / "dist" / "Bicycle.fmu")
    fmu_path = parser.parse_args().fmu
    md = read_model_description(str(fmu_path))
    with tempfile.TemporaryDirectory() as tmp:
        folder = extract(str(fmu_path), tmp)
        for label, extra in (("benchmark bicycle", {}), ("lambda = 1.5", {"lambda": 1.5})):
            worst, ends = 0.0, {}
            for roll in ROLLS:
                for speed in SPEEDS:
                    starts = {"roll_start": roll, "speed_start": speed, "rollLimit": 0.5 * math.pi, **extra}
                    slowest, how, _ = release(md, folder, starts)
                    worst = max(worst, slowest)
                    ends[how] = ends.get(how, 0) + 1
            print(f"{label}: {len(ROLLS) * len(SPEEDS)} releases, slowest fmi2DoStep {worst * 1e3:.1f} ms; "
                  + ", ".join(f"{n} {how}" for how, n in ends.items()))


if __name__ == "__main__":
    main()
