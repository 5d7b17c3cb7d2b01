"""Rider.fmu, built by build_fmu.py: compliance, feedthrough, state, bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from bicycle import BenchmarkParameters, linear
from cosim.errors import FmuCallError
from cosim.fmi.fmu import Slave
from rider import Measurements, Rider, RiderSettings

pytestmark = pytest.mark.integration

INPUTS = ["x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed"]
OUTPUTS = ["steerTorque", "driveTorque", "rollReference", "headingReference", "lateralError",
           "pathX", "pathY"]
ISSUE_PARAMETERS = ["controller", "maneuver", "laneOffset", "maneuverStart", "turnRadius",
                    "slalomAmplitude", "slalomWavelength", "targetSpeed", "maxSteerTorque",
                    "maxDriveTorque"]


@pytest.fixture(scope="module")
def fmu(fmus) -> Path:
    return fmus["Rider"]


@pytest.fixture(scope="module")
def md(fmu):
    return read_model_description(str(fmu))


def start(fmu: Path, inputs: dict | None = None, **values) -> Slave:
    s = Slave.from_fmu(fmu, "rider")
    s.setup(0.0)
    s.set({**(inputs or {}), **values})
    s.exit_initialization()
    return s


def test_fmpy_validate_finds_no_problems(fmu):
    assert validate_fmu(str(fmu)) == []


def test_model_description_against_fmi2_schema(fmu, fmi2_schema_errors):
    assert fmi2_schema_errors(fmu) == []


def test_interface(md):
    by = {}
    for v in md.modelVariables:
        by.setdefault(v.causality, []).append(v)
    assert [v.name for v in by["input"]] == INPUTS
    assert [v.name for v in by["output"]] == OUTPUTS
    params = {v.name: v for v in by["parameter"]}
    for name in ISSUE_PARAMETERS + ["w", "lambda", "mB", "IFyy"]:
        assert name in params, name
    assert params["controller"].type == "Integer" and params["maneuver"].type == "Integer"
    assert float(params["maxSteerTorque"].start) == 30.0
    assert int(params["controller"].start) == 1
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in units, v.name
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.needsExecutionTool is False
    # no tolerance of its own (the law is exact arithmetic): the bicycle's, for a host that reads one
    assert float(md.defaultExperiment.tolerance) == 1e-8
    assert md.modelExchange is None  # a sampled controller: co-simulation only (docs/interface.md)


def test_outputs_declare_direct_feedthrough(md):
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert deps["steerTorque"] == set(INPUTS)
    assert deps["driveTorque"] == {"speed"}
    assert deps["lateralError"] == {"x", "y", "yaw"}
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(initial) == set(OUTPUTS)
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    for name in OUTPUTS:
        assert initial[name] == deps[name] | parameters


PROBE_POINTS = [
    {"x": 1.0, "y": 0.4, "yaw": 0.2, "roll": 0.05, "roll_rate": -0.1, "steer": 0.03,
     "steer_rate": 0.2, "speed": 4.2},
    {"x": 12.0, "y": 6.0, "yaw": 1.0, "roll": 0.5, "roll_rate": 3.0, "steer": -0.4,
     "steer_rate": 4.0, "speed": 1.5},
    {"x": 30.0, "y": 9.0, "yaw": 3.5, "roll": -0.2, "roll_rate": 0.7, "steer": 0.2,
     "steer_rate": -1.0, "speed": 7.0},
]


@pytest.mark.parametrize("maneuver", range(4))
@pytest.mark.parametrize("controller", range(2))
def test_declared_dependencies_are_complete(maneuver, controller):
    """No input outside COMMAND_DEPENDENCIES changes an output, in any mode, at several points.

    Each input is moved by a little and by a lot (2 pi for angles, which the
    law may wrap); start poses and manoeuvre starts vary too.
    """
    from rider.control import COMMAND_DEPENDENCIES
    p = BenchmarkParameters.benchmark()
    canonical = linear.canonical_matrices(p)
    fields = ("steer_torque", "drive_torque", "roll_reference", "heading_reference", "lateral_error")
    for maneuver_start in (0.0, 1.0):
        settings = RiderSettings(maneuver=maneuver, controller=controller,
                                 maneuver_start=maneuver_start, max_drive_torque=5.0)
        for point in PROBE_POINTS:
            rider = Rider(settings, canonical, p.g, Measurements(yaw=point["yaw"] - 0.3))
            base = rider.commands(0.0, Measurements(**point))
            base_path = rider.path_point(Measurements(**point))
            for name, value in point.items():
                big = 2 * math.pi if name in ("yaw", "roll", "steer") else 1.0
                for change in (1e-4 * (1 + abs(value)), big):
                    m = Measurements(**dict(point, **{name: value + change}))
                    c = rider.commands(0.0, m)
                    for field in fields:
                        if getattr(c, field) != getattr(base, field):
                            assert name in COMMAND_DEPENDENCIES[field], (field, name)
                    if rider.path_point(m) != base_path:
                        assert name in COMMAND_DEPENDENCIES["path_point"], ("path_point", name)


def test_outputs_are_the_control_law(fmu):
    """The FMU computes what the rider package computes (same inputs, same settings)."""
    inputs = {"x": 1.0, "y": 0.3, "yaw": 0.1, "roll": 0.04, "rollRate": -0.2, "steer": 0.02,
              "steerRate": 0.1, "speed": 4.6}
    with start(fmu, maneuver=1) as s:
        s.set(inputs)
        out = dict(zip(OUTPUTS, s.get(OUTPUTS)))
    p = BenchmarkParameters.benchmark()
    rider = Rider(RiderSettings(maneuver=1), linear.canonical_matrices(p), p.g,
                  Measurements(**{"x": 0.0, "y": 0.0, "yaw": 0.0, "speed": 0.0}))
    m = Measurements(x=1.0, y=0.3, yaw=0.1, roll=0.04, roll_rate=-0.2, steer=0.02, steer_rate=0.1,
                     speed=4.6)
    c = rider.commands(0.0, m)
    assert out["steerTorque"] == pytest.approx(c.steer_torque, rel=1e-12)
    assert out["driveTorque"] == pytest.approx(c.drive_torque, rel=1e-12)
    assert out["rollReference"] == pytest.approx(c.roll_reference, rel=1e-12)
    assert out["lateralError"] == pytest.approx(c.lateral_error, rel=1e-12)


def test_torques_saturate(fmu):
    with start(fmu, maxSteerTorque=2.0, maxDriveTorque=5.0) as s:
        s.set({"roll": 0.5, "rollRate": 2.0, "speed": 1.0})
        steer, drive = s.get(["steerTorque", "driveTorque"])
    assert abs(steer) == pytest.approx(2.0)
    assert drive == pytest.approx(5.0)


def test_state_restore_repeats_a_step_bit_for_bit(fmu):
    inputs = {"speed": 4.0, "roll": 0.02, "x": 3.0}
    with start(fmu, inputs, maneuver=1) as s:
        for k in range(20):
            assert s.do_step(k * 0.05, 0.05).status == "ok"
        state = s.get_state()
        data = s.serialize_state(state)
        assert s.do_step(1.0, 0.05).status == "ok"
        first = s.get(OUTPUTS)
        for k in range(5):
            s.set({"speed": 2.0})
            s.do_step(1.05 + k * 0.05, 0.05)
        s.set_state(state)
        assert s.do_step(1.0, 0.05).status == "ok"
        assert s.get(OUTPUTS) == first
        s.free_state(state)
    with start(fmu, targetSpeed=9.0) as fresh:
        restored = fresh.deserialize_state(data)
        fresh.set_state(restored)
        assert fresh.do_step(1.0, 0.05).status == "ok"
        assert fresh.get(OUTPUTS) == first
        fresh.free_state(restored)


def test_speed_loop_integrates_over_steps(fmu):
    """Below target speed the drive torque grows step by step (the integral)."""
    with start(fmu, {"speed": 4.0}, targetSpeed=5.0, speedKp=0.0, speedKi=10.0) as s:
        torques = []
        for k in range(10):
            torques.append(s.get_one("driveTorque"))
            assert s.do_step(k * 0.1, 0.1).status == "ok"
    assert np.allclose(np.diff(torques), 10.0 * 1.0 * 0.1)


@pytest.mark.parametrize(("name", "value", "text"), [
    ("maxSteerTorque", -1.0, "maxSteerTorque = -1.0"),
    ("maneuver", 7, "maneuver = 7"),
    ("mB", 0.0, "mB = 0.0"),
    ("lambda", 3.0, "lambda = 3.0"),
])
def test_invalid_settings_fail_initialization_naming_them(fmu, name, value, text):
    s = Slave.from_fmu(fmu, "rider")
    try:
        s.setup(0.0)
        s.set({name: value})
        with pytest.raises(FmuCallError, match="fmi2ExitInitializationMode") as err:
            s.exit_initialization()
        assert text in str(err.value)
    finally:
        s.free()


def test_non_finite_input_is_refused_and_the_previous_value_stays(fmu):
    with start(fmu, {"speed": 5.0}) as s:
        assert s.do_step(0.0, 0.1).status == "ok"
        before = s.get(OUTPUTS)
        with pytest.raises(FmuCallError, match="status error.*roll = nan refused"):
            s.set({"roll": math.nan})
        assert s.get(OUTPUTS) == before  # outputs not silently NaN
        assert s.do_step(0.1, 0.1).status == "ok"


# -- speeds outside the gain table (issue 29, item 6) ----------------------------------------------------------
@pytest.mark.parametrize(("speed", "said"), [(300.0, "the gains of 12 m/s held above"),
                                             (-5.0, "negative: riding backwards"),
                                             (0.5, "the gains of 1 m/s held below")])
def test_a_start_speed_outside_the_gain_table_is_one_warning_in_the_fmus_log(fmu, speed, said):
    s = start(fmu, {"speed": speed})
    try:
        warnings = [m.text for m in s.messages if m.status == "warning"]
    finally:
        s.free()
    assert len(warnings) == 1, warnings
    assert f"the start speed (input speed) = {speed:g} m/s lies outside the gain table's speeds" in warnings[0]
    assert "gainSpeedMin = 1 to gainSpeedMax = 12 m/s" in warnings[0] and said in warnings[0]


def test_speeds_in_the_table_say_nothing_and_a_target_beyond_it_is_told():
    settings = RiderSettings(target_speed=5.0)
    assert settings.outside_the_gain_table(1.0) == settings.outside_the_gain_table(12.0) == []
    assert settings.outside_the_gain_table(0.0) == []  # at rest: also a host's that sets no input
    told = RiderSettings(target_speed=13.0).outside_the_gain_table(5.0)
    assert told == ["target_speed = 13 m/s lies outside the gain table's speeds, gain_speed_min = 1 to "
                    "gain_speed_max = 12 m/s (the gains of 12 m/s held above)"]


@pytest.mark.parametrize("speed", ["300", "-5"])
def test_the_command_line_and_the_summary_tell_a_start_speed_outside_the_gain_table(workdir, speed):
    import json

    from conftest import run_cli

    done = run_cli("run", "lane-change", "--stop-time", "1", "--no-plots", "--out", f"speed{speed}",
                   "--set", f"bicycle.speed_start={speed}", cwd=workdir)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("warning: ")]
    assert len(lines) == 1 and lines[0].startswith("warning: rider: ") and "1 to gainSpeedMax = 12 m/s" in lines[0]
    summary = json.loads((workdir / f"speed{speed}" / "lane-change.json").read_text())
    assert summary["warnings"] == [lines[0].removeprefix("warning: ")]
    logged = run_cli("run", "lane-change", "--stop-time", "0.02", "--no-plots", "--out", f"logged{speed}",
                     "--set", f"bicycle.speed_start={speed}", "--fmi-logging", cwd=workdir)
    assert any(line.startswith("rider: [warning]") and "gain table" in line for line in logged.stderr.splitlines())
