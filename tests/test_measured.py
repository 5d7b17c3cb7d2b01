"""Moore's measured bicycles (BicycleParameters, Moore 2012): by name, as .ssv files, in the co-simulation.

The reference for the eigenvalues is BicycleParameters' own benchmark-form
model (``bicycleparameters.bicycle.benchmark_par_to_canonical``, Meijaard's
closed-form canonical matrices), independent of this project's linearization
of its nonlinear equations.  ``bicycleparameters`` is in the ``dev`` extra.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import energy_drift, run_cli as cli
from scipy.optimize import linear_sum_assignment

from bicycle import BenchmarkParameters, linear
from bicycle.measured import MEASURED, measured, measured_values
from bicycle.parameters import InertiaWarning

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_SETS = ("Benchmark", "Browser", "Browserins", "Crescendo", "Fisher", "Pista", "Rigid", "Silver",
                "Yellow", "Yellowrev")
SPEEDS = (2.0, 5.0, 8.0)


def quiet(name: str) -> BenchmarkParameters:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InertiaWarning)
        return measured(name)


def test_every_set_the_package_installs_is_available():
    import bicycleparameters

    folder = Path(bicycleparameters.__file__).parent / "app-data" / "bicycles"
    installed = {p.name for p in folder.iterdir() if (p / "Parameters" / f"{p.name}Benchmark.txt").is_file()}
    assert installed == set(PACKAGE_SETS)
    assert set(PACKAGE_SETS) <= set(MEASURED)


@pytest.mark.parametrize("name", list(MEASURED))
def test_each_set_loads_and_warns_only_where_its_inertias_miss_the_triangle_inequality(name):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = BenchmarkParameters.from_bicycleparameters(name)
    warned = [w for w in caught if issubclass(w.category, InertiaWarning)]
    assert bool(warned) == (name in ("Browser", "Yellow", "Yellowrev")), [str(w.message) for w in warned]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InertiaWarning)
        again = BenchmarkParameters.from_bicycleparameters(name.lower())
    assert p == again


def test_the_benchmark_set_is_meijaards_table_1(meijaard2007):
    published = {("lam" if k == "lambda" else k): v for k, v in meijaard2007["parameters"].items()}
    values = measured_values("Benchmark")
    for key, value in published.items():
        assert values[key] == pytest.approx(value, rel=2e-3, abs=1e-4), key  # the package rounds to 4 digits


def test_browser_matches_the_issue_and_moore_2012(data_dir):
    # the values of tests/data/browser_moore2012.json, typed from Moore (2012)
    reference = json.loads((data_dir / "browser_moore2012.json").read_text())["values"]
    assert measured_values("Browser") == pytest.approx(reference, abs=1e-4)


def test_an_unknown_name_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"'Stratos'.*Browser, Browserins"):
        measured("Stratos")


@pytest.mark.parametrize("name", list(MEASURED))
def test_eigenvalues_equal_those_of_bicycleparameters_benchmark_model(name):
    from bicycleparameters.bicycle import ab_matrix, benchmark_par_to_canonical

    p = quiet(name)
    reference_matrices = benchmark_par_to_canonical(dict(measured_values(name)))
    for v in SPEEDS:
        a, _ = ab_matrix(*[np.asarray(m, dtype=float) for m in reference_matrices], v, p.g)
        reference = np.linalg.eigvals(a)
        ours = linear.eigenvalues(p, v)
        cost = np.abs(ours[:, None] - reference[None, :])
        rows, cols = linear_sum_assignment(cost)
        worst = float(np.max(cost[rows, cols] / np.maximum(1.0, np.abs(reference[cols]))))
        assert worst < 1e-8, (name, v, ours, reference)


@pytest.mark.parametrize("name", ["Browser", "BrowserJason", "Yellowrev"])
def test_the_nonlinear_model_rides_each_with_energy_conserved(name):
    assert energy_drift(quiet(name), 2.0) < 1e-7


# -- the .ssv files -----------------------------------------------------------------------------------
def test_the_bundled_ssv_files_are_what_the_script_writes(tmp_path):
    sys.path.insert(0, str(ROOT / "derivation"))
    try:
        import measured_ssv
    finally:
        sys.path.remove(str(ROOT / "derivation"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InertiaWarning)
        written = measured_ssv.write_all(tmp_path)
    bundled = sorted((ROOT / "cosim" / "parameters").glob("*.ssv"))
    assert [p.name for p in bundled] == sorted(p.name for p in written)
    for path in written:
        assert path.read_bytes() == (ROOT / "cosim" / "parameters" / path.name).read_bytes(), path.name


@pytest.mark.parametrize("name", list(MEASURED))
def test_each_ssv_file_reads_back_to_the_packages_values(name):
    from cosim.system.ssp import read_ssv

    values = read_ssv(ROOT / "cosim" / "parameters" / f"{name.lower()}.ssv")
    expected = {("lambda" if k == "lam" else k): v for k, v in measured_values(name).items()}
    assert values == expected  # exactly: the files carry round-tripping decimals


def test_read_ssv_lists_problems_naming_the_file(tmp_path):
    from cosim.errors import SspError
    from cosim.system.ssp import read_ssv

    bad = tmp_path / "bad.ssv"
    bad.write_text('<?xml version="1.0"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
                   'SystemStructureParameterValues" version="1.0" name="x"><ssv:Parameters>'
                   '<ssv:Parameter name="w"><ssv:Real value="wide"/></ssv:Parameter>'
                   '</ssv:Parameters></ssv:ParameterSet>', encoding="utf-8")
    with pytest.raises(SspError, match="bad.ssv") as err:
        read_ssv(bad)
    assert "'w'" in str(err.value)
    with pytest.raises(SspError, match="not found"):
        read_ssv(tmp_path / "missing.ssv")


# -- the co-simulation takes them ----------------------------------------------------------------------


@pytest.mark.integration
def test_parameters_option_equals_setting_every_value_on_bicycle_and_rider(workdir):
    from cosim.system.ssp import read_ssv

    path = ROOT / "cosim" / "parameters" / "browser.ssv"
    base = ("run", "lane-change", "--stop-time", "1.5")
    by_file = cli(*base, "--parameters", str(path), "--out", "file", cwd=workdir)
    by_name = cli(*base, "--parameters", "browser", "--out", "name", cwd=workdir)
    sets = [f"{c}.{k}={v!r}" for c in ("bicycle", "rider") for k, v in read_ssv(path).items()]
    by_set = cli(*base, *[a for s in sets for a in ("--set", s)], "--out", "set", cwd=workdir)
    default = cli(*base, "--out", "default", cwd=workdir)
    for done in (by_file, by_name, by_set, default):
        assert done.returncode == 0, done.stderr
    csv = {d: (workdir / d / "lane-change.csv").read_text() for d in ("file", "name", "set", "default")}
    assert csv["file"] == csv["name"] == csv["set"]
    assert csv["file"] != csv["default"]  # the Browser rides differently from the benchmark bicycle
    summary = json.loads((workdir / "name" / "lane-change.json").read_text())
    assert any("InertiaWarning" in w and "2.3%" in w for w in summary["warnings"])


@pytest.mark.integration
@pytest.mark.parametrize(("args", "expected"), [
    (("--parameters", "stratos"), "no bundled set of that name (bundled: benchmark, browser"),
    (("--parameters", "rear=browser"), "--parameters browser: rear: no component 'rear'"),
    (("--parameters", "bicycle=" + str(ROOT / "tests" / "data" / "meijaard2007.json")), "malformed XML"),
])
def test_parameters_option_problems_are_one_line(workdir, args, expected):
    done = cli("run", "lane-change", *args, cwd=workdir)
    assert done.returncode == 2
    assert expected in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
