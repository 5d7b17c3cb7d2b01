"""What an FMU instance costs when copies of one build alternate in a process, and what the code cache saves.

Usage: ``python benchmarks/fmu_copies.py [--fmu dist/Bicycle.fmu] [--rounds 5]``.  Each round runs a fresh
process (fmpy's ``FMU2Slave``, instantiation only) with a cache folder of its own and prints the least
times of the rounds [ms]:

1. the first instance of the build in a process, its code not yet placed (hashed, copied into the
   per-user cache, compiled), with bytecode written (Python's default) and without
   (``PYTHONDONTWRITEBYTECODE``: compiled in every process);
2. the first instance in a later process, the code placed with its bytecode;
3. in that process: an instance of a second copy of the build (another folder), an instance of the
   same copy again, and copies A and B made and freed in turn (the cost of each, after the first).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, shutil, sys, time
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

fmu = sys.argv[1]
md = read_model_description(fmu)
a, b = extract(fmu), extract(fmu)

def instance(folder):
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="copy")
    start = time.perf_counter()
    s.instantiate()
    return s, (time.perf_counter() - start) * 1e3

first, t_first = instance(a)
second, t_copy = instance(b)
again, t_again = instance(a)
turns = []
for k in range(10):
    s, t = instance(a if k % 2 else b)
    s.freeInstance()
    turns.append(t)
print(json.dumps({"first": t_first, "copy": t_copy, "again": t_again, "alternating": min(turns[1:])}))
"""


def run(fmu: Path, cache: Path, *, bytecode: bool) -> dict[str, float]:
    """One round in a fresh process with the cache ``cache`` (Python writing bytecode, or not)."""
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if not bytecode:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    done = subprocess.run([sys.executable, "-c", CHILD, str(fmu)], capture_output=True, text=True, env=env,
                          check=True)
    return json.loads(done.stdout.splitlines()[-1])


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", type=Path, default=ROOT / "dist" / "Bicycle.fmu")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    placed, compiled, later = [], [], []
    for _ in range(args.rounds):
        with tempfile.TemporaryDirectory() as tmp:
            placed.append(run(args.fmu, Path(tmp) / "with", bytecode=True))
            later.append(run(args.fmu, Path(tmp) / "with", bytecode=True))
            compiled.append(run(args.fmu, Path(tmp) / "without", bytecode=False))
            compiled.append(run(args.fmu, Path(tmp) / "without", bytecode=False))

    def least(runs: list[dict[str, float]], key: str) -> float:
        return min(r[key] for r in runs)

    print(f"{args.fmu.name}, least of {args.rounds} rounds [ms]")
    print(f"  first instance, code placed and compiled: {least(placed, 'first'):.1f}")
    print(f"  first instance, no bytecode written (each process compiles): {least(compiled, 'first'):.1f}")
    print(f"  first instance of a later process, code and bytecode placed: {least(later, 'first'):.1f}")
    turns = least(later, "alternating")
    print(f"  then: a second copy {least(later, 'copy'):.1f}, the same copy again "
          f"{least(later, 'again'):.1f}, copies made and freed in turn {turns:.1f} each")


if __name__ == "__main__":
    main()
