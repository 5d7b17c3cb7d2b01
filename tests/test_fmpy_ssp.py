"""fmpy.ssp rides the shipped system package otherwise than the master, and exactly how (issue 29, item 7).

``fmpy.ssp.simulate_ssp`` applies none of the package's bindings (the FMUs' defaults are the lane
change's), wires each input the package leaves unconnected to the source of the input declared before
it (fmpy 0.3's ``get_connections`` keeps the previous input's start when it finds no connection: the
bicycle's ``rollTorque`` gets the rider's steer torque, its ``lateralForce`` the drive torque, in N),
exchanges nothing at initialization and gives every input 0.0 in the first step (its connectors start
at 0.0: the rider senses speed 0, the bicycle gets no torque), then steps the
components one after the other, each with the others' outputs of the previous communication point
(Jacobi), and labels each row with the time its step started though it holds the outputs at its end; its time
is a sum of steps (``time += step_size``), so that it takes one step more than the stop time asks
(10 s at 0.01 s: 1001 steps, the last from 9.99999999999983 s to about 10.01 s).
The master exchanges the outputs during initialization (the rider senses the bicycle's start speed
and pose, the bicycle gets the rider's first torques) and, by default, steps Gauss-Seidel.

Pinned here by rides of our own, made of plain FMI calls (cosim.fmi.fmu.Slave): the one in fmpy.ssp's
manner gives fmpy.ssp's rows; the same with the package's connections only, the master's initialization
and rows labelled with their times gives the master's Jacobi rows.  So those are the whole of it.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.engine.plan import Connection, prepare
from cosim.engine.master import simulate
from cosim.engine.scenario import load_scenario
from cosim.fmi.fmu import Slave
from cosim.system.ssp import read_ssp

pytestmark = pytest.mark.integration

STOP, H = 10.0, 0.01
N = round(STOP / H)


@pytest.fixture(scope="module")
def loaded(system, tmp_path_factory):
    return read_ssp(system, tmp_path_factory.mktemp("loaded"))


@pytest.fixture(scope="module")
def fmpy_ride(system):
    from fmpy.ssp.simulation import simulate_ssp

    return simulate_ssp(str(system), stop_time=STOP, step_size=H)


# what fmpy.ssp adds to the package's connections (read from its get_connections, pinned below)
FMPY_WIRES = (Connection("rider", "steerTorque", "bicycle", "rollTorque"),
              Connection("rider", "driveTorque", "bicycle", "lateralForce"))


def _by_hand(loaded, *, exchange_at_start: bool, wires: tuple[Connection, ...] = ()) -> dict[str, np.ndarray]:
    """A Jacobi ride of the package's two FMUs, no bindings applied; rows of the outputs at each step's end.

    ``exchange_at_start``: the master's manner (the inputs of the first step are the other FMU's outputs
    after initialization; t_k = k h, N steps), else fmpy.ssp's (0.0 as the first inputs; t a sum of
    steps, while t < stop).  ``wires``: connections beside the package's.
    """
    links = [Connection(*c) for c in loaded.connections] + list(wires)
    inputs = {name: [c for c in links if c.target == name] for name in ("bicycle", "rider")}
    slaves = {name: Slave.from_fmu(loaded.fmus[name], name) for name in ("bicycle", "rider")}
    outputs = {name: sorted({c.output for c in links if c.source == name}) for name in slaves}
    try:
        for name in ("bicycle", "rider"):  # bicycle first: its outputs do not depend on its inputs
            slaves[name].setup(0.0)
            if exchange_at_start and name == "rider":
                b0 = dict(zip(outputs["bicycle"], slaves["bicycle"].get(outputs["bicycle"])))
                slaves[name].set({c.input: b0[c.output] for c in inputs[name]})
            slaves[name].exit_initialization()
        now = {name: dict(zip(outputs[name], s.get(outputs[name]))) for name, s in slaves.items()}
        if not exchange_at_start:
            now = {name: dict.fromkeys(outputs[name], 0.0) for name in slaves}
        rows = {f"{n}.{v}": [] for n in slaves for v in outputs[n]}
        times = [k * H for k in range(N)]
        if not exchange_at_start:  # fmpy.ssp's clock
            times, t = [], 0.0
            while t < STOP:
                times.append(t)
                t += H
        for t in times:
            for name, s in slaves.items():
                s.set({c.input: now[c.source][c.output] for c in inputs[name]})
            for name, s in slaves.items():
                assert s.do_step(t, H).status == "ok"
            now = {name: dict(zip(outputs[name], s.get(outputs[name]))) for name, s in slaves.items()}
            for n, values in now.items():
                for v, value in values.items():
                    rows[f"{n}.{v}"].append(value)
    finally:
        for s in slaves.values():
            s.terminate()
            s.free()
    return {column: np.array(values) for column, values in rows.items()}


def _master(loaded, algorithm: str):
    sc = load_scenario("lane-change")
    plan = prepare(sc, loaded.fmus, [Connection(*c) for c in loaded.connections], loaded.parameters,
                   stop_time=STOP, step=H, algorithm=algorithm)
    return simulate(plan)


def test_fmpy_ssp_wires_the_unconnected_inputs_to_the_previous_inputs_source(system, loaded):
    from fmpy.ssp.ssd import get_connections, read_ssd

    theirs = {Connection(a.parent.name, a.name, b.parent.name, b.name)
              for a, b in get_connections(read_ssd(str(system)).system)}
    assert theirs == {Connection(*c) for c in loaded.connections} | set(FMPY_WIRES)


def test_fmpy_ssp_is_a_jacobi_ride_from_zero_inputs_with_rows_labelled_by_their_steps_start(loaded, fmpy_ride):
    ours = _by_hand(loaded, exchange_at_start=False, wires=FMPY_WIRES)
    assert len(fmpy_ride) == N + 1 and fmpy_ride["time"][0] == 0.0  # no row of the start; row k at t_k ...
    for column, values in ours.items():  # ... holds the outputs at t_(k+1)
        np.testing.assert_array_equal(fmpy_ride[column], values, err_msg=column)
    assert fmpy_ride["bicycle.x"][0] > 0.04  # the row labelled 0 s: the bicycle 0.05 m on already


def test_the_same_ride_from_the_masters_initialization_is_the_masters_jacobi_ride(loaded, fmpy_ride):
    ours = _by_hand(loaded, exchange_at_start=True)
    jacobi = _master(loaded, "jacobi")
    assert jacobi.times[1] == H and len(jacobi.times) == N + 1
    for column, values in ours.items():  # the package's bound values are the defaults to the last digits
        np.testing.assert_allclose(jacobi.series(column)[1:], values, rtol=0, atol=1e-12, err_msg=column)
    # the zero inputs of fmpy.ssp's first step: the rider's speed loop winds up (it sensed 0 m/s)
    assert fmpy_ride["rider.driveTorque"][0] == 40.0 and jacobi.series("rider.driveTorque")[1] == 0.0


def test_the_numbers_the_readme_quotes(loaded, fmpy_ride):
    gauss_seidel, jacobi = _master(loaded, "gauss-seidel"), _master(loaded, "jacobi")
    assert round(fmpy_ride["bicycle.y"][-1], 4) == 3.4936
    assert round(float(np.abs(fmpy_ride["bicycle.roll"]).max()), 5) == 0.10726
    assert round(gauss_seidel.series("bicycle.y")[-1], 4) == 3.4849
    assert round(jacobi.series("bicycle.y")[-1], 4) == 3.4849
    at = int(np.flatnonzero(np.isclose(fmpy_ride["time"], 0.02))[0])
    assert round(fmpy_ride["rider.steerTorque"][at], 4) == 0.0749  # labelled 0.02 s, of 0.03 s
    assert round(gauss_seidel.series("rider.steerTorque")[2], 4) == -0.0021
    alone = _by_hand(loaded, exchange_at_start=False)  # fmpy.ssp's start, without its two wires
    assert round(alone["bicycle.y"][-1], 4) == 3.4849
