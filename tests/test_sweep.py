"""Sweeps on Dask: the same rows as single runs, bit for bit, locally and on a cluster; failures are rows.

The self-stability check compares the nonlinear bicycle with linear theory
(Meijaard et al. 2007: weave speed 4.29 m/s, capsize speed 6.02 m/s for the
benchmark bicycle, tests/data/meijaard2007.json).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import in_a_small_filesystem

from cosim.errors import ScenarioError
from cosim.results.files import csv_text
from cosim.sweep.cases import case_metrics, series_result
from cosim.sweep.cluster import run_cases
from cosim.sweep.file import METRICS, load_sweep, parse_sweep

pytestmark = pytest.mark.integration


def sweep_of(data: dict, name: str = "test") -> object:
    return parse_sweep(data, name, f"{name}.toml")


def read_table(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def grid():
    return sweep_of({"scenario": "lane-change", "stop_time": 2.0,
                     "axes": {"bicycle.speed_start": [3.0, 4.0, 5.0, 6.0],
                              "rider.maxRollReference": [0.02, 0.05, 0.2]},
                     "ties": {"rider.targetSpeed": "bicycle.speed_start"}}, "grid")


@pytest.fixture(scope="module")
def local_rows(grid, system):
    return run_cases(grid, Path(system), workers=2, keep_series=True)


def test_a_4x3_sweep_equals_12_single_runs_bit_for_bit(grid, local_rows, system, tmp_path):
    from cosim.run import run_scenario

    assert [r["case"] for r in local_rows] == list(range(12))
    for case, row in zip(grid.cases(), local_rows):
        sets = [f"{k}={v!r}" for k, v in case.values.items()]
        result, files = run_scenario("lane-change", stop_time=2.0, set=sets, ssp=system,
                                     out=tmp_path / f"case-{case.index}", plot=False)
        assert csv_text(series_result(row["series"])) == files.csv.read_text(), case  # every value, bit for bit
        for metric, value in case_metrics(result).items():
            assert row[metric] == value, (case, metric)
        assert row["status"] == result.status == "completed"
    # the values vary across the grid: the comparison is not trivial
    assert len({r["steer_torque_peak"] for r in local_rows}) >= 8


def test_the_row_names_the_command_that_reruns_the_case(grid, local_rows, system, tmp_path):
    row = local_rows[7]
    words = row["command"].split()
    assert words[:5] == ["python", "-m", "cosim", "run", "lane-change"]
    done = subprocess.run([sys.executable, *words[1:], "--ssp", str(system), "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "lane-change.csv").read_text() == csv_text(series_result(row["series"]))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_dask_scheduler_and_two_workers_give_the_same_table(grid, local_rows, system, tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "1",
                                 "--nthreads", "1", "--no-dashboard", "--name", f"w{i}"], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for i in range(2)]
    try:
        from distributed import Client

        deadline = time.monotonic() + 120
        while True:
            try:
                with Client(address, timeout=5) as client:
                    client.wait_for_workers(2, timeout=60)
                    used = set(client.scheduler_info()["workers"])
                break
            except OSError:
                assert time.monotonic() < deadline, "the scheduler did not start"
                time.sleep(0.5)
        assert len(used) == 2
        remote = run_cases(grid, Path(system), scheduler=address, keep_series=True)
    finally:
        for proc in (*workers, scheduler):
            proc.terminate()
        for proc in (*workers, scheduler):
            proc.wait(timeout=60)
    def strip(r):
        return {k: csv_text(series_result(v)) if k == "series" else v for k, v in r.items() if k != "wall_time"}
    assert [strip(r) for r in remote] == [strip(r) for r in local_rows]


def test_a_local_sweep_leaves_no_temporary_folder(system, tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", None)  # this process reads TMPDIR again
    sweep = sweep_of({"scenario": "lane-change", "stop_time": 0.2, "axes": {"bicycle.speed_start": [4.0, 5.0]}})
    assert [r["status"] for r in run_cases(sweep, Path(system), workers=2)] == ["completed"] * 2
    assert list(tmp_path.iterdir()) == []


def test_a_failing_case_is_a_row_and_the_sweep_goes_on(system):
    sweep = sweep_of({"scenario": "lane-change", "stop_time": 0.5,
                      "axes": {"bicycle.w": [1.02, 20.0], "bicycle.roll_start": [0.0, 1.5]},
                      "set": {"bicycle.steer_start": 1.5}})
    rows = run_cases(sweep, Path(system), workers=1)
    assert len(rows) == 4
    by = {(r["bicycle.w"], r["bicycle.roll_start"]): r for r in rows}
    refused = by[(20.0, 0.0)]
    assert refused["status"] == "bad input" and "outside the declared min 0.1 and max 10.0 of 'w'" in refused["message"]
    failed = by[(1.02, 1.5)]
    assert failed["status"] == "error" and "fmi2ExitInitializationMode" in failed["message"]
    assert all(r["status"] for r in rows) and all(isinstance(r["wall_time"], float) for r in rows)


def test_self_stability_at_a_small_roll_rate_agrees_with_linear_theory(system, meijaard2007):
    speeds = meijaard2007["characteristic_speeds"]
    weave, capsize = speeds["weave_speed"], speeds["capsize_speed"]
    assert (round(weave, 2), round(capsize, 2)) == (4.29, 6.02)
    base = load_sweep("self-stability")
    stable = (4.4, 4.8, 5.2, 5.6, 5.9)
    unstable = (0.5, 1.5, 2.5, 3.2)
    sweep = dataclasses.replace(base, axes={"bicycle.speed_start": unstable + stable,
                                            "bicycle.rollRate_start": (0.05,)})
    rows = {r["bicycle.speed_start"]: r for r in run_cases(sweep, Path(system), workers=2)}
    for v in stable:  # inside the linear self-stable band: it recovers
        assert weave < v < capsize
        row = rows[v]
        assert row["status"] == "completed" and not row["fell"], row
        assert row["final_abs_roll"] < row["max_abs_roll"] and row["recovered"], row
    for v in unstable:  # well below the weave speed: it falls within the 20 s horizon
        row = rows[v]
        assert row["fell"] and row["fall_time"] < 20.0, row


def test_sweep_files_list_their_problems():
    with pytest.raises(ScenarioError) as err:
        sweep_of({"scenario": "lane-change", "axes": {"speed": [1.0], "bicycle.x_start": {"from": 1}},
                  "ties": {"rider.targetSpeed": "bicycle.speed_start"}, "metric": "fun", "colour": 1})
    text = str(err.value)
    for expected in ("unknown key 'colour'", "axes.speed: name it COMPONENT.VARIABLE",
                     "axes.bicycle.x_start", "ties.rider.targetSpeed = 'bicycle.speed_start': no such axis",
                     "metric = 'fun'"):
        assert expected in text
    assert set(METRICS) >= {"fell", "max_abs_roll", "settling_time", "steer_torque_rms"}


def test_random_axes_are_reproducible_from_their_seed():
    data = {"scenario": "lane-change", "axes": {"rider.maxRollReference": {"low": 0.05, "high": 0.3},
                                                 "bicycle.speed_start": [4.0, 5.0]},
            "random": {"samples": 3, "seed": 7}}
    first, again = sweep_of(data).cases(), sweep_of(data).cases()
    assert first == again and len(first) == 6
    values = [c.values["rider.maxRollReference"] for c in first]
    assert all(0.05 <= v < 0.3 for v in values) and len(set(values)) == 3
    other = sweep_of({**data, "random": {"samples": 3, "seed": 8}}).cases()
    assert [c.values["rider.maxRollReference"] for c in other] != values


def test_cli_sweep_writes_table_summary_and_map_and_an_interrupt_keeps_finished_rows(system, tmp_path):
    sweep_file = tmp_path / "map.toml"
    sweep_file.write_text('scenario = "lane-change"\nstop_time = 1.0\nmetric = "max_abs_roll"\n'
                          '[axes]\n"bicycle.speed_start" = {from = 3.0, to = 6.0, num = 4}\n'
                          '"rider.maxRollReference" = [0.05, 0.1]\n', encoding="utf-8")
    args = [sys.executable, "-m", "cosim", "sweep", str(sweep_file), "--ssp", str(system), "--workers", "2"]
    done = subprocess.run([*args, "--out", str(tmp_path / "all")], capture_output=True, text=True, timeout=600,
                          check=False)
    assert done.returncode == 0, done.stderr
    assert "8/8 cases" in done.stderr and "\r" not in done.stderr  # a log gets lines, no carriage returns
    table = read_table(tmp_path / "all" / "map.csv")
    assert [int(r["case"]) for r in table] == list(range(8))
    summary = json.loads((tmp_path / "all" / "map.json").read_text())
    assert summary["status"] == "completed" and summary["finished"] == 8
    assert (tmp_path / "all" / "map.png").stat().st_size > 1000

    long_file = tmp_path / "long.toml"
    long_file.write_text(sweep_file.read_text().replace("num = 4", "num = 40"), encoding="utf-8")
    proc = subprocess.Popen([*args[:4], str(long_file), *args[5:], "--out", str(tmp_path / "cut")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    line = proc.stderr.readline()  # the first case is done
    assert "cases" in line, line
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=600)
    assert proc.returncode == 130, rest
    rows = read_table(tmp_path / "cut" / "long.csv")
    assert 1 <= len(rows) < 80 and all(r["status"] == "completed" for r in rows)
    assert json.loads((tmp_path / "cut" / "long.json").read_text())["status"] == "interrupted"


# -- limits, a killed sweep, a full disk, schedulers that are not ------------------------------------------------
def test_a_sweep_of_more_cases_than_the_limit_is_refused_before_it_starts(tmp_path):
    from cosim.sweep.file import MAX_CASES

    too_many = {"bicycle.speed_start": {"from": 1, "to": 8, "num": 10_000_000}}
    product = {"bicycle.speed_start": {"from": 1, "to": 8, "num": 1000},
               "rider.maxRollReference": {"from": 0.1, "to": 0.3, "num": 1000}}
    for axes, text in ((too_many, "axes.bicycle.speed_start: num = 10000000: more than the 100000 cases"),
                       (product, f"1000 x 1000 = 1000000 cases, more than the {MAX_CASES} a sweep may have")):
        with pytest.raises(ScenarioError, match=text):
            sweep_of({"scenario": "lane-change", "axes": axes})
    randoms = {"scenario": "lane-change", "axes": {"rider.maxRollReference": {"low": 0.1, "high": 0.3}},
               "random": {"samples": MAX_CASES + 1}}
    with pytest.raises(ScenarioError, match=f"random.samples = {MAX_CASES + 1}: more than the {MAX_CASES}"):
        sweep_of(randoms)
    at_most = sweep_of({"scenario": "lane-change", "axes": {"bicycle.speed_start": [4.0, 5.0, 6.0],
                                                            "rider.maxRollReference": [0.1, 0.2]}})
    assert at_most.count() == len(at_most.cases()) == 6
    path = tmp_path / "huge.toml"
    path.write_text('scenario = "lane-change"\n[axes]\n"bicycle.speed_start" = {from = 1, to = 8, num = 10000000}\n',
                    encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "cosim", "sweep", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.strip() == ("error: huge.toml: axes.bicycle.speed_start: num = 10000000: more than the "
                                   f"{MAX_CASES} cases a sweep may have (cosim.sweep.file.MAX_CASES)")


def expected_cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def test_a_killed_sweep_leaves_a_table_of_its_finished_cases(system, tmp_path, monkeypatch):
    import tempfile

    from cosim.sweep.cases import run_case

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", None)  # the reference cases below extract into tmp_path

    sweep_file = tmp_path / "killed.toml"
    sweep_file.write_text('scenario = "lane-change"\nstop_time = 1.0\n'
                          '[axes]\n"bicycle.speed_start" = {from = 3.0, to = 6.0, num = 60}\n', encoding="utf-8")
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(sweep_file), "--ssp", str(system),
                             "--workers", "2", "--out", str(tmp_path / "out")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert proc.stderr is not None
        for line in proc.stderr:  # a line at the first case, then at every tenth
            if line.strip() == "6/60 cases":
                break
        else:
            pytest.fail("the sweep ended before a tenth of its cases")
        proc.kill()  # the sweep's own process, at once
        proc.wait(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # its local cluster's workers (the session started for it)
    table = tmp_path / "out" / "killed.csv"
    assert table.read_text().endswith("\n")
    rows = read_table(table)
    assert len(rows) >= 6  # every case reported finished has its row
    header = table.read_text().splitlines()[0].split(",")
    assert all(None not in r and len(r) == len(header) for r in rows)  # complete rows only
    sweep = load_sweep(str(sweep_file))
    cases = {c.index: c for c in sweep.cases()}
    ssp = Path(system).read_bytes()
    for got in rows[:6]:
        want = run_case(sweep, cases[int(got["case"])], ssp, "reference")  # the same case, alone
        for key, value in want.items():
            if key != "wall_time":
                assert got[key] == expected_cell(value), (got["case"], key)


def test_a_full_disk_during_a_sweep_keeps_its_complete_rows_and_says_so(system, tmp_path):
    sweep_file = tmp_path / "full.toml"
    sweep_file.write_text('scenario = "lane-change"\nstop_time = 0.2\n'
                          '[axes]\n"bicycle.speed_start" = {from = 3.0, to = 6.0, num = 40}\n', encoding="utf-8")
    kept = tmp_path / "kept"
    done = in_a_small_filesystem(f'TMPDIR={tmp_path} {sys.executable} -m cosim sweep {sweep_file} --ssp {system} '
                                 f'--workers 2 --out "$SMALL/out"; status=$?; cp -r "$SMALL/out" {kept}; exit $status',
                                 size="8k")
    assert done.returncode == 1, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and "Traceback" not in done.stderr, done.stderr
    assert "full.csv: cannot write the row of case " in errors[0] and "(No space left on device)" in errors[0]
    table = kept / "full.csv"
    assert table.read_text().endswith("\n")
    rows = read_table(table)
    header = table.read_text().splitlines()[0].split(",")
    assert 0 < len(rows) < 40 and all(None not in r and len(r) == len(header) for r in rows)
    assert f"it holds the header and {len(rows)} complete rows" in errors[0]
    assert len({r["case"] for r in rows}) == len(rows) and all(r["status"] == "completed" for r in rows)
    if (kept / "full.json").exists():
        assert json.loads((kept / "full.json").read_text())["finished"] == len(rows)
    else:
        assert "full.json: not written (No space left on device)" in errors[0]
    assert not [p.name for p in kept.iterdir() if ".partial" in p.name]


class FakeScheduler:
    """A TCP server on the loopback that accepts connections and never speaks Dask (silent, or garbage)."""

    def __init__(self, garbage: bool) -> None:
        import threading

        self.server = socket.socket()
        self.server.bind(("127.0.0.1", 0))
        self.server.listen(8)
        self.server.settimeout(0.2)
        self.address = f"tcp://127.0.0.1:{self.server.getsockname()[1]}"
        self.garbage, self.done, self.held = garbage, threading.Event(), []
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self) -> None:
        deadline = time.monotonic() + 120
        while not self.done.is_set() and time.monotonic() < deadline:
            try:
                conn, _ = self.server.accept()
            except OSError:
                continue
            self.held.append(conn)
            if self.garbage:
                conn.sendall(b"HTTP/1.1 200 OK\r\n\r\n" + b"\xff" * 64)

    def close(self) -> None:
        self.done.set()
        self.thread.join(timeout=10)
        for conn in self.held:
            conn.close()
        self.server.close()


@pytest.mark.parametrize(("address", "text"), [
    ("", "give a Dask scheduler's address"),
    ("garbage", "not a Dask scheduler's address (missing port number"),
    ("http://127.0.0.1:1", "not a Dask scheduler's address (unknown address scheme 'http'"),
    ("foo://bar", "not a Dask scheduler's address (unknown address scheme 'foo'"),
    ("silent", "no Dask scheduler answered within 10 s"),
    ("garbage-server", "cannot connect to a Dask scheduler there"),
])
def test_an_address_where_no_dask_scheduler_answers_is_one_line(system, tmp_path, address, text):
    fake = FakeScheduler(garbage=address == "garbage-server") if address in ("silent", "garbage-server") else None
    try:
        given = fake.address if fake else address
        sweep_file = tmp_path / "two.toml"
        sweep_file.write_text('scenario = "lane-change"\nstop_time = 0.2\n[axes]\n"bicycle.speed_start" = [4.0, 5.0]\n',
                              encoding="utf-8")
        done = subprocess.run([sys.executable, "-m", "cosim", "sweep", str(sweep_file), "--ssp", str(system),
                               "--scheduler", given, "--out", str(tmp_path / "out")], capture_output=True,
                              text=True, timeout=120, check=False)
    finally:
        if fake:
            fake.close()
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    assert done.stderr.startswith(f"error: --scheduler {given!r}: {text}") and done.stderr.count("\n") == 1


# -- Parquet, --resume, a worker killed ------------------------------------------------------------------------
def without_wall_time(text: str) -> list[list[str]]:
    rows = list(csv.reader(text.splitlines()))
    at = rows[0].index("wall_time")
    return [r[:at] + r[at + 1:] for r in rows]


def write_sweep(folder: Path, name: str, num: int, stop_time: float = 0.5) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(f'scenario = "lane-change"\nstop_time = {stop_time}\n[axes]\n'
                    f'"bicycle.speed_start" = {{from = 3.0, to = 6.0, num = {num}}}\n'
                    '"rider.maxRollReference" = [0.05, 0.1]\n', encoding="utf-8")
    return path


def sweep_cli(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "cosim", "sweep", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, check=False)


@pytest.fixture(scope="module")
def whole(system, tmp_path_factory):
    """A sweep of 2 x 15 cases run through without a stop, with its series."""
    folder = tmp_path_factory.mktemp("whole")
    path = write_sweep(folder, "resumed", 15)
    done = sweep_cli(path, "--ssp", system, "--workers", "2", "--keep-series", "--out", folder / "out")
    assert done.returncode == 0, done.stderr
    return path, folder / "out"


def test_the_table_and_the_series_are_parquet_with_units_and_equal_the_csv(whole):
    import pandas as pd
    import pyarrow.parquet as pq

    _, out = whole
    table = pd.read_parquet(out / "resumed.parquet")
    text = read_table(out / "resumed.csv")
    assert list(table.columns) == list(text[0]) and len(table) == len(text) == 30
    for row, cells in zip(table.to_dict("records"), text):
        for key, cell in cells.items():
            value = row[key]
            shown = "" if value is None or (isinstance(value, float) and value != value) else (
                ("true" if value else "false") if isinstance(value, bool) else repr(value) if isinstance(value, float)
                else str(value))
            assert shown == cell, (key, value, cell)
    schema = pq.read_schema(out / "resumed.parquet")
    assert schema.field("bicycle.speed_start").metadata == {b"unit": b"m/s"}
    assert schema.field("max_abs_roll").metadata == {b"unit": b"rad"}
    assert json.loads(schema.metadata[b"units"])["steer_torque_rms"] == "N.m"
    assert str(table["fell"].dtype) == "bool" and str(table["case"].dtype) == "int64"

    series = pd.read_parquet(out / "resumed")  # every part of the folder
    assert sorted(series["case"].unique()) == list(range(30))
    assert (series.groupby("case").size() == 51).all()  # 0.5 s at 10 ms, each case once
    part = sorted((out / "resumed").glob("series-*.parquet"))[0]
    assert pq.read_schema(part).field("bicycle.roll").metadata == {b"unit": b"rad"}
    assert pq.read_schema(part).field("time").metadata == {b"unit": b"s"}
    assert str(pq.read_schema(part).field("bicycle.fallen").type) == "bool"  # as run --format parquet
    assert str(series["bicycle.fallen"].dtype) == "bool" and not series["bicycle.fallen"].any()
    # a case's series as run writes it alone
    peak = series.groupby("case")["bicycle.roll"].apply(lambda r: r.abs().max())
    assert peak.tolist() == table["max_abs_roll"].tolist()


def test_resume_runs_only_the_missing_cases_and_the_table_equals_an_uninterrupted_one(whole, system, tmp_path):
    path, out = whole
    complete = (out / "resumed.csv").read_text()
    lines = complete.splitlines(keepends=True)
    header, rows = lines[0], lines[1:]
    kept = [rows[i] for i in (17, 3, 25, 4, 11, 0)]  # in the order cases finish, as a killed sweep leaves them
    cut = (tmp_path / "out")
    cut.mkdir()
    (cut / "resumed.csv").write_text(header + "".join(kept) + rows[9][:40], encoding="utf-8")  # and half a row
    done = sweep_cli(path, "--ssp", system, "--workers", "2", "--resume", "--out", cut)
    assert done.returncode == 0, done.stderr
    assert "24/24 cases" in done.stderr  # only the missing ones ran
    summary = json.loads((cut / "resumed.json").read_text())
    assert (summary["resumed"], summary["finished"], summary["status"]) == (6, 30, "completed")
    assert without_wall_time((cut / "resumed.csv").read_text()) == without_wall_time(complete)
    again = sweep_cli(path, "--ssp", system, "--workers", "2", "--resume", "--out", cut)  # nothing left to run
    assert again.returncode == 0, again.stderr
    assert json.loads((cut / "resumed.json").read_text())["resumed"] == 30
    assert without_wall_time((cut / "resumed.csv").read_text()) == without_wall_time(complete)


def test_an_interrupted_sweep_with_series_resumes_to_the_same_table_and_each_series_once(whole, system, tmp_path):
    import pandas as pd

    path, out = whole
    long_path = write_sweep(tmp_path, "resumed", 15, stop_time=0.5)
    assert long_path.read_text() == path.read_text()
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(long_path), "--ssp", str(system), "--workers",
                             "1", "--keep-series", "--out", str(tmp_path / "out")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    assert "cases" in proc.stderr.readline()  # the first case is done
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=600)
    assert proc.returncode == 130, rest
    before = read_table(tmp_path / "out" / "resumed.csv")
    assert 1 <= len(before) < 30
    done = sweep_cli(long_path, "--ssp", system, "--workers", "2", "--keep-series", "--resume",
                     "--out", tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert without_wall_time((tmp_path / "out" / "resumed.csv").read_text()) == \
        without_wall_time((out / "resumed.csv").read_text())
    series = pd.read_parquet(tmp_path / "out" / "resumed")
    assert (series.groupby("case").size() == 51).all() and sorted(series["case"].unique()) == list(range(30))
    reference = pd.read_parquet(out / "resumed").sort_values(["case", "time"]).reset_index(drop=True)
    assert series.sort_values(["case", "time"]).reset_index(drop=True).equals(reference)


def test_resume_refuses_a_table_of_another_sweep_in_one_line(whole, system, tmp_path):
    path, out = whole
    other = write_sweep(tmp_path, "resumed", 16)  # other speeds: the table's values differ
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "resumed.csv").write_text((out / "resumed.csv").read_text(), encoding="utf-8")
    done = sweep_cli(other, "--ssp", system, "--resume", "--out", tmp_path / "out")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "has bicycle.speed_start = 3.2142857142857144, but the sweep gives it 3.2" in done.stderr
    missing = sweep_cli(path, "--ssp", system, "--resume", "--out", tmp_path / "none")
    assert missing.returncode == 2 and missing.stderr.strip().endswith(
        "resumed.csv: no table to continue (run the sweep without --resume first)")


def test_a_worker_killed_mid_sweep_loses_no_row_and_gives_none_twice(system, tmp_path):
    import psutil

    sweep = sweep_of({"scenario": "lane-change", "stop_time": 2.0,
                      "axes": {"bicycle.speed_start": {"from": 3.0, "to": 6.0, "num": 30},
                               "rider.maxRollReference": [0.05, 0.1]}})
    reference = run_cases(sweep, Path(system), workers=2)
    killed, seen = [], []

    def on_row(row):  # at the first row 59 cases are left, and each worker holds chunks of them queued
        seen.append(row["case"])
        if not killed:
            workers = [p for p in psutil.Process().children(recursive=True)
                       if "spawn_main" in " ".join(p.cmdline())]
            assert len(workers) == 2
            workers[0].kill()
            killed.append(workers[0].pid)

    from cosim.sweep.cluster import SweepStats

    stats = SweepStats()
    rows = run_cases(sweep, Path(system), workers=2, on_row=on_row, stats=stats)
    assert killed and len(seen) == len(set(seen)) == 60
    strip = [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time"} for r in reference]
    assert sum(w["cases"] for w in stats.workers.values()) == 60  # every chunk delivered once
