"""What an FMU instance costs before its first step: the first one and later ones, in a C host and in fmpy.

Usage: ``python benchmarks/instance_cost.py [--dist dist] [--vanderpol PATH/VanDerPol.fmu] [--rounds 5]``.

For Bicycle.fmu and Rider.fmu (and, given its path, the Reference-FMUs' VanDerPol.fmu built from
modelica/Reference-FMUs, the baseline of a C FMU) it prints, per host, the least over ``--rounds``
fresh processes of: the first instance's time (loading the binary, fmi2Instantiate, setup, enter and
exit initialization: ready for its first step) and the resident memory it added to the host; the
median time of 20 later instances (the same calls, then fmi2FreeInstance).  The C host is
benchmarks/instance_cost.c, compiled here with the system compiler; it runs with nothing but
``VIRTUAL_ENV`` set (the Python running this script's environment, which has numpy), as a tool on
another machine would.  The fmpy host is a fresh Python process of this interpreter (fmpy and numpy
imported before the first measurement: a Python host has them already).  For the record; no test
asserts timings.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).parent

FMPY_HOST = r"""
import json, sys, time
import numpy, fmpy
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20

folder, fmu, later = sys.argv[1], sys.argv[2], int(sys.argv[3])
md = read_model_description(fmu)
before = rss()
start = time.perf_counter()
s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="a")
s.instantiate()
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.exitInitializationMode()
first, first_rss = time.perf_counter() - start, rss() - before
times = []
for k in range(later):
    start = time.perf_counter()
    t = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=f"b{k}")
    t.instantiate()
    t.setupExperiment(startTime=0.0)
    t.enterInitializationMode()
    t.exitInitializationMode()
    times.append(time.perf_counter() - start)
    t.freeInstance()
print(json.dumps({"first_instance_s": first, "first_instance_rss_mib": first_rss,
                  "later_instance_median_s": sorted(times)[len(times) // 2]}))
"""


def build_host(out: Path) -> Path:
    """Compile instance_cost.c (against fmpy's FMI 2.0 headers) into ``out``."""
    import fmpy

    compiler = shutil.which("cc") or "cc"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([compiler, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{headers}",
                    str(HERE / "instance_cost.c"), "-o", str(out), "-ldl"], check=True)
    return out


def c_host(host: Path, folder: Path, fmu: Path) -> dict[str, float]:
    """One run of the C host on the extracted ``folder``: its figures by name."""
    md = read_model_description(str(fmu))
    env = {"PATH": "/usr/bin:/bin", "VIRTUAL_ENV": sys.prefix}
    done = subprocess.run([str(host), str(folder), md.coSimulation.modelIdentifier, md.guid, "20"],
                          capture_output=True, text=True, env=env, check=True, timeout=300)
    return {k: float(v) for k, v in (line.split() for line in done.stdout.splitlines())}


def fmpy_host(folder: Path, fmu: Path) -> dict[str, float]:
    """One run of fmpy (a fresh Python process) on the extracted ``folder``: its figures by name."""
    done = subprocess.run([sys.executable, "-c", FMPY_HOST, str(folder), str(fmu), "20"], capture_output=True,
                          text=True, check=True, timeout=300)
    return json.loads(done.stdout)


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dist", type=Path, default=ROOT / "dist")
    parser.add_argument("--vanderpol", type=Path, help="VanDerPol.fmu of the Reference-FMUs (the baseline)")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    fmus = {"Bicycle": args.dist / "Bicycle.fmu", "Rider": args.dist / "Rider.fmu"}
    if args.vanderpol:
        fmus["VanDerPol"] = args.vanderpol
    else:
        print("(no --vanderpol: the Reference-FMUs' VanDerPol.fmu is the baseline; build it from "
              "modelica/Reference-FMUs with cmake)")
    with tempfile.TemporaryDirectory() as tmp:
        host = build_host(Path(tmp) / "instance_cost")
        print(f"{'FMU':10} {'host':6} {'first instance':>15} {'memory':>10} {'later (median)':>15}")
        for name, fmu in fmus.items():
            folder = Path(tmp) / name
            with zipfile.ZipFile(fmu) as z:
                z.extractall(folder)
            for label, run in (("C", lambda f=folder, m=fmu: c_host(host, f, m)),
                               ("fmpy", lambda f=folder, m=fmu: fmpy_host(f, m))):
                rounds = [run() for _ in range(args.rounds)]
                first = min(r["first_instance_s"] for r in rounds)
                memory = min(r["first_instance_rss_mib"] for r in rounds)
                later = statistics.median(r["later_instance_median_s"] for r in rounds)
                print(f"{name:10} {label:6} {first * 1e3:12.1f} ms {memory:7.1f} MiB {later * 1e3:12.2f} ms")


if __name__ == "__main__":
    main()
