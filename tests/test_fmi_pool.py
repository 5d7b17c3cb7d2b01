"""Instances reused between runs (cosim.fmi.pool, fmi2Reset) give the rows of fresh instances, bit for bit.

A sweep's worker keeps its two instances from case to case (reset after
each run) and the rider's gain schedule is made once per process for the
same values; neither may change a single recorded value.  Each bundled
scenario, a fall and a start value the FMU refuses run through one pool in
turns, in two orders, and are compared with the same runs on fresh
instances.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.errors import FmuCallError
from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.fmi.pool import Pool
from cosim.engine.scenario import list_scenarios, load_scenario
from cosim.system.ssp import read_ssp

pytestmark = pytest.mark.integration

SCENARIOS = list_scenarios()
# (label, scenario, overrides, without): every bundled scenario, a fall, a refused start value
RUNS = [(name, name, {}, ()) for name in SCENARIOS] + [
    ("fall", "slow-balance", {}, ("rider",)),
    ("refused", "lane-change", {"bicycle": {"roll_start": 1.5, "steer_start": 1.5}}, ()),
    ("other speed", "lane-change", {"bicycle": {"speed_start": 3.5}, "rider": {"targetSpeed": 3.5}}, ()),
]


@pytest.fixture(scope="module")
def loaded(system, tmp_path_factory):
    return read_ssp(system, tmp_path_factory.mktemp("loaded"))


def outcome(loaded, run, pool=None, stop_time=4.0):
    _, scenario, overrides, without = run
    sc = load_scenario(scenario)
    plan = prepare(sc, loaded.fmus, [Connection(*c) for c in loaded.connections], loaded.parameters,
                   stop_time=min(stop_time, sc.stop_time), overrides=overrides, without=without,
                   models=pool.models(loaded.fmus) if pool is not None else None)
    try:
        result = simulate(plan, pool=pool)
    except FmuCallError as err:
        result = err.result
    return result


def same(a, b) -> None:
    assert a.status == b.status and a.message == b.message
    assert a.fell == b.fell and a.fall_time == b.fall_time
    assert a.columns == b.columns and a.times == b.times
    assert a.rows == b.rows  # every recorded value, bit for bit
    assert [m for m in a.log if m[1] != "ok"] == [m for m in b.log if m[1] != "ok"]


@pytest.fixture(scope="module")
def fresh(loaded):
    return {run[0]: outcome(loaded, run) for run in RUNS}


def test_the_runs_compared_are_not_trivial(fresh):
    assert fresh["fall"].fell and fresh["fall"].status == "terminated"
    assert fresh["refused"].status == "error" and "fmi2ExitInitializationMode" in fresh["refused"].message
    assert all(fresh[name].status == "completed" and len(fresh[name].rows) > 100 for name in SCENARIOS)
    assert len({fresh[name].rows[-1][3] for name in SCENARIOS}) == len(SCENARIOS)  # each ends elsewhere


@pytest.mark.parametrize("order", ["as listed", "reversed, each twice"])
def test_reused_instances_give_the_rows_of_fresh_ones(loaded, fresh, tmp_path, order):
    pool = Pool(tmp_path)
    runs = RUNS if order == "as listed" else [run for run in reversed(RUNS) for _ in range(2)]
    try:
        for run in runs:
            same(outcome(loaded, run, pool), fresh[run[0]])
    finally:
        pool.close()
    assert pool.made == 2 and pool.reused >= len(runs)  # the bicycle and the rider once each, then reused
    assert len(list(tmp_path.iterdir())) == 2  # each FMU extracted once


def test_a_reused_rider_with_a_cached_gain_schedule_equals_a_fresh_process(loaded, fresh, system, tmp_path):
    """The same case after others in one process (schedules of other parameters cached) and alone."""
    pool = Pool(tmp_path / "pool")
    (tmp_path / "pool").mkdir()
    try:
        for run in RUNS:
            outcome(loaded, run, pool)
        again = outcome(loaded, RUNS[-1], pool, stop_time=10.0)
    finally:
        pool.close()
    done = subprocess.run([sys.executable, "-m", "cosim", "run", "lane-change", "--ssp", str(system),
                           "--set", "bicycle.speed_start=3.5", "--set", "rider.targetSpeed=3.5",
                           "--out", str(tmp_path / "alone")], capture_output=True, text=True, timeout=600,
                          check=False)
    assert done.returncode == 0, done.stderr
    from cosim.results.files import csv_text

    assert csv_text(again) == (tmp_path / "alone" / "lane-change.csv").read_text()


def test_an_instance_whose_reset_fails_or_that_went_fatal_is_not_kept(loaded, fresh, tmp_path, monkeypatch):
    from cosim.errors import CosimError

    pool = Pool(tmp_path)
    try:
        bicycle = pool.take(loaded.fmus["bicycle"], "bicycle")
        rider = pool.take(loaded.fmus["rider"], "rider")

        def refused() -> None:
            raise CosimError("rider: fmi2Reset failed")
        monkeypatch.setattr(rider, "reset", refused)
        freed = []
        monkeypatch.setattr(rider, "free", lambda: freed.append(rider))
        bicycle.fatal = True  # as after fmi2Fatal: nothing may be called on it, not even fmi2Reset
        monkeypatch.setattr(bicycle, "reset", lambda: pytest.fail("fmi2Reset after fmi2Fatal"))
        pool.give(bicycle)
        pool.give(rider)
        assert freed == [rider] and not any(pool._idle.values())
        same(outcome(loaded, RUNS[0], pool), fresh[RUNS[0][0]])  # two new instances
        assert pool.made == 4 and pool.reused == 0
    finally:
        pool.close()


def test_a_changed_fmu_file_is_extracted_again(loaded, tmp_path):
    pool = Pool(tmp_path / "pool")
    (tmp_path / "pool").mkdir()
    copy = tmp_path / "Bicycle.fmu"
    copy.write_bytes(Path(loaded.fmus["bicycle"]).read_bytes())
    first = pool.unpacked(copy, "bicycle")
    assert pool.unpacked(copy, "bicycle") is first
    data = bytearray(copy.read_bytes())
    copy.write_bytes(bytes(data) + b"\0")  # another file (a zip with a trailing byte still reads)
    assert pool.unpacked(copy, "bicycle").digest != first.digest
    assert dataclasses.is_dataclass(first)
