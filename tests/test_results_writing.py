"""How a run writes its files (cosim.results.files): never through a link, whole rows after any kill, no partial
file left once the next run has started.

The kill that cuts a write is made to happen where the kernel lets it happen (tests/support/cut_write.c,
LD_PRELOAD: a write into a file ended at a page boundary, a short write into a pipe not taken), so that
the test does not depend on the kernel's writeback throttling to land a SIGKILL inside a write; a few
real SIGKILLs at random moments follow.  Every case runs ``python -m cosim`` in a process of its own.
"""

from __future__ import annotations

import csv
import fcntl
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import run_cli

pytestmark = pytest.mark.integration

HERE = Path(__file__).parent
NAMES = ("lane-change.csv", "lane-change.json", "lane-change.parquet", "lane-change.mat", "lane-change.html",
         "lane-change_time.png", "lane-change_path.png")


def _rows(path: Path) -> tuple[list[str], list[list[float]]]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f, quoting=csv.QUOTE_NONNUMERIC))
    return rows[0], rows[1:]


def _whole(path: Path, reference: Path) -> int:
    """Assert that ``path`` ends with a complete row and is a prefix of ``reference`` row by row; its rows."""
    data = path.read_bytes()
    assert data.endswith(b"\n"), data[-80:]
    header, rows = _rows(path)
    ref_header, ref_rows = _rows(reference)
    assert header == ref_header and rows and all(len(r) == len(header) for r in rows)
    assert rows == ref_rows[:len(rows)]
    return len(rows)


@pytest.fixture(scope="module")
def reference(workdir) -> Path:
    done = run_cli("run", "lane-change", "--stop-time", "20", "--no-plots", "--out", "reference", cwd=workdir)
    assert done.returncode == 0, done.stderr
    return workdir / "reference" / "lane-change.csv"


@pytest.fixture(scope="module")
def cut_write(tmp_path_factory) -> Path:
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        pytest.skip("no C compiler for tests/support/cut_write.c")
    out = tmp_path_factory.mktemp("cut") / "cut_write.so"
    subprocess.run([cc, "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror", str(HERE / "support" / "cut_write.c"),
                    "-o", str(out), "-ldl"], check=True)
    return out


def test_a_run_writes_no_file_through_a_link(workdir, tmp_path):
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me\n")
    out = workdir / "linked"
    out.mkdir()
    for name in NAMES:
        (out / name).symlink_to(precious)
    done = run_cli("run", "lane-change", "--stop-time", "0.5", "--out", "linked", "--format", "csv,parquet,mat",
                   "--html", cwd=workdir)
    assert done.returncode == 0, done.stderr
    assert precious.read_text() == "keep me\n"
    for name in NAMES:  # each link replaced by the run's own file
        assert not (out / name).is_symlink() and (out / name).stat().st_size > 100, name
    assert (out / "lane-change.csv").read_text().count("\n") == 1 + 51


@pytest.mark.parametrize("cut_after", [2, 300, 777])
def test_a_kill_inside_a_write_leaves_whole_rows(workdir, reference, cut_write, cut_after):
    out = workdir / f"cut-{cut_after}"
    env = {**os.environ, "LD_PRELOAD": str(cut_write), "CUT_AFTER": str(cut_after)}
    done = run_cli("run", "lane-change", "--stop-time", "20", "--no-plots", "--out", out.name, cwd=workdir,
                   env=env)
    assert done.returncode == -signal.SIGKILL, done.stderr  # killed inside the write of a row
    time.sleep(0.5)  # what the run handed over, written by the process that writes its lines
    assert _whole(out / "lane-change.csv", reference) >= cut_after - 1


def test_real_kills_while_stepping_leave_whole_rows(workdir, reference):
    rng = random.Random(34)
    for k in range(4):
        out = workdir / f"killed-{k}"
        proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", "lane-change", "--stop-time", "20",
                                 "--no-plots", "--out", out.name], cwd=workdir, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        path = out / "lane-change.csv"
        deadline = time.monotonic() + 120
        while not (path.is_file() and path.stat().st_size > 50_000):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.002)
        time.sleep(rng.uniform(0.0, 0.05))
        proc.kill()
        proc.wait(timeout=60)
        time.sleep(0.5)
        _whole(path, reference)


def test_the_next_run_removes_the_partial_files_of_a_killed_one(workdir):
    out = workdir / "partials"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", "lane-change", "--stop-time", "3", "--animate",
                             "--html", "--out", out.name], cwd=workdir, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while not list(out.glob(".lane-change.*.partial.gif")):  # the GIF being written
        assert proc.poll() is None and time.monotonic() < deadline, "the run ended before its GIF"
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    left = sorted(p.name for p in out.iterdir() if ".partial" in p.name)
    assert left and all(name.startswith(".lane-change.") for name in left)
    (out / ".lane-change.4194301.partial.html").write_text("<html>")  # a killed run's of an earlier version
    (out / ".notes.123.partial.txt").write_text("mine")  # not a name of the runs' files
    alive = out / ".slalom.4194302.partial.png"  # a writer still at work: it holds the file's lock
    with alive.open("w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        done = run_cli("run", "lane-change", "--stop-time", "0.2", "--no-plots", "--out", out.name, cwd=workdir)
        assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir() if ".partial" in p.name) == [".notes.123.partial.txt", alive.name]


# -- one run's files are one set (issue 29, item 2) ----------------------------------------------------------
def _set_of(out: Path, stem: str) -> dict:
    """The files named after ``stem`` in ``out``, and the summary's list of its files (each checked)."""
    import hashlib
    import json

    summary = json.loads((out / f"{stem}.json").read_text())
    there = sorted(p.name for p in out.iterdir() if p.name.startswith(stem) and p.is_file())
    listed = [entry["name"] for entry in summary["files"]]
    assert sorted([*listed, f"{stem}.json"]) == there, (listed, there)
    for entry in summary["files"]:
        data = (out / entry["name"]).read_bytes()
        assert (entry["size"], entry["sha256"]) == (len(data), hashlib.sha256(data).hexdigest()), entry["name"]
    return summary


def test_runs_into_one_folder_leave_one_set_the_last_runs(workdir):
    from support.ride_page_data import decode, figure

    out = workdir / "one-set"
    runs = [(("--set", "bicycle.speed_start=4", "--set", "rider.targetSpeed=4", "--html", "--format",
              "csv,parquet,mat"), 4.0),
            (("--set", "bicycle.speed_start=3", "--no-plots"), 3.0),
            (("--set", "bicycle.speed_start=6", "--parameters", "browser", "--html"), 6.0)]
    for k, (args, speed) in enumerate(runs):
        done = run_cli("run", "lane-change", "--stop-time", "1", "--out", out.name, *args, cwd=workdir)
        assert done.returncode == 0, done.stderr
        summary = _set_of(out, "lane-change")
        header, rows = _rows(out / "lane-change.csv")
        assert rows[0][header.index("bicycle.speed")] == summary["ran"]["speed_start"] == speed
        if k == 1:  # the first run's pictures, page, Parquet and MAT files: gone, and said so
            assert "lane-change.parquet" in done.stderr and "an earlier run's" in done.stderr
            assert [e["name"] for e in summary["files"]] == ["lane-change.csv"]
    assert "Browser" in summary["ran"]["parameter_set"]
    page = (out / "lane-change.html").read_text(encoding="utf-8")
    assert "Batavus Browser" in page
    drawn = next(t for t in figure(page)["data"] if t.get("name") == "speed")
    assert decode(drawn["y"])[0] == rows[0][header.index("bicycle.speed")] == 6.0
    assert sorted(e["name"] for e in summary["files"]) == ["lane-change.csv", "lane-change.html",
                                                          "lane-change_path.png", "lane-change_time.png"]


SWEEP = """scenario = "lane-change"
stop_time = 0.3
[axes]
"bicycle.speed_start" = {speeds}
"""


def test_a_sweeps_files_are_one_set(workdir):
    import json

    (workdir / "set.toml").write_text(SWEEP.format(speeds="[4.0, 5.0, 6.0]"))
    done = run_cli("sweep", "set.toml", "--workers", "1", "--html", "--keep-series", "--out", "sweep-set",
                   cwd=workdir)
    assert done.returncode == 0, done.stderr
    out = workdir / "sweep-set"
    assert sorted(p.name for p in (out / "set").iterdir()) == ["case-0.html", "case-1.html", "case-2.html",
                                                             "plotly.min.js", "series-0.parquet"]
    (workdir / "set.toml").write_text(SWEEP.format(speeds="[4.0, 5.0]"))
    done = run_cli("sweep", "set.toml", "--workers", "1", "--out", "sweep-set", cwd=workdir)
    assert done.returncode == 0, done.stderr
    assert "set.html" in done.stderr and "an earlier run's" in done.stderr
    summary = json.loads((out / "set.json").read_text())
    there = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p.name.startswith("set"))
    assert sorted(e["name"] for e in summary["files"]) == ["set.csv", "set.parquet", "set.png"]
    assert there == ["set.csv", "set.json", "set.parquet", "set.png"]
    assert list((out / "set").iterdir()) == []
