"""Sweeps on Dask: the same rows as single runs, bit for bit, locally and on a cluster; failures are rows.

The self-stability check compares the nonlinear bicycle with linear theory
(Meijaard et al. 2007: weave speed 4.29 m/s, capsize speed 6.02 m/s for the
benchmark bicycle, tests/data/meijaard2007.json).
"""

from __future__ import annotations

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

from cosim.errors import ScenarioError
from cosim.sweep import METRICS, case_metrics, load_sweep, parse_sweep, run_cases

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
        assert row["series"] == files.csv.read_text(), case  # every recorded value, bit for bit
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
    assert (tmp_path / "lane-change.csv").read_text() == row["series"]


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
    strip = [{k: v for k, v in r.items() if k != "wall_time"} for r in remote]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time"} for r in local_rows]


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
