"""Put a controller FMU of your own into a system with Bicycle.fmu, and ride it with bicycle-cosim.

Usage::

    python make_system.py [--bicycle BICYCLE_FMU] [--out FOLDER]

1. builds ``SteerIntoTheFall.fmu`` from ``steer_into_the_fall.py`` with
   pythonfmu's builder;
2. writes ``MySystem.ssp`` (SSP 1.0) with :func:`cosim.system.ssp.write_ssp`: the
   components ``bicycle`` and ``controller``, the bicycle's roll and steer
   to the controller, its steer torque back;
3. writes ``my-ride.toml``, a scenario whose ``system = "MySystem.ssp"`` is
   found next to it, and prints the command that rides it.

The bicycle is found as bicycle-cosim finds it (``./dist``, else the user's
cache, built there once) unless ``--bicycle`` names one.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from cosim.system.dist import find_fmu
from cosim.system.ssp import write_ssp

HERE = Path(__file__).resolve().parent
SENSED = ("roll", "rollRate", "steer", "steerRate")

SCENARIO = """description = "The benchmark bicycle at 3 m/s balanced by SteerIntoTheFall.fmu"
system = "MySystem.ssp"
stop_time = 10.0
step = 0.01

[parameters.bicycle]
speed_start = 3.0
rollRate_start = 0.2

[parameters.controller]
kRoll = 60.0
"""


def build_controller(out: Path) -> Path:
    """SteerIntoTheFall.fmu in ``out``, built by pythonfmu's builder (its command line)."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f",
                        str(HERE / "steer_into_the_fall.py"), "--dest", tmp], check=True,
                       capture_output=True, text=True)
        built = Path(tmp) / "SteerIntoTheFall.fmu"
        return Path(shutil.copy(built, out / built.name))


def main(argv: list[str] | None = None) -> int:
    """Build the controller, write the system package and the scenario."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bicycle", type=Path, help="Bicycle.fmu (default: as bicycle-cosim finds it)")
    parser.add_argument("--out", type=Path, default=Path())
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    bicycle = args.bicycle or find_fmu("Bicycle.fmu")
    controller = build_controller(args.out)
    connections = [("bicycle", name, "controller", name) for name in SENSED]
    connections.append(("controller", "steerTorque", "bicycle", "steerTorque"))
    system = write_ssp(args.out / "MySystem.ssp", {"bicycle": bicycle, "controller": controller},
                       connections, system_name="MySystem")
    scenario = args.out / "my-ride.toml"
    scenario.write_text(SCENARIO)
    print(f"wrote {controller}, {system} and {scenario}")
    print(f"ride it: bicycle-cosim run {scenario} --out {args.out / 'results'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
