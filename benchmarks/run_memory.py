"""Memory of a process that runs scenario after scenario, and of one long run without pictures.

Usage: ``python benchmarks/run_memory.py [--ssp dist/BicycleRider.ssp] [--runs 60]``.  Prints

1. for ``--runs`` calls of ``run_scenario("lane-change", stop_time=0.05, plot=False)`` in one process:
   the resident memory after the 1st, 10th and last run, its growth a run after the tenth, and the
   FMU libraries (``binaries/linux64/*.so``) and code kernels mapped after each run;
2. the peak resident memory of ``python -m cosim run lane-change --no-plots`` at 10^3, 10^4 and 10^5
   communication steps (10, 100 and 1000 s).

Each figure is measured in a fresh process (tests/test_run_second_time.py checks the bounds).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

AGAIN = r"""
import gc, json, sys, tempfile
from cosim.run import run_scenario

def resident():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))

def mapped(part):
    with open("/proc/self/maps") as maps:
        return sum(part in line for line in maps if line.rstrip().endswith(".so"))

out, seen = tempfile.mkdtemp(), []
for k in range(int(sys.argv[2])):
    run_scenario("lane-change", stop_time=0.05, plot=False, out=out, ssp=sys.argv[1])
    gc.collect()
    seen.append((resident(), mapped("/binaries/linux64/"), mapped("/bicycle-fmu/code/")))
print(json.dumps(seen))
"""

PEAK = r"""
import resource, subprocess, sys
subprocess.run([sys.executable, "-m", "cosim", *sys.argv[1:]], check=True, stdout=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def runs_in_one_process(ssp: Path, runs: int) -> None:
    """Figure 1."""
    done = subprocess.run([sys.executable, "-c", AGAIN, str(ssp), str(runs)], capture_output=True, text=True,
                          check=True)
    seen = json.loads(done.stdout.splitlines()[-1])
    rss = [r for r, _, _ in seen]
    print(f"{runs} runs in one process: resident {rss[0] / 1024:.1f} MiB after the 1st, {rss[9] / 1024:.1f} "
          f"after the 10th, {rss[-1] / 1024:.1f} after the last: {(rss[-1] - rss[9]) / (runs - 10):.1f} kB a "
          f"run after the tenth")
    print(f"  FMU libraries mapped after each run: {sorted({f for _, f, _ in seen})}; code kernels: "
          f"{sorted({c for _, _, c in seen})}")


def peak(ssp: Path, stop: float, out: Path) -> float:
    """Figure 2, one length [MiB]."""
    done = subprocess.run([sys.executable, "-c", PEAK, "run", "lane-change", "--no-plots", "--quiet", "--ssp",
                           str(ssp), "--stop-time", repr(stop), "--out", str(out)], capture_output=True,
                          text=True, check=True)
    return int(done.stdout.split()[-1]) / 1024


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=ROOT / "dist" / "BicycleRider.ssp")
    parser.add_argument("--runs", type=int, default=60)
    args = parser.parse_args()
    runs_in_one_process(args.ssp, args.runs)
    with tempfile.TemporaryDirectory() as tmp:
        peaks = {n: peak(args.ssp, n / 100, Path(tmp) / str(n)) for n in (10**3, 10**4, 10**5)}
    print("peak resident memory of cosim run lane-change --no-plots: " +
          ", ".join(f"{steps:.0e} steps {mib:.1f} MiB" for steps, mib in peaks.items()) +
          f"; 10^5 less 10^3: {peaks[10**5] - peaks[10**3]:.1f} MiB")


if __name__ == "__main__":
    main()
