"""What one call of a host's integrator costs in Bicycle.fmu's Model Exchange, in a C host (for the record).

Usage: ``python benchmarks/me_calls.py [--dist dist] [--rounds 100000]``.

benchmarks/me_calls.c, compiled here with the system compiler, instantiates Bicycle.fmu for Model
Exchange and prints the median time per round of fmi2SetContinuousStates with new states followed by
fmi2GetDerivatives, by fmi2GetEventIndicators, or by fmi2GetReal of the 18 Real outputs.  Each is one
evaluation of the kernel's ``bk_equations`` in the FMI front, no Python (tests/test_fmi_model_exchange.py
counts the calls that reach the slave).  No test asserts timings.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy
from fmpy import read_model_description

HERE = Path(__file__).parent


def main(argv: list[str] | None = None) -> int:
    """Compile, run, print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dist", type=Path, default=HERE.parent / "dist")
    parser.add_argument("--rounds", type=int, default=100000)
    args = parser.parse_args(argv)
    fmu = args.dist / "Bicycle.fmu"
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "Bicycle"
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(folder)
        host = Path(tmp) / "me_calls"
        headers = Path(fmpy.__file__).parent / "c-code"
        subprocess.run([shutil.which("cc") or "cc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall",
                        "-Wextra", "-Werror", f"-I{headers}", str(HERE / "me_calls.c"), "-o", str(host),
                        "-ldl"], check=True)
        done = subprocess.run([str(host), str(folder), md.guid, str(args.rounds), str(vr["roll_start"]),
                               str(vr["speed_start"]), str(vr["x"])], capture_output=True, text=True,
                              check=False)
    if done.returncode != 0:
        print(done.stderr, file=sys.stderr)
        return done.returncode
    print(done.stdout.strip())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
