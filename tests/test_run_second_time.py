"""Runs in a process that lives on: each leaves the process as it found it, and memory does not grow.

A script or a notebook runs scenario after scenario in one process: each
run's FMU libraries are unloaded when it ends (nothing of them stays
mapped), it keeps no memory, and a run's memory does not grow with its
length where only its CSV needs the rows (``--no-plots``: the summary comes
from running values).  A user's own pythonfmu FMU runs after the project's
FMUs in the same process.  Each case runs in a process of its own; memory is
read from ``/proc/self`` (resident set) and ``getrusage`` (peak).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.errors import CosimError
from cosim.run import run_scenario

pytestmark = pytest.mark.integration

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
RUNS = 60

AGAIN = r"""
import gc, json, sys, tempfile
from cosim.run import run_scenario

def resident():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))  # kB

def mapped():
    with open("/proc/self/maps") as maps:
        lines = [line.split()[-1] for line in maps if line.rstrip().endswith(".so")]
    return {"fmu": sum("/binaries/linux64/" in p for p in lines), "code": sum("/code/" in p for p in lines)}

out, seen = tempfile.mkdtemp(), []
for k in range(int(sys.argv[2])):
    run_scenario("lane-change", stop_time=0.05, plot=False, out=out, ssp=sys.argv[1])
    gc.collect()
    seen.append({"rss": resident(), **mapped()})
print(json.dumps(seen))
"""


def _proc() -> None:
    if not Path("/proc/self/maps").is_file():
        pytest.skip("no /proc/self to read the mapped libraries and the resident memory from")


@pytest.mark.slow
def test_sixty_runs_in_one_process_keep_no_library_and_no_memory(system):
    _proc()
    done = subprocess.run([sys.executable, "-c", AGAIN, str(system), str(RUNS)], capture_output=True, text=True,
                          timeout=1200, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    seen = json.loads(done.stdout.splitlines()[-1])
    assert {s["fmu"] for s in seen} == {0}, "each run's FMU libraries are unloaded when it ends"
    assert len({s["code"] for s in seen}) == 1, "the kernels of the FMUs' code, loaded once"
    per_run = (seen[-1]["rss"] - seen[9]["rss"]) / (RUNS - 10)  # kB, after the first ten
    assert per_run <= 400, f"{per_run:.0f} kB more resident memory a run: {[s['rss'] for s in seen]}"


PEAK = r"""
import resource, subprocess, sys
subprocess.run([sys.executable, "-m", "cosim", *sys.argv[1:]], check=True, stdout=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)  # kB
"""


@pytest.mark.slow
def test_the_peak_memory_of_a_run_without_pictures_does_not_grow_with_its_length(system, tmp_path):
    """10^3 and 10^5 communication steps (10 s and 1000 s of the lane change) within 10 MB."""
    peaks = {}
    for stop in (10, 1000):
        done = subprocess.run([sys.executable, "-c", PEAK, "run", "lane-change", "--no-plots", "--quiet",
                               "--ssp", str(system), "--stop-time", str(stop), "--out", str(tmp_path / str(stop))],
                              capture_output=True, text=True, timeout=1200, check=False)
        assert done.returncode == 0, done.stderr[-3000:]
        peaks[stop] = int(done.stdout.split()[-1])
        rows = len((tmp_path / str(stop) / "lane-change.csv").read_text().splitlines()) - 1
        assert rows == 100 * stop + 1
    assert peaks[1000] - peaks[10] <= 10 * 1024, f"peak resident memory [kB]: {peaks}"


def test_a_summary_from_running_values_is_the_one_from_the_rows(system, tmp_path):
    kept, _ = run_scenario("lane-change", ssp=system, out=tmp_path / "kept", plot=False, stop_time=3.0)
    alone, _ = run_scenario("lane-change", ssp=system, out=tmp_path / "alone", plot=False, stop_time=3.0,
                            keep_rows=False)
    assert (tmp_path / "kept" / "lane-change.csv").read_bytes() == (tmp_path / "alone" / "lane-change.csv").read_bytes()
    summaries = [json.loads((tmp_path / x / "lane-change.json").read_text()) for x in ("kept", "alone")]
    for s in summaries:
        s.pop("wall_time")
    assert summaries[0] == summaries[1]
    roll = kept.series("bicycle.roll")
    assert summaries[0]["max_abs_roll"] == float(abs(roll).max()) and summaries[0]["final_speed"] == float(
        kept.series("bicycle.speed")[-1])
    assert alone.n_rows == kept.n_rows == 301 and alone.rows == [] and alone.times == []
    with pytest.raises(CosimError, match=r"lane-change: the run's rows were not kept \(its CSV has them"):
        alone.series("bicycle.roll")


OWN = r"""
import sys
from cosim.run import run_scenario
first, _ = run_scenario("lane-change", ssp=sys.argv[1], out=sys.argv[3] + "/lane-change", plot=False,
                        stop_time=1.0)
mine, _ = run_scenario(sys.argv[2], out=sys.argv[3] + "/mine", plot=False, stop_time=1.0)
print(first.status, mine.status, "pythonfmu" in sys.modules and sys.modules["pythonfmu"].__file__)
"""


def test_a_users_pythonfmu_system_runs_after_a_lane_change_in_the_same_process(fmus, system, tmp_path):
    """docs/own-controller.md's system: the project's FMUs leave no pythonfmu of theirs to the process."""
    subprocess.run([sys.executable, str(EXAMPLES / "own_controller" / "make_system.py"), "--bicycle",
                    str(fmus["Bicycle"]), "--out", str(tmp_path / "mine")], cwd=tmp_path, check=True,
                   capture_output=True, timeout=300)
    done = subprocess.run([sys.executable, "-c", OWN, str(system), str(tmp_path / "mine" / "my-ride.toml"),
                           str(tmp_path)], capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    first, mine, pythonfmu = done.stdout.split()
    assert (first, mine) == ("completed", "completed")
    # the process's pythonfmu is the controller's own (pythonfmu's binary imports the copy it carries)
    assert "/controller" in pythonfmu and "/bicycle-fmu/code/" not in pythonfmu, pythonfmu
