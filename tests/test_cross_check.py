"""The FMI cross-check package (python -m bicycle_fmi.builder --cross-check) follows the cross-check rules' layout.

What is checked, per FMU (modelica/fmi-cross-check, FMI-CROSS-CHECK-RULES.md 4.1, section 9.1):

* the folder is ``fmus/2.0/cs/linux64/<tool>/<version>/<Model>/`` and holds
  exactly ``<Model>.fmu``, ``<Model>_in.csv``, ``<Model>_ref.csv``,
  ``<Model>_ref.opt``, ``ReadMe.md``, ``<Model>_cc.sh`` and, when the
  Compliance Checker ran, ``<Model>_cc.log`` and ``<Model>_cc.csv``;
* fmpy's own validation of a vendor folder (``validate_test_fmu``: model
  description, FMI version and type, sizes, ``_ref.opt`` elements, the CSVs'
  names and monotonic time) finds no problem;
* the CSVs follow appendix B: quoted header, time first, names of the FMU,
  ``_in.csv`` names every input, ``_ref.csv`` at most 10 variables from
  StartTime to StopTime;
* the experiment run again with fmpy from ``_in.csv`` and ``_ref.opt``
  agrees with ``_ref.csv`` in the cross-check's tolerance band
  (``fmpy.util.validate_result``: no sample outside) and to RelTol;
* the checker's log reports no errors, its results reach StopTime.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.util import validate_result
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file

ROOT = Path(__file__).resolve().parents[1]
CHECKER = os.environ.get("FMUCHECK") or shutil.which("fmuCheck")  # the FMU Compliance Checker, if installed

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def package(fmus, tmp_path_factory):
    from bicycle_fmi.builder import cross_check, reproducible

    root = tmp_path_factory.mktemp("cross-check")
    version = reproducible.package_version(ROOT)
    return root, version, cross_check.write_cross_check(root, fmus, version, CHECKER)


@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_layout_and_files(package, name):
    root, version, folders = package
    folder = folders[name]
    assert folder == root / "fmus" / "2.0" / "cs" / "linux64" / "bicycle-fmu" / version / name
    expected = {f"{name}.fmu", f"{name}_in.csv", f"{name}_ref.csv", f"{name}_ref.opt", "ReadMe.md",
                f"{name}_cc.sh"}
    if CHECKER:
        expected |= {f"{name}_cc.log", f"{name}_cc.csv"}
    assert {p.name for p in folder.iterdir()} == expected
    assert validate_test_fmu(str(folder)) == []
    readme = (folder / "ReadMe.md").read_text()
    assert "the FMU's own run through fmpy" in readme
    assert ("Compliance Checker (" in readme) == bool(CHECKER)


@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_csv_rules(package, name):
    folder = package[2][name]
    md = read_model_description(str(folder / f"{name}.fmu"))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    names = {v.name for v in md.modelVariables}
    opts = read_ref_opt_file(str(folder / f"{name}_ref.opt"))
    for suffix in ("_in.csv", "_ref.csv"):
        header = (folder / f"{name}{suffix}").read_text().splitlines()[0].split(",")
        assert all(h.startswith('"') and h.endswith('"') for h in header)
        header = [h.strip('"') for h in header]
        assert header[0] == "time" and set(header[1:]) <= names
        if suffix == "_in.csv":
            assert sorted(header[1:]) == sorted(inputs)
        else:
            assert len(header) - 1 <= 10
            ref = read_csv(folder / f"{name}{suffix}")
            assert ref["time"][0] == opts["StartTime"] and ref["time"][-1] == pytest.approx(opts["StopTime"])


@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_rerun_agrees_with_the_reference(package, name):
    folder = package[2][name]
    opts = read_ref_opt_file(str(folder / f"{name}_ref.opt"))
    ref = read_csv(folder / f"{name}_ref.csv")
    result = simulate_fmu(str(folder / f"{name}.fmu"), start_time=opts["StartTime"], stop_time=opts["StopTime"],
                          step_size=opts["StepSize"], output_interval=opts["StepSize"],
                          input=read_csv(folder / f"{name}_in.csv"), output=list(ref.dtype.names[1:]))
    assert validate_result(result, ref, stop_time=opts["StopTime"]) == 0
    for column in ref.dtype.names[1:]:
        scale = max(np.abs(ref[column]).max(), 1e-12)
        np.testing.assert_allclose(result[column], ref[column], rtol=0, atol=opts["RelTol"] * scale)


@pytest.mark.skipif(not CHECKER, reason="no FMU Compliance Checker (set FMUCHECK)")
@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_the_checker_found_no_errors(package, name):
    folder = package[2][name]
    log = (folder / f"{name}_cc.log").read_text()
    assert "0 Error(s)" in log
    cc = read_csv(folder / f"{name}_cc.csv")
    opts = read_ref_opt_file(str(folder / f"{name}_ref.opt"))
    assert cc["time"][-1] == pytest.approx(opts["StopTime"])
