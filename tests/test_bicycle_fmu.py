"""Bicycle.fmu, built by build_fmu.py, through fmpy (and OSP libcosim)."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from bicycle import BenchmarkParameters, linear, model
from bicycle.eom import PitchError
from bicycle.simulator import SINGULARITY_LIMIT
from cosim.errors import FmuCallError
from cosim.fmi.fmu import Slave

pytestmark = pytest.mark.integration

PARAMETERS = ["w", "c", "lambda", "g", "rR", "mR", "IRxx", "IRyy", "xB", "zB", "mB", "IBxx", "IByy",
              "IBzz", "IBxz", "xH", "zH", "mH", "IHxx", "IHyy", "IHzz", "IHxz", "rF", "mF", "IFxx",
              "IFyy"]
START = ["x_start", "y_start", "yaw_start", "roll_start", "steer_start", "rollRate_start",
         "steerRate_start", "speed_start", "rollLimit", "tolerance"]
INPUTS = ["steerTorque", "rollTorque", "driveTorque", "lateralForce"]
OUTPUTS = ["x", "y", "yaw", "roll", "pitch", "steer", "rearWheelAngle", "frontWheelAngle",
           "yawRate", "rollRate", "pitchRate", "steerRate", "rearWheelRate", "speed",
           "frontContactX", "frontContactY", "kineticEnergy", "potentialEnergy", "fallen"]
STATE_OUTPUTS = [n for n in OUTPUTS if n != "fallen"]


@pytest.fixture(scope="module")
def fmu(fmus) -> Path:
    return fmus["Bicycle"]


@pytest.fixture(scope="module")
def md(fmu):
    return read_model_description(str(fmu))


def start(fmu: Path, name: str = "bicycle", setup_tolerance: float | None = None, **values) -> Slave:
    s = Slave.from_fmu(fmu, name)
    s.setup(0.0, setup_tolerance)
    if values:
        s.set(values)
    s.exit_initialization()
    return s


def run(s: Slave, t_end: float, h: float, names=STATE_OUTPUTS) -> tuple[np.ndarray, np.ndarray]:
    """Step with fixed h from the slave's time to t_end; rows of outputs including t0."""
    t0 = s.time
    n = round((t_end - t0) / h)
    times, rows = [t0], [s.get(names)]
    for k in range(n):
        t = t0 + k * h
        outcome = s.do_step(t, h)
        assert outcome.status == "ok", outcome
        times.append(t0 + (k + 1) * h)
        rows.append(s.get(names))
    return np.array(times), np.array(rows, dtype=float)


@pytest.fixture(params=["native", "python"])
def backend(request, monkeypatch) -> str:
    """Run the test with the FMU's steps in the native kernel, then in Python (BICYCLE_BACKEND)."""
    monkeypatch.setenv("BICYCLE_BACKEND", request.param)
    return request.param


# -- compliance ------------------------------------------------------------------------
def test_fmpy_validate_finds_no_problems(fmu):
    assert validate_fmu(str(fmu)) == []


def test_model_description_against_fmi2_schema(fmu, fmi2_schema_errors):
    assert fmi2_schema_errors(fmu) == []


def test_interface_names(md):
    by_causality: dict[str, list[str]] = {}
    for v in md.modelVariables:
        by_causality.setdefault(v.causality, []).append(v.name)
    assert by_causality["parameter"] == PARAMETERS + START
    assert by_causality["input"] == INPUTS
    assert by_causality["output"] == OUTPUTS


def test_variables_described_with_defined_units(md):
    units = {u.name for u in md.unitDefinitions}
    assert {"m", "rad", "rad/s", "m/s", "kg", "kg.m2", "N", "N.m", "J", "m/s2"} <= units
    for v in md.modelVariables:
        assert v.description and len(v.description) > 8, v.name
        if v.type == "Real":
            assert v.unit in units, v.name
            assert v.variability in ("fixed", "continuous"), v.name
    unit = {v.name: v.unit for v in md.modelVariables}
    assert unit["lambda"] == "rad" and unit["IBxx"] == "kg.m2" and unit["g"] == "m/s2"
    assert unit["steerTorque"] == "N.m" and unit["lateralForce"] == "N"
    assert unit["speed"] == "m/s" and unit["kineticEnergy"] == "J" and unit["rollRate"] == "rad/s"


def test_unit_definitions_si_exponents(md):
    exps = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert (exps["N.m"].kg, exps["N.m"].m, exps["N.m"].s) == (1, 2, -2)
    assert (exps["N"].kg, exps["N"].m, exps["N"].s) == (1, 1, -2)
    assert exps["rad/s"].rad == 1 and exps["rad/s"].s == -1


def test_ranges(md):
    v = {x.name: x for x in md.modelVariables}
    # a quantity that must be positive: the smallest positive double as its (inclusive) minimum
    for name in ("mR", "mB", "mH", "mF", "IRxx", "IFyy"):
        assert float(v[name].min) == sys.float_info.min, name
    # the documented physical bounds (docs/parameters.md)
    for name, low, high in (("w", 0.1, 10.0), ("rR", 0.01, 5.0), ("rF", 0.01, 5.0), ("mB", sys.float_info.min, 1e4),
                            ("IBxz", -1e4, 1e4), ("zH", -100.0, 100.0), ("g", 0.0, 100.0)):
        assert (float(v[name].min), float(v[name].max)) == (low, high), name
    assert (float(v["lambda"].min), float(v["lambda"].max)) == (-1.5, 1.5)
    assert float(v["rollLimit"].max) == math.pi / 2  # pi/2 itself: a roll limit of pi/2 is allowed
    assert float(v["steer_start"].max) == math.nextafter(math.pi / 2, 0.0)  # below pi/2: open interval
    assert float(v["kineticEnergy"].min) == 0.0
    for name, bound in (("steerTorque", 1e4), ("rollTorque", 1e4), ("driveTorque", 1e4), ("lateralForce", 1e5)):
        assert (float(v[name].min), float(v[name].max)) == (-bound, bound), name


def test_start_values_are_the_benchmark(md):
    start_values = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    for name, value in BenchmarkParameters.benchmark().to_dict().items():
        assert start_values["lambda" if name == "lam" else name] == value
    assert start_values["speed_start"] == 5.0 and start_values["rollLimit"] == 1.2
    assert start_values["tolerance"] == 1e-8


def test_model_structure(md):
    index = {v.name: i for i, v in enumerate(md.modelVariables, start=1)}
    outputs = [u.variable.name for u in md.outputs]
    assert outputs == OUTPUTS
    assert all(u.dependencies == [] for u in md.outputs)  # states: no input feeds through
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(initial) == set(OUTPUTS)
    assert initial["x"] == {"x_start"}
    assert initial["roll"] == {"roll_start"}
    assert initial["fallen"] == set()
    # pitch: the geometry only (roll, steer and the lengths that place the wheels)
    assert initial["pitch"] == {"roll_start", "steer_start", "w", "c", "lambda", "rR", "rF"}
    assert {"mB", "IBxx", "g"} <= initial["kineticEnergy"] | initial["potentialEnergy"]
    assert "g" in initial["potentialEnergy"] and "g" not in initial["kineticEnergy"]
    assert "speed_start" in initial["rearWheelRate"]
    assert all(index[n] for n in initial)  # every name is a variable


def test_capabilities_and_metadata(md):
    cs = md.coSimulation
    assert cs.needsExecutionTool is False
    assert cs.canGetAndSetFMUstate is True and cs.canSerializeFMUstate is True
    assert cs.canHandleVariableCommunicationStepSize is True
    assert cs.canInterpolateInputs is False
    assert md.author and md.version and md.license and md.description and md.copyright
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 10.0, 0.01)


# -- behaviour ---------------------------------------------------------------------------
def test_outputs_consistent_after_initialization(fmu):
    p = BenchmarkParameters.benchmark()
    values = {"roll_start": 0.3, "steer_start": 0.2, "rollRate_start": -0.4, "steerRate_start": 0.7,
              "speed_start": 4.0, "yaw_start": 0.5, "x_start": 1.0, "y_start": -2.0}
    with start(fmu, **values) as s:
        out = dict(zip(OUTPUTS, s.get(OUTPUTS)))
    ref = model.initial_state(p, speed=4.0, roll=0.3, steer=0.2, roll_rate=-0.4, steer_rate=0.7,
                              yaw=0.5, x=1.0, y=-2.0)
    d = model.derivatives(p, ref)
    kinetic, potential = model.energy(p, ref)
    fx, fy = model.front_contact(p, ref)
    assert out["pitch"] == pytest.approx(ref.pitch, abs=1e-15)
    assert out["speed"] == pytest.approx(4.0, rel=1e-14)
    assert out["rearWheelRate"] == pytest.approx(ref.rear_wheel_rate, rel=1e-14)
    assert out["yawRate"] == pytest.approx(d.yaw, rel=1e-12)
    assert out["pitchRate"] == pytest.approx(d.pitch, rel=1e-12)
    assert out["kineticEnergy"] == pytest.approx(kinetic, rel=1e-14)
    assert out["potentialEnergy"] == pytest.approx(potential, rel=1e-14)
    assert (out["frontContactX"], out["frontContactY"]) == pytest.approx((fx, fy), abs=1e-14)
    assert out["fallen"] is False


@pytest.mark.parametrize(("speed", "t_end"), [(5.0, 10.0), (3.0, 3.0)])
def test_small_perturbation_follows_linear_theory(fmu, speed, t_end, backend):
    """Roll rate 1e-4 rad/s: self-stable at 5 m/s, weave-unstable at 3 m/s."""
    p = BenchmarkParameters.benchmark()
    with start(fmu, speed_start=speed, rollRate_start=1e-4) as s:
        t, rows = run(s, t_end, 0.01, ["roll", "steer"])
    a, _ = linear.state_space(p, speed)
    x0 = np.array([0.0, 0.0, 1e-4, 0.0])
    lin = np.array([(expm(a * ti) @ x0)[:2] for ti in t])
    for j in range(2):
        peak = np.abs(lin[:, j]).max()
        assert np.abs(rows[:, j] - lin[:, j]).max() < 0.01 * peak
    if speed == 3.0:  # the weave grows: the comparison is not trivially small
        assert np.abs(lin[-1, 0]) > np.abs(lin[:50, 0]).max()


def _fall_time_reference(p: BenchmarkParameters, roll_limit: float) -> float:
    """Fall time by scipy's DOP853 at tight tolerance: |roll| = limit, |steer| = pi/2 or det A_d small."""
    s0 = model.initial_state(p, speed=3.0, roll=0.01)
    wh = model.whipple(p)

    def event(_t, y):
        g = min(roll_limit - abs(y[3]), math.pi / 2 - abs(y[4]))
        try:
            return min(g, wh.singularity_measure(y[3], y[4]) - SINGULARITY_LIMIT)
        except PitchError:
            return g
    event.terminal = True
    sol = solve_ivp(model.reduced_rhs(wh), (0.0, 20.0), model.to_reduced(s0), method="DOP853",
                    rtol=1e-12, atol=1e-12, events=event)
    return float(sol.t_events[0][0])


def test_weave_grows_until_the_bicycle_falls(fmu, backend):
    """From 3 m/s with roll 0.01 rad: a clean end with fallen = true and the fall time."""
    h = 0.01
    with start(fmu, speed_start=3.0, roll_start=0.01, tolerance=1e-10) as s:
        t, outcome = 0.0, None
        for k in range(2000):
            t = k * h
            outcome = s.do_step(t, h)
            if outcome.status != "ok":
                break
        assert outcome.status == "discard" and outcome.terminated
        roll, steer, fallen = s.get(["roll", "steer", "fallen"])
        assert fallen is True
        # outputs hold the state at the fall: here the front wheel turned across the frame
        # before |roll| reached 1.2 rad, and close to |steer| = pi/2 the rolling
        # constraints became singular (det A_d at SINGULARITY_LIMIT of upright)
        assert abs(abs(steer) - math.pi / 2) < 0.02 and 0.5 < abs(roll) < 1.2  # noqa: PLR2004
        assert "rolling constraints became singular" in outcome.message
        match = re.search(r"at t = ([0-9.]+) s", outcome.message)
        assert match, outcome.message
        t_fall = float(match.group(1))
        assert t <= t_fall <= t + h
        assert abs(t_fall - _fall_time_reference(BenchmarkParameters.benchmark(), 1.2)) < 1e-6
        # fmi2LastSuccessfulTime is the fall instant, the time the outputs hold
        assert outcome.time == pytest.approx(t_fall, abs=1e-9)
        # the instance is in Step Failed: a further step is an illegal call, refused with
        # fmi2Error; the state stays readable
        with pytest.raises(FmuCallError, match="fmi2DoStep is not allowed in state Step Failed"):
            s.do_step(t + h, h)
        assert s.get_one("roll") == roll


def test_energy_conserved_at_default_tolerance(fmu, backend):
    with start(fmu, speed_start=5.0, roll_start=0.2) as s:
        _, rows = run(s, 10.0, 0.01, ["kineticEnergy", "potentialEnergy", "roll"])
    total = rows[:, 0] + rows[:, 1]
    assert np.abs(total - total[0]).max() / total[0] < 1e-7
    assert np.ptp(rows[:, 2]) > 0.1  # it really moved


def test_communication_step_does_not_set_the_accuracy(fmu):
    tol = 1e-8
    finals = []
    for h in (0.001, 0.01, 0.1):
        with start(fmu, speed_start=5.0, roll_start=0.2, steerRate_start=0.5) as s:
            _, rows = run(s, 5.0, h)
        finals.append(rows[-1])
    finals = np.array(finals)
    scale = np.maximum(1.0, np.abs(finals).max(axis=0))
    assert (np.ptp(finals, axis=0) / scale).max() < tol


def test_variable_communication_steps(fmu):
    """Steps from 1e-5 s to 1 s in one run land on the same state as fixed 10 ms steps."""
    rng = np.random.default_rng(1)
    steps = list(rng.choice([1e-5, 3e-4, 0.01, 0.05, 0.3, 1.0], size=40))
    t_end = float(np.sum(steps))
    with start(fmu, speed_start=4.5, roll_start=0.1) as s:
        t = 0.0
        for h in steps:
            assert s.do_step(t, h).status == "ok"
            t += h
        a = np.array(s.get(STATE_OUTPUTS))
    with start(fmu, speed_start=4.5, roll_start=0.1) as s:
        t = 0.0
        while t < t_end - 1e-12:
            h = min(0.01, t_end - t)
            assert s.do_step(t, h).status == "ok"
            t += h
        b = np.array(s.get(STATE_OUTPUTS))
    # many seconds of riding: the global error may grow to a few times the tolerance
    assert t_end > 5.0
    assert (np.abs(a - b) / np.maximum(1.0, np.abs(b))).max() < 5e-8


def test_setup_experiment_tolerance_takes_precedence(fmu):
    def final(**kw):
        setup = kw.pop("setup", None)
        with start(fmu, setup_tolerance=setup, speed_start=5.0, roll_start=0.2, **kw) as s:
            _, rows = run(s, 3.0, 0.5, ["roll"])
        return rows[-1, 0]
    loose_by_setup = final(setup=1e-3)
    loose_by_parameter = final(tolerance=1e-3)
    tight = final(setup=1e-11, tolerance=1e-3)
    assert loose_by_setup == loose_by_parameter
    assert loose_by_setup != tight
    assert abs(final() - tight) < 1e-7


def test_state_restore_repeats_a_step_bit_for_bit(fmu, backend):
    with start(fmu, speed_start=4.0, roll_start=0.15) as s:
        run(s, 1.0, 0.05)
        s.set({"steerTorque": 0.3})
        state = s.get_state()
        data = s.serialize_state(state)
        assert s.do_step(1.0, 0.37).status == "ok"
        first = s.get(OUTPUTS)
        s.set({"steerTorque": -5.0})
        run(s, 2.0, 0.1)
        s.set_state(state)
        assert s.get_one("steerTorque") == 0.3
        assert s.do_step(1.0, 0.37).status == "ok"
        assert s.get(OUTPUTS) == first
        s.free_state(state)
    with start(fmu, speed_start=9.0) as fresh:  # different start: everything must come from the state
        restored = fresh.deserialize_state(data)
        fresh.set_state(restored)
        assert fresh.do_step(1.0, 0.37).status == "ok"
        assert fresh.get(OUTPUTS) == first
        fresh.free_state(restored)


def test_serialized_state_is_plain_json(fmu):
    with start(fmu) as s:
        state = s.get_state()
        data = s.serialize_state(state)
        s.free_state(state)
    # the front's header (magic, format, GUID, ...), the slave's JSON, an 8-byte checksum
    assert data.startswith(b"BFMUSTAT")
    decoded = json.loads(data[data.index(b"{"):-8].decode("utf-8"))
    assert decoded["simulator"]["t"] == 0.0


# -- bad input ---------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "value"), [("mB", -85.0), ("lambda", 2.0), ("rF", 0.0),
                                             ("IBxz", 10.0), ("tolerance", 0.0),
                                             ("roll_start", 1.3), ("rollLimit", 2.0),
                                             ("tolerance", 5e-324)])
def test_invalid_parameters_fail_initialization_naming_them(fmu, name, value):
    """fmi2Error naming the variable; the instance stays in Initialization Mode, fixable."""
    s = Slave.from_fmu(fmu, "bicycle")
    try:
        s.setup(0.0)
        s.set({name: value})
        with pytest.raises(FmuCallError, match="fmi2ExitInitializationMode") as err:
            s.exit_initialization()
        errors = [m.text for m in s.messages if m.status == "error"]
        assert errors and name in errors[0] and (repr(value) in errors[0] or str(value) in errors[0])
        assert name in str(err.value) and "status error" in str(err.value)
        s.set({name: float(s.variables[name].start)})
        s.exit_initialization()  # fixed, the same instance goes on
        assert s.do_step(0.0, 0.01).status == "ok"
    finally:
        s.free()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_refused_and_the_previous_value_stays(fmu, bad):
    with start(fmu, speed_start=5.0, roll_start=0.1) as s:
        run(s, 1.0, 0.1)
        s.set({"steerTorque": 0.25})
        with pytest.raises(FmuCallError, match="status error.*steerTorque = (nan|inf|-inf) refused"):
            s.set({"steerTorque": bad})
        assert s.get_one("steerTorque") == 0.25
        assert s.do_step(1.0, 0.1).status == "ok"


@pytest.mark.parametrize(("name", "value"), [("steerTorque", 1e308), ("rollTorque", -1e308),
                                           ("driveTorque", 1e5), ("lateralForce", -2e5)])
def test_an_absurd_input_is_refused_at_the_step_naming_it_and_the_state_stays(fmu, name, value, md):
    var = {v.name: v for v in md.modelVariables}[name]
    assert float(var.min) <= 0.0 <= float(var.max) and not float(var.min) <= value <= float(var.max)
    with start(fmu, speed_start=5.0, roll_start=0.1) as s:
        run(s, 0.5, 0.1)
        before = s.get(OUTPUTS)
        s.set({name: value})
        with pytest.raises(FmuCallError, match=rf"status error.*input {name} = {re.escape(repr(value))} at t = 0.5 s: "
                                               r"outside its physical bounds"):
            s.do_step(0.5, 0.1)
        assert s.get(OUTPUTS) == before
        s.set({name: 0.0})
        assert s.do_step(0.5, 0.1).status == "ok"  # the instance goes on


@pytest.mark.parametrize("h", [0.0, -0.01, math.nan, math.inf])
def test_bad_step_size_is_refused_and_changes_nothing(fmu, h):
    with start(fmu) as s:
        run(s, 0.5, 0.1)
        before = s.get(OUTPUTS)
        with pytest.raises(FmuCallError, match="status error.*communicationStepSize"):
            s.do_step(0.5, h)
        assert s.get(OUTPUTS) == before
        assert s.do_step(0.5, 0.1).status == "ok"  # the instance goes on


def test_step_from_wrong_time_is_refused(fmu):
    with start(fmu) as s:
        with pytest.raises(FmuCallError, match="status error.*currentCommunicationPoint = 0.3"):
            s.do_step(0.3, 0.1)
        assert s.do_step(0.0, 0.1).status == "ok"


# -- instances ---------------------------------------------------------------------------
def test_instances_are_independent(fmu):
    a_alone = None
    with start(fmu, "a", speed_start=3.0, roll_start=0.05) as a:
        _, rows = run(a, 1.0, 0.01)
        a_alone = rows[-1]
    a = start(fmu, "a", speed_start=3.0, roll_start=0.05)
    b = start(fmu, "b", speed_start=6.0, roll_start=-0.2, mB=70.0)
    try:
        for k in range(100):  # the same communication points as run()
            b.set({"steerTorque": 1.0})
            assert a.do_step(k * 0.01, 0.01).status == "ok"
            assert b.do_step(k * 0.01, 0.01).status == "ok"
        assert np.array_equal(np.array(a.get(STATE_OUTPUTS)), a_alone)
        assert b.get_one("speed") != a.get_one("speed")
    finally:
        a.free()
        b.free()


MEMORY_PROBE = """
import gc, os, sys, tempfile
from pathlib import Path
from cosim.fmi.fmu import Slave, unpack
fmu = Path(sys.argv[1])
unpacked = unpack(fmu, Path(tempfile.mkdtemp()), "bicycle")
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
def cycle():
    s = Slave(unpacked, "bicycle")
    s.setup(0.0)
    s.set({"roll_start": 0.1})
    s.exit_initialization()
    s.do_step(0.0, 0.01)
    s.terminate()
    s.free()
for _ in range(150):  # warm up the allocator's arenas and the caches
    cycle()
gc.collect()
before, objects = rss(), len(gc.get_objects())
for _ in range(200):
    cycle()
gc.collect()
print(rss() - before, len(gc.get_objects()) - objects)
"""


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs Linux /proc")
def test_instantiate_and_free_200_times_without_memory_growth(fmu, tmp_path):
    """RSS after 200 more instantiate/free cycles, once the allocator has warmed up.

    Measured in a fresh process, so that nothing else the test session does
    moves the numbers.  One live instance occupies about 190 kB; a leaked
    instance per cycle would add 38 MB.  What remains per cycle is pythonfmu's
    binary keeping a list of the slave class's MRO (one object, under 1 kB).
    """
    import subprocess
    import sys
    script = tmp_path / "memory_probe.py"
    script.write_text(MEMORY_PROBE)
    done = subprocess.run([sys.executable, str(script), str(fmu)], capture_output=True, text=True,
                          timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    growth, objects = (float(v) for v in done.stdout.split())
    assert growth < 1.0, f"{growth:.2f} MB after 200 cycles"
    assert objects <= 2 * 200


# -- another master ------------------------------------------------------------------------
def test_libcosim_gives_the_same_outputs(fmu, md):
    libcosim = pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    names = ["roll", "steer", "x", "y", "yaw", "speed", "kineticEnergy"]
    vr = {v.name: v.valueReference for v in md.modelVariables}
    h, n = 0.01, 150
    ex = CosimExecution.from_step_size(step_size=int(round(h * 1e9)))
    index = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmu), instance_name="bicycle"))
    ex.real_initial_value(slave_index=index, variable_reference=vr["roll_start"], value=0.1)
    ex.real_initial_value(slave_index=index, variable_reference=vr["speed_start"], value=4.0)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    ours = []
    for _ in range(n):
        assert ex.step(step_count=1)
        ours.append(observer.last_real_values(slave_index=index,
                                              variable_references=[vr[k] for k in names]))
    del ex, libcosim
    with start(fmu, roll_start=0.1, speed_start=4.0) as s:
        _, rows = run(s, n * h, h, names)
    np.testing.assert_allclose(np.array(ours), rows[1:], rtol=1e-12, atol=1e-12)


# -- refused initialization in a plain fmpy host ------------------------------------------------
FATAL_THEN_REUSE = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
folder = extract(path)
for i in range(3):  # a fatal initialization, then freeInstance, as a careless host would
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="Bicycle", instanceName="b")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["mB"]], [-85.0])
    try:
        fmu.exitInitializationMode()
    except FMICallException as err:
        assert err.status == 3, err.status  # fmi2Error: a refused value, the instance survives
    fmu.freeInstance()
fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="Bicycle", instanceName="b")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
for k in range(10):
    fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
print("speed", fmu.getReal([vr["speed"]])[0])
fmu.terminate()
fmu.freeInstance()
"""


def test_freeing_a_refused_instance_does_not_crash_the_host(fmu, tmp_path):
    """Instances whose initialization was refused are freed, and the next one runs."""
    import subprocess
    import sys
    script = tmp_path / "fatal_then_reuse.py"
    script.write_text(FATAL_THEN_REUSE)
    done = subprocess.run([sys.executable, str(script), str(fmu)], capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "speed 5.0" in done.stdout


def test_malformed_serialized_state_is_reported(fmu):
    with start(fmu) as s:
        with pytest.raises(FmuCallError, match="fmi2DeSerializeFMUstate.*status error") as err:
            s.deserialize_state(b"{not json")
        assert "too short to be a serialized state" in str(err.value)


# -- the two paths ------------------------------------------------------------------------------
def _ride(fmu: Path, backend: str, monkeypatch) -> tuple[np.ndarray, bytes]:
    monkeypatch.setenv("BICYCLE_BACKEND", backend)
    with start(fmu, speed_start=4.0, roll_start=0.2, steerRate_start=0.5) as s:
        s.set({"steerTorque": 0.4, "driveTorque": 1.0})
        _, rows = run(s, 1.0, 0.01)
        state = s.get_state()
        data = s.serialize_state(state)
        s.free_state(state)
        return rows, data


def _restored_ride(fmu: Path, data: bytes) -> np.ndarray:
    """From a serialized state at t = 1 s, 0.5 s more."""
    with start(fmu, speed_start=9.0) as s:
        restored = s.deserialize_state(data)
        s.set_state(restored)
        s.free_state(restored)
        rows = []
        for k in range(50):
            assert s.do_step(1.0 + k * 0.01, 0.01).status == "ok"
            rows.append(s.get(STATE_OUTPUTS))
        return np.array(rows)


def test_native_and_python_fmus_agree_and_exchange_states(fmu, monkeypatch):
    native_rows, native_state = _ride(fmu, "native", monkeypatch)
    python_rows, python_state = _ride(fmu, "python", monkeypatch)
    np.testing.assert_allclose(native_rows, python_rows, rtol=1e-9, atol=1e-9)
    for data in (native_state, python_state):  # each state, restored in both paths
        runs = []
        for backend in ("native", "python"):
            monkeypatch.setenv("BICYCLE_BACKEND", backend)
            runs.append(_restored_ride(fmu, data))
        np.testing.assert_allclose(runs[0], runs[1], rtol=1e-9, atol=1e-9)


def test_the_fmu_runs_the_native_kernel_by_default(fmu, monkeypatch):
    monkeypatch.delenv("BICYCLE_BACKEND", raising=False)
    s = Slave.from_fmu(fmu, "bicycle")
    try:
        s.setup(0.0)
        s.exit_initialization()
        assert not [m for m in s.messages if "the steps run in Python" in m.text]
    finally:
        s.free()
    monkeypatch.setenv("BICYCLE_BACKEND", "python")
    s = Slave.from_fmu(fmu, "bicycle")
    try:
        s.setup(0.0)
        s.exit_initialization()
        said = [m.text for m in s.messages if "the steps run in Python" in m.text]
        assert said == ["the steps run in Python (BICYCLE_BACKEND=python)"]
    finally:
        s.free()
