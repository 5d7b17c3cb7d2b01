"""Bicycle.fmu alone in fmpy: a steer-torque pulse at 5 m/s, and the bicycle's answer.

Usage::

    python examples/simulate_bicycle.py [FMU] [--out bicycle_pulse.png]

FMU defaults to the Bicycle.fmu bicycle-cosim finds (``./dist``, which
``python build_fmu.py`` or ``bicycle-cosim build`` builds, else the user's
cache, built there once).
The input is a structured numpy array (a time column and one column per
input, interpolated linearly by fmpy; a repeated time is a step).  At 5 m/s
the benchmark bicycle is self-stable: it leans, turns and comes upright again
(the weave decays; the new heading stays).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu
from matplotlib.figure import Figure

from cosim.system.dist import find_fmu


def main(argv: list[str] | None = None) -> int:
    """Simulate 10 s with a 1 N m steer torque from 0.5 to 0.7 s, plot roll, steer and path."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu", nargs="?", type=Path, help="Bicycle.fmu (default: as bicycle-cosim finds it)")
    parser.add_argument("--out", type=Path, default=Path("bicycle_pulse.png"))
    args = parser.parse_args(argv)
    args.fmu = args.fmu or find_fmu("Bicycle.fmu")

    times = [0.0, 0.5, 0.5, 0.7, 0.7, 10.0]
    steer_torque = [0.0, 0.0, 1.0, 1.0, 0.0, 0.0]
    signal = np.array([(t, tau, 0.0, 0.0, 0.0) for t, tau in zip(times, steer_torque)],
                      dtype=[("time", np.float64), ("steerTorque", np.float64), ("rollTorque", np.float64),
                             ("driveTorque", np.float64), ("lateralForce", np.float64)])
    result = simulate_fmu(args.fmu, stop_time=10.0, output_interval=0.01, input=signal,
                          start_values={"speed_start": 5.0},
                          output=["roll", "steer", "x", "y", "speed", "fallen"])

    fig = Figure(figsize=(10, 4))
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(result["time"], np.degrees(result["roll"]), label="roll")
    ax1.plot(result["time"], np.degrees(result["steer"]), label="steer")
    ax1.set(xlabel="time [s]", ylabel="angle [deg]", title="1 N m steer torque, 0.5 to 0.7 s")
    ax1.legend()
    ax2.plot(result["x"], result["y"])
    ax2.set(xlabel="x [m]", ylabel="y [m]", title="rear contact path")
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    print(f"peak roll {np.degrees(np.abs(result['roll']).max()):.2f} deg, final roll "
          f"{np.degrees(result['roll'][-1]):.3f} deg, fallen {bool(result['fallen'][-1])}; plot {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
