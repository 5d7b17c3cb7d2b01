"""The front's mirror (fmu_src/fmi/front, docs/fmi-boundary.md): the same answers, fewer calls into Python.

With the mirror, fmi2Get* of inputs and outputs is answered from values the
slave published after its last call, and fmi2SetReal of inputs in Step
Complete is kept for the slave's next fmi2DoStep.  ``BICYCLE_FMU_MIRROR=off``
forwards every call; each test compares the two, or counts the calls that
reach the Python slaves.
"""

from __future__ import annotations

import gc
import math
import os
from pathlib import Path

import pytest
from bicycle_fmi import builder

from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.result import RunResult
from cosim.engine.scenario import load_scenario
from cosim.fmi.fmu import Exchange, Slave


@pytest.fixture
def mirror_off(monkeypatch):
    monkeypatch.setenv("BICYCLE_FMU_MIRROR", "off")


def _lane_change(fmus: dict[str, Path], stop: float = 3.0) -> RunResult:
    connections = [Connection("bicycle", n, "rider", n) for n in builder.SENSED]
    connections += [Connection("rider", n, "bicycle", n) for n in builder.DRIVEN]
    plan = prepare(load_scenario("lane-change"), {"bicycle": fmus["Bicycle"], "rider": fmus["Rider"]},
                          connections, {}, stop_time=stop, step=0.01)
    return simulate(plan)


def test_a_co_simulation_is_the_same_bit_for_bit_with_and_without_the_mirror(fmus, monkeypatch):
    with_mirror = _lane_change(fmus)
    monkeypatch.setenv("BICYCLE_FMU_MIRROR", "off")
    without = _lane_change(fmus)
    assert with_mirror.status == without.status == "completed"
    assert with_mirror.columns == without.columns
    assert with_mirror.times == without.times
    assert with_mirror.rows == without.rows  # every value of every step, exactly


def _python_slave(kind: str) -> object:
    found = [o for o in gc.get_objects() if type(o).__name__ == kind and hasattr(type(o), "do_step")]
    assert found, f"no {kind} slave in this process"
    return max(found, key=lambda o: o.guid.time)  # the newest: pythonfmu gives each slave a uuid1


class _Counter:
    """Counts the calls pythonfmu's binary makes on a slave (the instance attributes shadow the methods)."""

    NAMES = ("get_real", "get_boolean", "get_integer", "set_real", "do_step")

    def __init__(self, slave: object) -> None:
        self.calls = dict.fromkeys(self.NAMES, 0)
        for name in self.NAMES:
            method = getattr(slave, name)

            def counted(*args, _method=method, _name=name):
                self.calls[_name] += 1
                return _method(*args)
            setattr(slave, name, counted)


@pytest.mark.parametrize("mirror", ["native", "on", "off"])
def test_calls_into_python_per_communication_step(fmus, monkeypatch, mirror):
    """A master's step (set inputs, step, get outputs) reaches Python: never with the native step,
    once with the mirror alone (BICYCLE_FMU_NATIVE_STEP=off), 4 times without the mirror."""
    if mirror == "off":
        monkeypatch.setenv("BICYCLE_FMU_MIRROR", "off")
    if mirror == "on":
        monkeypatch.setenv("BICYCLE_FMU_NATIVE_STEP", "off")
    gc.collect()
    with Slave.from_fmu(fmus["Bicycle"], "counted") as slave:
        slave.setup(0.0, stop_time=10.0)
        slave.exit_initialization()
        counter = _Counter(_python_slave("Bicycle"))
        outputs = [v.name for v in slave.model.modelVariables if v.causality == "output"]
        exchange = Exchange(slave, outputs, list(builder.DRIVEN))
        for k in range(20):
            exchange.write([0.1, 0.0])
            assert exchange.step(k * 0.01, 0.01).status == "ok"
            values = exchange.read()
        assert len(values) == len(outputs)
    expected = {"native": dict.fromkeys(_Counter.NAMES, 0),
                "on": dict.fromkeys(_Counter.NAMES, 0) | {"do_step": 20},
                "off": dict.fromkeys(_Counter.NAMES, 0) | {"do_step": 20, "set_real": 20, "get_real": 20,
                                                          "get_boolean": 20}}
    assert counter.calls == expected[mirror]


def _bicycle(fmus: dict[str, Path], name: str) -> Slave:
    slave = Slave.from_fmu(fmus["Bicycle"], name)
    slave.setup(0.0, stop_time=10.0)
    slave.exit_initialization()
    return slave


def test_an_input_set_reads_back_at_once_and_drives_the_next_step(fmus):
    with _bicycle(fmus, "a") as a:
        a.set({"steerTorque": 0.7})
        assert a.get(["steerTorque"]) == [0.7]
        assert a.do_step(0.0, 0.1).status == "ok"
        steer = a.get(["steer"])[0]
    os.environ["BICYCLE_FMU_MIRROR"] = "off"
    try:
        with _bicycle(fmus, "b") as b:
            b.set({"steerTorque": 0.7})
            assert b.do_step(0.0, 0.1).status == "ok"
            assert b.get(["steer"]) == [steer]
    finally:
        del os.environ["BICYCLE_FMU_MIRROR"]
    assert steer > 0.0  # a left steer torque steers left at first


def test_an_fmu_state_taken_after_a_set_includes_the_input(fmus):
    """Inputs the front keeps reach the slave before fmi2GetFMUstate: the state has them."""
    with _bicycle(fmus, "s") as s:
        s.set({"steerTorque": 0.5})
        state = s.get_state()
        s.set({"steerTorque": -3.0})
        s.set_state(state)
        assert s.get(["steerTorque"]) == [0.5]
        assert s.do_step(0.0, 0.1).status == "ok"
        restored = s.get(["steer", "roll"])
        s.set_state(state)
        s.set({"steerTorque": 0.5})
        assert s.do_step(0.0, 0.1).status == "ok"
        assert s.get(["steer", "roll"]) == restored
        s.free_state(state)


def test_a_feedthrough_output_after_a_set_input_is_the_slaves_answer(fmus, monkeypatch):
    """The rider's torque depends directly on its inputs: read after a set, it uses the new input."""
    def torques() -> list[float]:
        with Slave.from_fmu(fmus["Rider"], "r") as r:
            r.setup(0.0, stop_time=10.0)
            r.exit_initialization()
            out = []
            for k, roll in enumerate((0.02, -0.03, 0.05)):
                r.set({"roll": roll})
                out += r.get(["steerTorque", "roll"])
                assert r.do_step(k * 0.01, 0.01).status == "ok"
                out += r.get(["steerTorque"])
            return out

    with_mirror = torques()
    monkeypatch.setenv("BICYCLE_FMU_MIRROR", "off")
    assert torques() == with_mirror
    assert with_mirror[1] == 0.02 and len(set(with_mirror[::4])) == 3  # noqa: PLR2004


def test_a_refused_input_is_not_kept(fmus):
    with _bicycle(fmus, "n") as s:
        with pytest.raises(Exception, match="steerTorque = nan"):
            s.set({"steerTorque": math.nan})
        assert s.get(["steerTorque"]) == [0.0]
        assert s.do_step(0.0, 0.01).status == "ok"
        assert s.get(["steerTorque"]) == [0.0]
