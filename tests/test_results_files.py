"""A run's results carry their units and what was asked of them (--format, --outputs, --input-file,
--fmi-logging; sweep --set).

Units are checked against the FMUs' own modelDescription.xml read here with ElementTree (not through
the master), the Parquet file with pandas and pyarrow, the MAT file with DyMat (an independent reader
of Dymola's and OpenModelica's result files) and scipy; input files against numpy's interp of the
file's rows.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.run import run_scenario


def _declared_units(fmu: Path) -> dict[str, tuple[str, str]]:
    """variable -> (FMI type, unit) as the FMU's model description declares them."""
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for v in root.iter("ScalarVariable"):
        kind = next(iter(v))
        out[v.get("name")] = (kind.tag, kind.get("unit", ""))
    return out


def _csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


@pytest.fixture(scope="module")
def formats_run(system, tmp_path_factory):
    """The straight push (its rider's torque has a -0.0) for 1 s in all three formats."""
    out = tmp_path_factory.mktemp("formats")
    result, files = run_scenario("straight-push", ssp=system, out=out, plot=False, stop_time=1.0,
                                 format=["csv,parquet", "mat"])
    return result, files, out


def test_every_format_carries_every_columns_unit_as_the_fmus_declare_it(formats_run, fmus):
    result, files, out = formats_run
    declared = {f"{c}.{n}": t for c, fmu in (("bicycle", fmus["Bicycle"]), ("rider", fmus["Rider"]))
                for n, t in _declared_units(fmu).items()}
    assert [p.suffix for p in files.files] == [".csv", ".parquet", ".mat"]
    header, _ = _csv(out / "straight-push.csv")
    summary = json.loads((out / "straight-push.json").read_text())
    columns = summary["columns"]
    assert [c["name"] for c in columns] == header
    assert columns[0]["unit"] == "s"
    for c in columns[1:]:
        assert (c["type"], c["unit"]) == declared[c["name"]], c["name"]
    assert {c["name"]: c["unit"] for c in columns}["bicycle.roll"] == "rad"  # the names mean what they say
    assert {c["name"]: c["type"] for c in columns}["bicycle.fallen"] == "Boolean"

    import pyarrow.parquet as pq

    schema = pq.read_schema(out / "straight-push.parquet")
    for c in columns:
        field = schema.field(c["name"])
        assert (field.metadata or {}).get(b"unit", b"").decode() == c["unit"], c["name"]
    assert json.loads(schema.metadata[b"units"])["bicycle.speed"] == declared["bicycle.speed"][1] == "m/s"
    assert str(schema.field("bicycle.fallen").type) == "bool"

    import DyMat

    mat = DyMat.DyMatFile(str(out / "straight-push.mat"))
    for c in columns[1:]:
        assert mat.description(c["name"]).endswith(f"[{c['unit']}]") == bool(c["unit"]), c["name"]


def test_every_format_holds_the_csvs_numbers(formats_run):
    result, files, out = formats_run
    header, rows = _csv(out / "straight-push.csv")
    table = np.array(rows, dtype=float)
    assert table.shape == (result.n_rows, len(result.columns) + 1)
    assert len(table) == 101

    import pandas as pd

    frame = pd.read_parquet(out / "straight-push.parquet")
    assert list(frame.columns) == header
    for j, name in enumerate(header):
        assert np.array_equal(frame[name].to_numpy(dtype=float), table[:, j]), name

    import DyMat
    import scipy.io

    mat = DyMat.DyMatFile(str(out / "straight-push.mat"))
    assert np.array_equal(mat.abscissa("bicycle.roll", valuesOnly=True), table[:, 0])
    for j, name in enumerate(header[1:], start=1):
        assert np.array_equal(mat.data(name), table[:, j]), name
    raw = scipy.io.loadmat(out / "straight-push.mat")
    assert [s.strip() for s in raw["Aclass"]] == ["Atrajectory", "1.1", "", "binTrans"]


def test_booleans_are_whole_numbers_and_no_value_is_negative_zero(formats_run):
    result, _, out = formats_run
    values = result.values
    assert np.any((values == 0) & np.signbit(values)), "the run should have a -0.0 for this test to mean anything"
    text = (out / "straight-push.csv").read_text()
    assert "-0.0," not in text and "-0.0\n" not in text
    header, rows = _csv(out / "straight-push.csv")
    fallen = header.index("bicycle.fallen")
    assert {r[fallen] for r in rows} == {"0"}
    speed = header.index("bicycle.speed")
    assert all("." in r[speed] or "e" in r[speed] for r in rows)  # Reals stay Reals


def test_outputs_choose_the_columns_of_every_file(system, tmp_path):
    wanted = ["bicycle.steer", "bicycle.roll", "rider.steerTorque"]
    _, files = run_scenario("lane-change", ssp=system, out=tmp_path, plot=False, stop_time=0.5,
                            format=["csv", "parquet", "mat"], outputs=["bicycle.steer,bicycle.roll", wanted[2]])
    header, rows = _csv(tmp_path / "lane-change.csv")
    assert header == ["time", *wanted]
    import DyMat
    import pandas as pd

    assert list(pd.read_parquet(tmp_path / "lane-change.parquet").columns) == header
    assert sorted(DyMat.DyMatFile(str(tmp_path / "lane-change.mat")).names()) == sorted(wanted)
    summary = json.loads((tmp_path / "lane-change.json").read_text())
    assert summary["max_abs_roll"] == pytest.approx(max(abs(float(r[2])) for r in rows))


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cosim", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, check=False)


def test_an_unknown_output_or_format_is_one_line_naming_it(system, tmp_path):
    done = _cli("run", "lane-change", "--ssp", str(system), "--no-plots", "--outputs", "bicycle.rol",
                cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "'bicycle.rol'" in done.stderr and "bicycle.roll" in done.stderr
    assert not (tmp_path / "results" / "lane-change.csv").exists()
    done = _cli("run", "lane-change", "--ssp", str(system), "--format", "csv,hdf5", cwd=tmp_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "'hdf5'" in done.stderr


def test_an_input_file_drives_an_input_linearly_between_its_rows(system, tmp_path):
    rows = [(0.0, 0.0), (0.5, 0.0), (0.5, 0.4), (0.73, 0.4), (1.0, -0.2), (1.3, 0.0)]
    path = tmp_path / "push.csv"
    path.write_text("time,bicycle.steerTorque\n" + "".join(f"{t},{v}\n" for t, v in rows))
    result, _ = run_scenario("lane-change", ssp=system, out=tmp_path / "out", plot=False, stop_time=2.0,
                             without=["rider"], input_file=path)
    t, torque = result.t, result.series("bicycle.steerTorque")
    times, values = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    after_jump = t >= 0.5 - 1e-12
    expected = np.where(after_jump, np.interp(t, times[2:], values[2:]), np.interp(t, times[:2], values[:2]))
    assert np.allclose(torque, expected, rtol=0, atol=1e-12)
    assert torque[np.searchsorted(t, 0.5)] == 0.4 and torque[np.searchsorted(t, 0.49)] == 0.0  # the jump
    assert torque[-1] == 0.0  # held after the last row
    assert result.series("bicycle.roll")[-1] != 0.0  # and the bicycle felt it


@pytest.mark.parametrize(("text", "args", "said"), [
    ("time,bicycle.steerTorque\n0,0\n1,1\n", (), "driven by rider.steerTorque"),
    ("time,bicycle.roll\n0,0\n1,1\n", ("--without", "rider"), "not a Real input"),
    ("time,bicycle.steerTorque\n0,0\n1,x\n", ("--without", "rider"), "line 3, column bicycle.steerTorque: 'x'"),
    ("time,bicycle.steerTorque\n1,0\n0,1\n", ("--without", "rider"), "line 3: time 0.0 is before"),
    ("t,bicycle.steerTorque\n0,0\n", ("--without", "rider"), "the first column must be time"),
])
def test_a_bad_input_file_is_one_line_naming_the_file_and_the_place(system, tmp_path, text, args, said):
    (tmp_path / "in.csv").write_text(text)
    done = _cli("run", "lane-change", "--ssp", str(system), "--no-plots", "--input-file", "in.csv", *args,
                cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("error: --input-file in.csv") and said in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1


def test_fmi_logging_shows_every_call_and_gives_the_same_rows(system, tmp_path):
    done = _cli("run", "lane-change", "--ssp", str(system), "--no-plots", "--stop-time", "0.1",
                "--fmi-logging", "--out", "logged", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    for component in ("bicycle", "rider"):
        steps = [x for x in lines if x.startswith(f"{component}: fmi2DoStep(")]
        assert len(steps) == 10 and all(x.endswith(") -> OK") for x in steps)
        assert any(x.startswith(f"{component}: fmi2Instantiate(") for x in lines)
        assert any(x.startswith(f"{component}: fmi2SetDebugLogging(") for x in lines)
    assert any(x.startswith("bicycle: fmi2DoStep(c=0x") and x.endswith(
        ", currentCommunicationPoint=0.05, communicationStepSize=0.01, noSetFMUStatePriorToCurrentPoint=1) -> OK")
        for x in lines)
    plain = _cli("run", "lane-change", "--ssp", str(system), "--no-plots", "--stop-time", "0.1", "--out",
                 "plain", cwd=tmp_path)
    assert plain.stderr == ""
    assert (tmp_path / "logged" / "lane-change.csv").read_bytes() == (tmp_path / "plain" /
                                                                      "lane-change.csv").read_bytes()


SWEEP = """scenario = "lane-change"
stop_time = 1.0
{fixed}
[axes]
"bicycle.speed_start" = [4.0, 5.0]
"""


def test_sweep_set_is_the_sweep_files_set(system, tmp_path):
    (tmp_path / "a.toml").write_text(SWEEP.format(fixed='[set]\n"rider.lqrRollScale" = 0.15\n'))
    (tmp_path / "b.toml").write_text(SWEEP.format(fixed=""))
    (tmp_path / "plain.toml").write_text(SWEEP.format(fixed=""))
    for name, extra in (("a", ()), ("b", ("--set", "rider.lqrRollScale=0.15")), ("plain", ())):
        done = _cli("sweep", f"{name}.toml", "--ssp", str(system), "--workers", "1", "--out", name, *extra,
                    cwd=tmp_path)
        assert done.returncode == 0, done.stderr

    def metrics(name: str) -> list[dict]:
        with (tmp_path / name / f"{name}.csv").open() as f:
            return [{k: v for k, v in r.items() if k not in ("command", "wall_time")} for r in csv.DictReader(f)]

    assert metrics("a") == metrics("b")
    assert metrics("a") != metrics("plain")  # the value changed the rides


def test_sweep_set_refuses_an_axis_and_a_name_no_case_could_take(system, tmp_path):
    (tmp_path / "s.toml").write_text(SWEEP.format(fixed=""))
    done = _cli("sweep", "s.toml", "--ssp", str(system), "--set", "bicycle.speed_start=3", cwd=tmp_path)
    assert done.returncode == 2 and "the sweep varies it" in done.stderr and done.stderr.count("\n") == 1
    done = _cli("sweep", "s.toml", "--ssp", str(system), "--set", "bicycle.pitch_start=0", cwd=tmp_path)
    assert done.returncode == 2 and "no variable 'pitch_start' on 'bicycle'" in done.stderr
    assert done.stderr.count("\n") == 1
    assert not (tmp_path / "results" / "s.csv").exists()  # refused before any case ran


def test_an_input_file_is_read_row_by_row_and_bounded(tmp_path, monkeypatch):
    from cosim.engine import input_file
    from cosim.errors import ScenarioError

    path = tmp_path / "in.csv"
    path.write_text("time,bicycle.steerTorque\n\n0,0\n0.5,1\n\n0.25,2\n")
    with pytest.raises(ScenarioError, match=r"line 6: time 0\.25 is before the line above's \(0\.5\)"):
        input_file.read_input_file(path)  # the blank lines counted: the message names the file's own line
    path.write_text("time,bicycle.steerTorque\n" + "".join(f"{k},0\n" for k in range(11)))
    monkeypatch.setattr(input_file, "MAX_ROWS", 10)
    with pytest.raises(ScenarioError, match="more than the 10 rows an input file may have"):
        input_file.read_input_file(path)
    monkeypatch.setattr(input_file, "MAX_ROWS", 11)
    table = input_file.read_input_file(path)
    assert table.times.tolist() == list(map(float, range(11)))
