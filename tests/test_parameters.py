"""Parameter sets: validation, JSON, the Frosali-Ricci conversion, the tables."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math

import pytest

from bicycle import BenchmarkParameters, FrosaliRicciParameters
from bicycle import parameters as P


def test_fields_are_meijaards_table1_in_order(meijaard2007):
    published = [("lam" if k == "lambda" else k) for k in meijaard2007["parameters"]]
    assert [f.name for f in dataclasses.fields(BenchmarkParameters)] == published
    assert BenchmarkParameters.names() == tuple(published)


def test_tables_complete():
    """One ordered table drives the EoM and the FMUs: names, units, descriptions all present."""
    assert [n for n, _, _ in P.PARAMETER_TABLE] == list(BenchmarkParameters.names())
    for table in (P.PARAMETER_TABLE, P.STATE_TABLE, P.INPUT_TABLE):
        for name, unit, description in table:
            assert name and unit and len(description) > 10, name
    from bicycle.model import Inputs, State
    assert [n for n, _, _ in P.STATE_TABLE] == [f.name for f in dataclasses.fields(State)]
    assert [n for n, _, _ in P.INPUT_TABLE] == [f.name for f in dataclasses.fields(Inputs)]


def test_generated_code_takes_parameters_in_table_order():
    from bicycle import _whipple_generated as gen
    source = inspect.getsource(gen.constants)
    assert ", ".join(BenchmarkParameters.names()) + ", = p" in source


def test_benchmark_values(meijaard2007):
    b = BenchmarkParameters.benchmark()
    for key, value in meijaard2007["parameters"].items():
        assert getattr(b, "lam" if key == "lambda" else key) == value


@pytest.mark.parametrize(("field", "value"), [
    ("mB", -85.0), ("mR", 0.0), ("mH", -1e-3), ("mF", 0.0),
    ("rR", 0.0), ("rF", -0.35), ("w", 0.0), ("w", -1.0),
    ("lam", math.pi / 2), ("lam", -2.0),
    ("c", math.nan), ("IBxx", math.nan), ("xH", math.inf), ("g", -9.81),
    ("IRxx", -0.1), ("IRyy", 0.0), ("IFyy", 0.5),  # IFyy > 2 IFxx: triangle inequality
    ("IBxz", 10.0), ("IHxz", 0.05), ("IByy", 30.0), ("IHzz", -0.007), ("IHyy", 0.0),
])
def test_bad_parameter_names_field_and_value(field, value):
    with pytest.raises(ValueError, match=field) as err:
        BenchmarkParameters.benchmark().replace(**{field: value})
    assert repr(value) in str(err.value) or f"{value:g}" in str(err.value)


def test_non_number_rejected():
    with pytest.raises(ValueError, match="mB"):
        BenchmarkParameters.benchmark().replace(mB="85")


def test_thin_disc_on_triangle_inequality_is_accepted():
    # a thin disc: axle moment exactly twice the diametral one
    BenchmarkParameters.benchmark().replace(IRxx=0.06, IRyy=0.12)


def test_json_round_trip(tmp_path):
    b = BenchmarkParameters.benchmark().replace(mB=70.0)
    path = tmp_path / "b.json"
    b.to_json(path, description="lighter rider")
    assert json.loads(path.read_text())["description"] == "lighter rider"
    assert BenchmarkParameters.from_json(path) == b


def test_json_reads_published_file_with_lambda(tmp_path, meijaard2007):
    path = tmp_path / "flat.json"
    path.write_text(json.dumps(meijaard2007["parameters"]))
    assert BenchmarkParameters.from_json(path) == BenchmarkParameters.benchmark()


def test_json_errors_name_the_problem(tmp_path):
    path = tmp_path / "bad.json"
    values = BenchmarkParameters.benchmark().to_dict()
    values.pop("IHxz")
    values["xb"] = 0.3
    path.write_text(json.dumps({"values": values}))
    with pytest.raises(ValueError, match="xb"):
        BenchmarkParameters.from_json(path)
    del values["xb"]
    path.write_text(json.dumps({"values": values}))
    with pytest.raises(ValueError, match="IHxz"):
        BenchmarkParameters.from_json(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="bad.json"):
        BenchmarkParameters.from_json(path)


def test_frosali_ricci_example_geometry():
    fr = FrosaliRicciParameters.paper_example()
    assert (fr.R, fr.Rf, fr.l, fr.d) == (0.35, 0.35, 1.02, 0.05)
    assert math.isclose(fr.eps, 0.1 * math.pi)
    # trail of section 2.2: Rf tan(eps) - d / cos(eps)
    assert math.isclose(fr.trail, 0.35 * math.tan(0.1 * math.pi) - 0.05 / math.cos(0.1 * math.pi))
    assert fr.nominal_pitch == 0.0


def test_frosali_ricci_conversion_geometry():
    """Independent construction of the nominal geometry from the paper's Figure 1 reading."""
    fr = FrosaliRicciParameters.paper_example()
    b = fr.to_benchmark()
    eps = fr.eps
    # C at (l, R); steering axis through C, direction (-sin eps, cos eps); it meets the
    # ground at x = l + R tan(eps).  Front hub E = C + d (cos eps, sin eps) - d tan(eps)
    # (-sin eps, cos eps) = C + (d / cos eps, 0).
    ground_point = fr.l + fr.R * math.tan(eps)
    hub_x = fr.l + fr.d / math.cos(eps)
    assert math.isclose(b.w, hub_x)
    assert math.isclose(b.c, ground_point - hub_x)
    assert b.lam == eps and b.rR == fr.R and b.rF == fr.Rf
    assert math.isclose(b.xB, fr.l / 2) and math.isclose(b.zB, -fr.R)
    assert math.isclose(b.xH, fr.l - fr.h * math.sin(eps))
    assert math.isclose(b.zH, -(fr.R + fr.h * math.cos(eps)))
    assert (b.mR, b.mB, b.mF, b.mH) == (fr.m1, fr.m2, fr.m3, fr.m4)


def test_frosali_ricci_front_frame_inertia_rotation():
    """diag(I7, I7, I8) about the tilted axes: trace kept, steering-axis moment is I8."""
    fr = FrosaliRicciParameters.paper_example()
    b = fr.to_benchmark()
    assert math.isclose(b.IHxx + b.IHyy + b.IHzz, 2 * fr.I7 + fr.I8)
    # moment about the steering axis n = (sin lam, 0, cos lam) in Meijaard's axes (z down)
    n = (math.sin(b.lam), math.cos(b.lam))
    about_axis = b.IHxx * n[0] ** 2 + 2 * b.IHxz * n[0] * n[1] + b.IHzz * n[1] ** 2
    assert math.isclose(about_axis, fr.I8)


def test_frosali_ricci_unequal_wheels_tilts_rear_frame():
    fr = dataclasses.replace(FrosaliRicciParameters.paper_example(), R=0.4, Rf=0.3)
    b = fr.to_benchmark()
    mu0 = math.asin(0.1 / fr.l)
    assert math.isclose(fr.nominal_pitch, mu0)
    assert math.isclose(b.zB, -0.35) and math.isclose(b.xB, 0.5 * fr.l * math.cos(mu0))
    assert math.isclose(b.IBxx + b.IByy + b.IBzz, fr.I3 + 2 * fr.I4)


@pytest.mark.parametrize(("field", "value"), [
    ("m2", -1.0), ("R", 0.0), ("l", 0.0), ("eps", 2.0), ("I6", 1.0), ("I1", math.nan),
])
def test_frosali_ricci_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(FrosaliRicciParameters.paper_example(), **{field: value})


# -- measured bicycles and physical bounds (docs/parameters.md) ------------------------------------------
def _browser(data_dir):
    return json.loads((data_dir / "browser_moore2012.json").read_text())["values"]


def test_a_measured_frame_missing_the_triangle_inequality_is_a_warning_with_its_size(data_dir):
    """Moore's Browser rear frame misses it by 2.3 % of its largest principal moment (measurement error)."""
    from bicycle.parameters import InertiaWarning

    with pytest.warns(InertiaWarning, match=r"IBxx, IByy, IBzz, IBxz .* miss the triangle inequality by 2\.3%"):
        p = BenchmarkParameters(**_browser(data_dir))
    # the principal moments, computed here independently of the check
    ixx, izz, ixz = p.IBxx, p.IBzz, p.IBxz
    half = math.hypot(0.5 * (ixx - izz), ixz)
    i1, i2 = 0.5 * (ixx + izz) - half, 0.5 * (ixx + izz) + half
    assert (p.IByy - i1 - i2) / p.IByy == pytest.approx(0.023, abs=5e-4)


def test_beyond_the_tolerance_the_triangle_inequality_refuses(data_dir):
    from bicycle.parameters import TRIANGLE_TOLERANCE

    values = _browser(data_dir)
    # IByy such that the violation is just above the tolerance
    ixx, izz, ixz = values["IBxx"], values["IBzz"], values["IBxz"]
    half = math.hypot(0.5 * (ixx - izz), ixz)
    values["IByy"] = (ixx + izz) / (1.0 - TRIANGLE_TOLERANCE) * 1.001
    assert values["IByy"] > 0.5 * (ixx + izz) + half
    with pytest.raises(ValueError, match="IByy.*refused beyond 10%"):
        BenchmarkParameters(**values)


def test_the_browser_rides_with_energy_conserved(data_dir):
    """The physics core runs on the measured set: energy is conserved without inputs."""
    import warnings

    from bicycle.parameters import InertiaWarning
    from conftest import energy_drift

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InertiaWarning)
        p = BenchmarkParameters(**_browser(data_dir))
    assert energy_drift(p, 3.0) < 1e-7


@pytest.mark.parametrize(("field", "value"), [
    ("w", 1e-9), ("rR", 1e-9), ("rF", 1e-9), ("mB", 1e300), ("mR", 1e300), ("IBxx", 1e300),
    ("c", 1e6), ("c", -0.5), ("g", 1e300), ("xB", 1e300), ("zH", -1e300),
])
def test_absurd_but_finite_parameters_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=rf"^{field} = ") as err:
        BenchmarkParameters.benchmark().replace(**{field: value})
    assert repr(value) in str(err.value)
