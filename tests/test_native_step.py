"""The FMI front's native step (docs/fmi-boundary.md): fmi2DoStep without entering Python.

Each FMU offers its front a C step function once initialized; the front
calls it for a completed step and forwards anything else (a fall, inputs
out of bounds) to the Python slave, which makes the same step.
``BICYCLE_FMU_NATIVE_STEP=off`` forwards every step.  Each test compares
the two ways, which must agree bit for bit: they run the same C code, the
forwarded one through Python.
"""

from __future__ import annotations

import gc
import math
from pathlib import Path

import numpy as np
import pytest
from bicycle_fmi import builder

from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.result import RunResult
from cosim.engine.scenario import load_scenario
from cosim.errors import FmuCallError
from cosim.fmi.fmu import Exchange, Slave

SENSED, DRIVEN = list(builder.SENSED), list(builder.DRIVEN)


@pytest.fixture(params=["native", "forwarded"])
def way(request, monkeypatch):
    if request.param == "forwarded":
        monkeypatch.setenv("BICYCLE_FMU_NATIVE_STEP", "off")
    return request.param


def _steps_into_python(slave_class: str) -> list[int]:
    """A counter of the do_step calls that reach the newest Python slave of this class."""
    gc.collect()  # a slave replaced (fmi2Reset) is unreachable, but lives in a reference cycle until now
    found = [o for o in gc.get_objects() if type(o).__name__ == slave_class and hasattr(type(o), "do_step")]
    slave, count = max(found, key=lambda o: o.guid.time), [0]  # the newest: pythonfmu gives each a uuid1
    method = slave.do_step

    def counted(*args):
        count[0] += 1
        return method(*args)
    slave.do_step = counted
    return count


def _lane_change(fmus: dict[str, Path], stop: float = 4.0, algorithm: str | None = None) -> RunResult:
    connections = [Connection("bicycle", n, "rider", n) for n in SENSED]
    connections += [Connection("rider", n, "bicycle", n) for n in DRIVEN]
    scenario = load_scenario("lane-change")
    if algorithm is not None:
        import dataclasses
        scenario = dataclasses.replace(scenario, algorithm=algorithm)
    plan = prepare(scenario, {"bicycle": fmus["Bicycle"], "rider": fmus["Rider"]}, connections, {},
                          stop_time=stop, step=0.01)
    return simulate(plan)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_lane_change_is_the_same_bit_for_bit_with_and_without_native_steps(fmus, monkeypatch, algorithm):
    native = _lane_change(fmus, algorithm=algorithm)
    monkeypatch.setenv("BICYCLE_FMU_NATIVE_STEP", "off")
    forwarded = _lane_change(fmus, algorithm=algorithm)
    assert native.status == forwarded.status == "completed"
    assert native.times == forwarded.times
    assert native.rows == forwarded.rows


@pytest.mark.parametrize("model", ["Bicycle", "Rider"])
def test_no_step_reaches_python_with_native_steps(fmus, way, model):
    gc.collect()
    with Slave.from_fmu(fmus[model], "counted") as slave:
        slave.setup(0.0, stop_time=10.0)
        slave.exit_initialization()
        count = _steps_into_python(model)
        outputs = [v.name for v in slave.model.modelVariables if v.causality == "output"]
        inputs = DRIVEN if model == "Bicycle" else SENSED
        exchange = Exchange(slave, outputs, inputs)
        for k in range(25):
            exchange.write([0.01 * k] * len(inputs))
            assert exchange.step(k * 0.01, 0.01).status == "ok"
            exchange.read()
    assert count[0] == (0 if way == "native" else 25)


def test_python_backend_offers_no_native_step(fmus, monkeypatch):
    monkeypatch.setenv("BICYCLE_BACKEND", "python")
    gc.collect()
    with Slave.from_fmu(fmus["Bicycle"], "py") as slave:
        slave.setup(0.0, stop_time=10.0)
        slave.exit_initialization()
        count = _steps_into_python("Bicycle")
        for k in range(5):
            assert slave.do_step(k * 0.01, 0.01).status == "ok"
    assert count[0] == 5


def _bicycle(fmus: dict[str, Path], name: str, **starts: float) -> Slave:
    slave = Slave.from_fmu(fmus["Bicycle"], name)
    slave.setup(0.0, stop_time=10.0)
    if starts:
        slave.set(starts)
    slave.exit_initialization()
    return slave


OBSERVED = ["x", "y", "yaw", "roll", "steer", "rollRate", "steerRate", "speed", "kineticEnergy", "pitch"]


def _ride(slave: Slave, t0: float, n: int, torque: float = 0.3) -> list[list[float]]:
    rows = []
    for k in range(n):
        slave.set({"steerTorque": torque * math.sin(0.7 * k)})
        assert slave.do_step(t0 + k * 0.01, 0.01).status == "ok"
        rows.append(slave.get(OBSERVED))
    return rows


def test_a_state_saved_after_native_steps_repeats_them_bit_for_bit(fmus, way):
    with _bicycle(fmus, "s", rollRate_start=0.3) as s:
        _ride(s, 0.0, 30)
        state = s.get_state()
        data = s.serialize_state(state)
        first = _ride(s, 0.3, 40)
        s.set_state(state)
        assert _ride(s, 0.3, 40) == first
        s.free_state(state)
    with _bicycle(fmus, "t") as t:  # another instance, from the bytes
        restored = t.deserialize_state(data)
        t.set_state(restored)
        assert _ride(t, 0.3, 40) == first
        t.free_state(restored)


def test_a_state_saved_with_native_steps_restores_where_steps_are_forwarded(fmus, monkeypatch):
    with _bicycle(fmus, "n", rollRate_start=0.3) as s:
        _ride(s, 0.0, 30)
        data = s.serialize_state(s.get_state())
        native = _ride(s, 0.3, 40)
    monkeypatch.setenv("BICYCLE_FMU_NATIVE_STEP", "off")
    with _bicycle(fmus, "f") as t:
        t.set_state(t.deserialize_state(data))
        assert _ride(t, 0.3, 40) == native


def test_a_fall_after_native_steps_is_found_where_the_slave_finds_it(fmus, monkeypatch):
    """The fall is the slave's: the front hands the step over, with the state it saved."""
    def fall() -> tuple[float, str, list[float]]:
        with _bicycle(fmus, "fall", roll_start=0.6, rollLimit=1.0, speed_start=1.0) as s:
            t = 0.0
            while True:
                outcome = s.do_step(t, 0.01)
                if outcome.status != "ok":
                    return outcome.time, outcome.message, s.get(OBSERVED)
                t = round(t + 0.01, 10)

    native = fall()
    monkeypatch.setenv("BICYCLE_FMU_NATIVE_STEP", "off")
    assert fall() == native
    assert 0.0 < native[0] < 10.0
    assert "fell" in native[1]
    assert abs(native[2][OBSERVED.index("roll")]) == pytest.approx(1.0, abs=1e-9)


def test_inputs_beyond_their_bounds_are_refused_by_the_slave_and_the_state_kept(fmus, way):
    with _bicycle(fmus, "b", rollRate_start=0.3) as s:
        before = _ride(s, 0.0, 10)
        s.set({"steerTorque": 2e4})  # beyond its bound of 1e4 N m
        with pytest.raises(FmuCallError, match="steer_torque|steerTorque"):
            s.do_step(0.1, 0.01)
        after = _ride(s, 0.1, 10)
    with _bicycle(fmus, "c", rollRate_start=0.3) as c:
        assert _ride(c, 0.0, 10) == before
        assert _ride(c, 0.1, 10) == after


def test_the_lane_change_in_python_agrees_with_the_native_one(fmus, monkeypatch):
    """BICYCLE_BACKEND=python: both FMUs step in Python (the rider's law in rider.control)."""
    native = _lane_change(fmus)
    monkeypatch.setenv("BICYCLE_BACKEND", "python")
    python = _lane_change(fmus)
    assert native.status == python.status == "completed"
    assert native.columns == python.columns
    np.testing.assert_allclose(np.array(native.rows), np.array(python.rows), rtol=1e-9, atol=1e-9)
    assert np.max(native.series("bicycle.y")) > 1.0  # a lane change was ridden, not a straight line


@pytest.mark.parametrize(("saved_in", "restored_in"), [("native", "python"), ("python", "native")])
def test_a_rider_state_restores_in_the_other_path(fmus, monkeypatch, saved_in, restored_in):
    def rider(backend: str) -> Slave:
        monkeypatch.setenv("BICYCLE_BACKEND", backend)
        r = Slave.from_fmu(fmus["Rider"], backend)
        r.setup(0.0, stop_time=10.0)
        r.set({"maneuver": 1, "targetSpeed": 6.0})
        r.exit_initialization()
        return r

    def ride(r: Slave, t0: float) -> list[list[float]]:
        rows = []
        for k in range(30):
            r.set({"speed": 5.0 + 0.01 * k, "roll": 0.01 * math.sin(k), "x": 5.0 * (t0 + 0.01 * k)})
            assert r.do_step(t0 + 0.01 * k, 0.01).status == "ok"
            rows.append(r.get(["steerTorque", "driveTorque", "lateralError", "pathX"]))
        return rows

    with rider(saved_in) as a:
        ride(a, 0.0)
        data = a.serialize_state(a.get_state())
        expected = ride(a, 0.3)
    with rider(restored_in) as b:
        b.set_state(b.deserialize_state(data))
        got = ride(b, 0.3)
    np.testing.assert_allclose(np.array(got), np.array(expected), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model", ["Bicycle", "Rider"])
def test_after_fmi2reset_the_instance_steps_as_a_fresh_one_natively(fmus, way, model):
    """fmi2Reset makes a new Python slave: the front hands it the mirror, and its native step is used."""
    inputs = DRIVEN if model == "Bicycle" else SENSED

    def ride(slave: Slave) -> list[list[float]]:
        outputs = [v.name for v in slave.model.modelVariables if v.causality == "output"]
        exchange = Exchange(slave, outputs, inputs)
        rows = []
        for k in range(20):
            exchange.write([0.02 * math.sin(k + i) for i in range(len(inputs))])
            assert exchange.step(k * 0.01, 0.01).status == "ok"
            rows.append(exchange.read())
        return rows

    def initialize(slave: Slave) -> None:
        slave.setup(0.0, stop_time=10.0)
        slave.set({"rollRate_start": 0.3} if model == "Bicycle" else {"maneuver": 3})
        slave.exit_initialization()

    gc.collect()
    with Slave.from_fmu(fmus[model], "reset") as s:
        initialize(s)
        ride(s)
        s._fmu.reset()  # noqa: SLF001 - fmi2Reset, which cosim's Slave does not offer
        initialize(s)
        count = _steps_into_python(model)
        again = ride(s)
    with Slave.from_fmu(fmus[model], "fresh") as f:
        initialize(f)
        assert ride(f) == again
    assert count[0] == (0 if way == "native" else 20)
