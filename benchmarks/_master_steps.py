"""The lane change through cosim.engine.master for N steps (benchmarks/speed.py times it; callgrind).

Usage: ``python benchmarks/_master_steps.py BICYCLE.fmu RIDER.fmu N [--marked]``.  Prints the stepping time.
With ``--marked`` it runs the lane change once to warm up, then for 1000 and for 500 steps, calling
``getppid`` (which nothing else here calls) before and after each: callgrind's ``--dump-before=getppid``
then counts each run apart, startup excluded.  The C loop's slice is made long, as it is in a native run
of this length (1000 steps take about 9 ms, within one 50 ms slice), so that valgrind's slowness does
not add returns to Python.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import cosim.engine.native
from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.scenario import load_scenario

SENSED = ("x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed")
DRIVEN = ("steerTorque", "driveTorque")


def main() -> None:
    """Run, print the stepping time."""
    bicycle, rider, n = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
    cosim.engine.native.SLICE_SECONDS = 1e9
    connections = [Connection("bicycle", v, "rider", v) for v in SENSED]
    connections += [Connection("rider", v, "bicycle", v) for v in DRIVEN]

    def run(steps: int) -> float:
        plan = prepare(load_scenario("lane-change"), {"bicycle": bicycle, "rider": rider}, connections,
                              {}, stop_time=steps * 0.01, step=0.01)
        result = simulate(plan)
        assert result.status == "completed", result.message
        return result.step_time

    if "--marked" in sys.argv:
        run(100)
        for steps in (1000, 500):
            os.getppid()
            run(steps)
        os.getppid()
    else:
        print(run(n))


if __name__ == "__main__":
    main()
