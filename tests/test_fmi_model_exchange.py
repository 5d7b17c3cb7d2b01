"""Bicycle.fmu's Model Exchange (docs/interface.md): its description, calling sequence, fall event and hosts.

* fmpy validates the model description; the probe (``support/fmi_probe.py``)
  drives the front in its own process as a careless host would;
* the project's C host of Model Exchange (``host/me_host.c``: RK4 of a fixed
  step, sign changes of the event indicators located by bisection) rides as
  scipy's DOP853 on the Python backend's equations does (not the kernel the
  FMU evaluates), to the fall and its time;
* fmpy's CVode gives the co-simulation run's roll, steer and speed to 1e-6 at
  every communication point, and its fall time to 1e-6 s, with both
  tolerances at 1e-12;
* no call of a host's integrator reaches the Python slave.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp
from support.c_host import run_me_host
from support.fall_event import fall_event
from support.slave_calls import Counter, python_slave

from bicycle import BenchmarkParameters, model
from bicycle.simulator import state_outputs
from cosim.fmi.fmu import Slave

pytestmark = pytest.mark.integration

HERE = Path(__file__).parent
STATES = ["x", "y", "yaw", "roll", "steer", "rearWheelAngle", "frontWheelAngle", "rollRate", "steerRate",
          "rearWheelRate"]
HALF_PI = math.pi / 2


@pytest.fixture(scope="module")
def fmu(fmus) -> Path:
    return fmus["Bicycle"]


@pytest.fixture(scope="module")
def extracted(extracted_bicycle) -> Path:
    return extracted_bicycle[1]


def probe(fmu: Path, scenario: str, **env: str) -> dict:
    done = subprocess.run([sys.executable, str(HERE / "support" / "fmi_probe.py"), str(fmu), scenario],
                          capture_output=True, text=True, timeout=300, check=False, env={**os.environ, **env})
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])


# -- the model description ---------------------------------------------------------------------------
def test_fmpy_validates_both_interfaces(fmu):
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    me, cs = md.modelExchange, md.coSimulation
    assert me.modelIdentifier == cs.modelIdentifier == "Bicycle"  # one binary
    assert me.canGetAndSetFMUstate and me.canSerializeFMUstate and not me.needsExecutionTool
    assert md.numberOfContinuousStates == 10 and md.numberOfEventIndicators == 3
    states = [u.variable.derivative.name for u in md.derivatives]
    assert states == STATES  # the reduced state, in the kernel's order
    units = {u.variable.name: u.variable.unit for u in md.derivatives}
    assert units["der(x)"] == "m/s" and units["der(roll)"] == "rad/s" and units["der(rollRate)"] == "rad/s2"


# -- the calling sequence ----------------------------------------------------------------------------
def test_each_mode_allows_its_calls_and_refuses_the_others_naming_them(fmu):
    r = probe(fmu, "me_calling_sequence")
    refused = {
        "derivatives_instantiated": "fmi2GetDerivatives is not allowed in state Instantiated",
        "do_step": "fmi2DoStep is a co-simulation function, but this instance was made for Model Exchange",
        "status_kind": "fmi2GetRealStatus is a co-simulation function",
        "states_event": "fmi2SetContinuousStates is not allowed in state Event Mode",
        "completed_event": "fmi2CompletedIntegratorStep is not allowed in state Event Mode",
        "new_discrete_continuous": "fmi2NewDiscreteStates is not allowed in state Continuous-Time Mode",
        "parameter_continuous": "mB is a fixed parameter and cannot be set in state Continuous-Time Mode",
        "wrong_nx": "fmi2GetDerivatives: nx = 3, but Bicycle has 10 continuous states",
        "wrong_ni": "fmi2GetEventIndicators: ni = 2, but Bicycle has 3 event indicators",
        "non_finite_state": "x[3] (roll) = nan refused: states must be finite",
        "input_beyond_bounds": "steerTorque = 1000000000.0 at t = 0.0 s: outside its physical bounds "
                               "[-10000.0, 10000.0]",
        "set_time_terminated": "fmi2SetTime is not allowed in state Terminated",
        "derivatives_of_cs": "fmi2GetDerivatives is a Model Exchange function, but this instance was made "
                             "for co-simulation",
        "enter_event_of_cs": "fmi2EnterEventMode is a Model Exchange function",
    }
    for case, words in refused.items():
        assert r[case]["status"] == 3 and len(r[case]["errors"]) == 1 and words in r[case]["errors"][0], case
    assert r["nominals"] == [0, [1.0] * 10]  # allowed before initialization
    # Initialization Mode: the states and indicators of the values set
    status, x = r["states_initialization"]
    assert status == 0 and x[3] == 0.2 and x[9] == pytest.approx(4.0 / 0.3)  # roll; rear wheel rate from speed
    status, z = r["indicators_initialization"]
    assert status == 0 and z[0] == pytest.approx(1.2 - 0.2) and z[1] == HALF_PI and 0.9 < z[2] < 1.0
    assert r["exit"] == 0 and r["new_discrete_states"] == [0, {"needed": 0, "terminate": 0}]
    assert r["states_kept"] and r["input_kept"] == [0, 0.0]  # what was refused changed nothing
    # a steer torque set in Continuous-Time Mode drives the derivatives at once
    status, dx = r["derivatives"]
    assert status == 0 and dx[0] == pytest.approx(4.0) and dx[7] == r["der_roll_rate"][1] != 0.0
    assert r["completed"] == [0, 0, 0] and r["terminate"] == 0 and r["derivatives_terminated"] == 0


def test_the_fall_is_a_state_event_that_ends_the_simulation(fmu):
    r = probe(fmu, "me_fall_is_a_state_event")
    assert r["fallen_before"] == [0, 0]
    assert r["indicators"][1][0] == pytest.approx(0.5 - 0.55)  # rollLimit - |roll| < 0: stepped over it
    assert r["completed"] == [0, 0, 0]  # no step event: the zero is the host's to find (here: the sign)
    assert r["new_discrete_states"] == [0, {"needed": 0, "terminate": 1}]
    (status, message), = r["logged"]
    assert status == 0 and message.startswith("fmi2NewDiscreteStates: the bicycle fell: |roll| reached "
                                              "rollLimit at t = 0.75 s (event indicator 1 reached zero")
    assert r["fallen"] == [0, 1] and r["again"] == [0, {"needed": 0, "terminate": 1}]
    assert r["enter_continuous"] == 0 and r["completed_after"] == [0, 0, 1]
    for case in ("states_after", "time_after"):  # never integrated past the fall
        assert r[case]["status"] == 3, case
        assert "the simulation ended at t = 0.75 s" in r[case]["errors"][0], case
    assert r["time_same"] == 0 and r["roll"] == [0, 0.55] and r["terminate"] == 0


def test_an_fmu_state_restores_the_continuous_states_and_keeps_to_its_interface(fmu):
    r = probe(fmu, "me_state_roundtrip")
    assert [r[k] for k in ("get", "serialize", "set", "deserialize", "set_deserialized")] == [0] * 5
    assert r["restored"] and r["restored_deserialized"] and r["roll"] == [0, 0.25]
    # into a new instance still in Initialization Mode: it goes on from the state, in Continuous-Time Mode
    assert r["into_fresh"] == [0, 0] and r["fresh_roll"] == [0, 0.25] and r["fresh_states"]
    assert r["fresh_derivatives"] == 0
    assert r["into_cs"] == 3 and "a state of a Model Exchange instance" in r["into_cs_errors"][0]
    assert r["cs_into_me"] == 3 and "a state of a co-simulation instance" in r["cs_into_me_errors"][0]


# -- integrators of the host's -------------------------------------------------------------------------
def _dop853(roll: float, speed: float, limit: float, lam: float | None, stop: float):
    """scipy's DOP853 on the Python backend's reduced equations with the three fall events (docs/falls.md)."""
    p = BenchmarkParameters.benchmark()
    if lam is not None:
        p = p.__class__(**{**p.to_dict(), "lam": lam})
    wh = model.whipple(p, "python")
    start = model.to_reduced(model.initial_state(p, roll=roll, speed=speed))
    ref = solve_ivp(model.reduced_rhs(wh), (0.0, stop), start, method="DOP853", rtol=1e-12, atol=1e-12,
                    events=fall_event(wh, limit), dense_output=True)
    fall = ref.t_events[0][0] if len(ref.t_events[0]) else None
    return wh, ref.sol, fall


# roll [rad], speed [m/s], rollLimit [rad], lambda (None: the benchmark's), the host's step [s]: upright
# and stable, a fall by rollLimit, by the singular constraints (where the dependent speeds grow fast before
# the fall: shorter steps); the nearly horizontal steer axis, ill-conditioned there to 1e-5 (tests/test_falls.py),
# is fmpy's below
RIDES = [(0.05, 4.5, 1.2, None, 1e-3), (0.3, 2.0, 0.5, None, 1e-3), (1.0, 5.0, HALF_PI, None, 1e-4)]


@pytest.mark.parametrize(("roll", "speed", "limit", "lam", "h"), RIDES)
def test_the_c_host_rides_as_scipy_does_without_the_kernel(me_host, fmu, extracted, roll, speed, limit, lam, h):
    starts = {"roll_start": roll, "speed_start": speed, "rollLimit": limit} | ({"lambda": lam} if lam else {})
    stop = 10.0
    names = ["roll", "steer", "rollRate", "steerRate", "rearWheelRate", "speed"]
    done = run_me_host(me_host, fmu, extracted, [*names, "fallen"], starts, stop, h)
    assert done.returncode == 0, done.stderr[-3000:]
    rows = np.loadtxt(done.stdout.splitlines(), delimiter=",", comments="#")
    end = float(done.stdout.splitlines()[-1].split()[-1])
    wh, sol, fall = _dop853(roll, speed, limit, lam, stop)
    states = sol(rows[:, 0])
    expected = np.column_stack([states[3], states[4], states[7], states[8], states[9],
                                [state_outputs(wh, y)["speed"] for y in states.T]])
    # the states to the error of RK4; the speed (of the dependent pitch rate) scaled by its size: near the
    # singular constraints it is ill-conditioned (a 1e-10 rad of steer there is 1e-6 m/s)
    np.testing.assert_allclose(rows[:, 1:6], expected[:, :5], rtol=0, atol=1e-7)
    np.testing.assert_allclose(rows[:, 6], expected[:, 5], rtol=1e-6, atol=1e-7)
    if fall is None:
        assert end == pytest.approx(stop) and not rows[:, 7].any()
    else:
        assert end == pytest.approx(fall, abs=1e-7) and rows[-1, 7] == 1 and not rows[:-1, 7].any()


@pytest.mark.slow
def test_no_invalid_memory_access_in_a_model_exchange_loop_under_valgrind(me_host, fmu, extracted):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    from support.c_host import clean_env

    done = run_me_host(me_host, fmu, extracted, ["roll", "speed", "fallen"],
                       {"roll_start": 0.3, "speed_start": 2.0, "rollLimit": 0.5}, 2.0, 0.005,
                       env=clean_env(PYTHONMALLOC="malloc"),
                       wrapper=("valgrind", "-q", "--undef-value-errors=no", "--error-exitcode=9",
                                f"--suppressions={HERE / 'host' / 'valgrind.supp'}"))
    assert done.returncode == 0, done.stderr[-5000:]
    assert "Invalid" not in done.stderr
    assert done.stdout.splitlines()[-1] != "# end 2.0"  # it fell, through the event


def _co_simulation(fmu: Path, starts: dict[str, float], stop: float, h: float) -> tuple[np.ndarray, float | None]:
    """The co-simulation run: rows (t, roll, steer, speed) at every communication point, and the fall time."""
    names = ["roll", "steer", "speed"]
    with Slave.from_fmu(fmu, "cs") as s:
        s.setup(0.0)
        s.set({**starts, "tolerance": 1e-12})
        s.exit_initialization()
        rows = [[0.0, *s.get(names)]]
        for k in range(round(stop / h)):
            outcome = s.do_step(k * h, h)
            if outcome.status != "ok":
                return np.array(rows), outcome.time
            rows.append([(k + 1) * h, *s.get(names)])
    return np.array(rows), None


# the edge of the domain (tests/test_falls.py, docs/falls.md): a long ride to its fall, a release at each
# end of the speeds, and on a nearly horizontal steer axis
EDGE = [(0.8, 8.0, None), (-1.2, 2.0, None), (1.5, 0.5, None), (0.3, 8.0, 1.5), (-1.5, 5.0, 1.5)]


@pytest.mark.parametrize(("roll", "speed", "lam"), EDGE)
def test_fmpy_cvode_gives_the_co_simulation_run(fmu, roll, speed, lam):
    starts = {"roll_start": roll, "speed_start": speed, "rollLimit": HALF_PI} | ({"lambda": lam} if lam else {})
    h, stop = 0.01, 10.0
    cs, fall = _co_simulation(fmu, starts, stop, h)
    # output every ms: fmpy's CVode takes at most 500 steps to the next output, too few near some folds
    me = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-12,
                           stop_time=stop, output_interval=h / 10, start_values=starts, record_events=True,
                           output=["roll", "steer", "speed"])
    on_grid = {round(t / h): i for i, t in enumerate(me["time"]) if abs(t / h - round(t / h)) < 1e-9}
    common = [(i, on_grid[round(t / h)]) for i, t in enumerate(cs[:, 0]) if round(t / h) in on_grid]
    assert len(common) == len(cs)
    for column, name in enumerate(("roll", "steer", "speed"), start=1):
        got = np.array([me[name][j] for _, j in common])
        np.testing.assert_allclose(got, cs[[i for i, _ in common], column], rtol=0, atol=1e-6, err_msg=name)
    assert fall is not None and me["time"][-1] == pytest.approx(fall, abs=1e-6)


# -- no Python per call ----------------------------------------------------------------------------------
def test_no_call_of_an_integrator_reaches_python(fmu, extracted):
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    instance = FMU2Model(guid=md.guid, unzipDirectory=str(extracted), modelIdentifier="Bicycle",
                         instanceName="counted")
    instance.instantiate()
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    instance.setReal([vr["roll_start"], vr["speed_start"], vr["rollLimit"]], [0.3, 2.0, 0.5])
    instance.exitInitializationMode()
    instance.newDiscreteStates()
    instance.enterContinuousTimeMode()
    counter = Counter(python_slave("Bicycle"))
    outputs = [vr[v.name] for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    derivatives = [vr[f"der({n})"] for n in STATES]
    from ctypes import c_double
    x, dx, z = (c_double * 10)(), (c_double * 10)(), (c_double * 3)()
    instance.getContinuousStates(x, 10)
    t, h, fell = 0.0, 1e-3, False
    while t < 2.0 and not fell:  # explicit Euler with a steer torque: every call an integrator makes
        instance.setReal([vr["steerTorque"]], [0.5 * math.sin(t)])
        instance.getDerivatives(dx, 10)
        t += h
        instance.setTime(t)
        x[:] = [a + h * b for a, b in zip(x, dx)]
        instance.setContinuousStates(x, 10)
        instance.getEventIndicators(z, 3)
        instance.getReal(outputs + derivatives)
        instance.getBoolean([vr["fallen"]])
        instance.completedIntegratorStep()
        if min(z) <= 0.0:  # a change of sign: the state event
            instance.enterEventMode()
            fell = instance.newDiscreteStates()[1]
            instance.enterContinuousTimeMode()
    fallen = instance.getBoolean([vr["fallen"]])[0]
    assert counter.calls == counter.none()  # the front answered every call
    assert fell and fallen and 0.0 < t < 2.0
    instance.terminate()
    instance.freeInstance()


def test_without_the_native_kernel_or_the_mirror_model_exchange_is_refused_saying_why(fmu):
    python = probe(fmu, "me_initialized", BICYCLE_BACKEND="python")
    assert python["instantiated"] and python["exit"] == 3
    assert "Model Exchange evaluates the native kernel's equations, and the bicycle runs in Python here " \
           "(BICYCLE_BACKEND=python); co-simulation runs" in python["errors"][0]
    assert python["co_simulation"] == 0
    mirror = probe(fmu, "me_initialized", BICYCLE_FMU_MIRROR="off")
    assert not mirror["instantiated"]
    assert mirror["errors"] == ["fmi2Instantiate: Model Exchange needs the front's mirror, which "
                                "BICYCLE_FMU_MIRROR=off turns off"]


def test_a_reset_instance_starts_again_from_its_start_values(fmu):
    r = probe(fmu, "me_reset")
    assert r["reset"] == 0 and r["again"] == [0] * 6
    assert r["states_after_reset"] == r["states_first"] != r["states_moved"]
