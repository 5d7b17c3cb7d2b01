"""A third party's FMU beside the bicycle: a Discard (issue 34, item 5), outputs of any names (item 9).

``ctl`` (tests/support/discarding_fmu.py, built from C) discards the step from t = 0.05 s; its output
``u`` is the time its outputs hold.  The bicycle steps first (neither has direct feedthrough: the
system's order), so that when ``ctl`` discards, the bicycle has already reached t + h.  Whatever time
``ctl`` says it reached, the CSV's times increase and each row holds one time's values: no row labelled
with the step's start holds the bicycle's values of its end.  Both stepping loops (C and Python), both
orderings, through the command line.  Its outputs named ``été``, ``日本``, ``🚲``, ``°C`` go into every
format that can hold them; a MAT file cannot hold ``日本`` and ``🚲``: one line each, before the run.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest
from conftest import run_cli
from support import discarding_fmu

from bicycle_fmi.system.write import write_ssp

pytestmark = pytest.mark.integration

SCENARIO = """description = "The bicycle beside a component that discards"
system = "{ssp}"
stop_time = 0.2
step = 0.01
algorithm = "{algorithm}"

[parameters.bicycle]
speed_start = 5.0

[parameters.ctl]
discardAt = {discard_at}
reached = {reached}
terminate = {terminate}
"""


@pytest.fixture(scope="module")
def system(tmp_path_factory, fmus) -> Path:
    folder = tmp_path_factory.mktemp("discard")
    fmu = discarding_fmu.build(folder)
    if fmu is None:
        pytest.skip("no C compiler to build the discarding FMU")
    return write_ssp(folder / "WithCtl.ssp", {"bicycle": fmus["Bicycle"], "ctl": fmu}, [], stop_time=0.2,
                     step_size=0.01)


def _run(tmp_path: Path, system: Path, name: str, *, algorithm: str, reached: float, discard_at: float = 0.05,
         terminate: int = 0, python: bool = False) -> tuple[list[str], list[list[float]]]:
    (tmp_path / f"{name}.toml").write_text(SCENARIO.format(ssp=system, algorithm=algorithm, reached=reached,
                                                           discard_at=discard_at, terminate=terminate))
    env = {**os.environ, **({"COSIM_STEPPING": "python"} if python else {})}
    done = run_cli("run", f"{name}.toml", "--no-plots", "--out", "out", cwd=tmp_path, env=env)
    assert "Traceback" not in done.stderr, done.stderr
    with (tmp_path / "out" / f"{name}.csv").open(newline="") as f:
        rows = list(csv.reader(f, quoting=csv.QUOTE_NONNUMERIC))
    return rows[0], rows[1:]


@pytest.fixture(scope="module")
def whole() -> dict:
    """The rides in which ctl never discards, by (ordering, loop)."""
    return {}


@pytest.mark.parametrize("python", [False, True], ids=["C loop", "Python loop"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("reached", [0.0, 0.5])
def test_the_times_increase_and_each_row_holds_one_times_values(system, tmp_path, algorithm, reached, python,
                                                                whole):
    key = (algorithm, python)
    if key not in whole:  # the reference of each loop and ordering, once
        whole[key] = _run(tmp_path, system, "whole", algorithm=algorithm, reached=0.0, discard_at=1.0,
                          python=python)
    header, full = whole[key]
    assert len(full) == 21  # the reference: ctl never discards
    _, rows = _run(tmp_path, system, "discarded", algorithm=algorithm, reached=reached, python=python)
    times = [r[0] for r in rows]
    assert all(b > a for a, b in zip(times, times[1:])), times
    u, x = header.index("ctl.u"), header.index("bicycle.x")
    assert all(r[u] == r[0] for r in rows), "ctl's outputs hold the row's time"
    assert rows[:6] == full[:6]  # to t = 0.05 s, the same rows
    if reached == 0.0:
        assert len(rows) == 6 and times[-1] == 0.05  # nothing reached beyond the step's start: no row
    else:
        assert len(rows) == 7 and times[-1] == pytest.approx(0.055, abs=1e-15)
        assert rows[-1][x] == full[5][x]  # the bicycle's values of t = 0.05 s, held (not those of 0.06 s)


def test_a_terminating_discard_at_the_steps_start_ends_the_run_with_its_rows(system, tmp_path):
    _, rows = _run(tmp_path, system, "terminated", algorithm="gauss-seidel", reached=0.0, terminate=1)
    assert [r[0] for r in rows] == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]


NAMES = ("été", "日本", "🚲", "°C")


@pytest.fixture(scope="module")
def named(tmp_path_factory, fmus) -> Path:
    folder = tmp_path_factory.mktemp("named")
    fmu = discarding_fmu.build(folder, NAMES)
    if fmu is None:
        pytest.skip("no C compiler to build the FMU")
    return write_ssp(folder / "Named.ssp", {"bicycle": fmus["Bicycle"], "ctl": fmu}, [], stop_time=0.2,
                     step_size=0.01)


def test_outputs_of_any_names_in_every_format_that_holds_them_else_one_line_each(named, tmp_path):
    (tmp_path / "named.toml").write_text(SCENARIO.format(ssp=named, algorithm="gauss-seidel", reached=0,
                                                         discard_at=1.0, terminate=0))
    done = run_cli("run", "named.toml", "--no-plots", "--format", "csv,mat", "--out", "mat", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith("error: --format mat: column ") for line in lines)
    assert "'ctl.日本'" in lines[0] and "'ctl.🚲'" in lines[1] and "Latin-1" in lines[0]
    assert not (tmp_path / "mat").exists() or not list((tmp_path / "mat").iterdir())  # before the run
    done = run_cli("run", "named.toml", "--no-plots", "--format", "csv,parquet,mat", "--outputs",
                   "ctl.été,ctl.°C,bicycle.x", "--out", "mat", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    import DyMat
    import pandas as pd

    mat = DyMat.DyMatFile(str(tmp_path / "mat" / "named.mat"))
    assert sorted(mat.names()) == sorted(["ctl.été", "ctl.°C", "bicycle.x"])
    assert list(mat.data("ctl.°C")) == [7.0] * 21
    done = run_cli("run", "named.toml", "--no-plots", "--format", "csv,parquet", "--out", "all", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    frame = pd.read_parquet(tmp_path / "all" / "named.parquet")
    with (tmp_path / "all" / "named.csv").open(encoding="utf-8", newline="") as f:
        header = next(csv.reader(f))
    for k, name in enumerate(NAMES):
        assert f"ctl.{name}" in header and list(frame[f"ctl.{name}"]) == [4.0 + k] * 21
