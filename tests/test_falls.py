"""Every fall is an event: released at large leans the bicycle falls, with bounded work, at the right time.

A fall is located for each way the configuration can end: |roll| reaches
rollLimit, |steer| reaches pi/2, or the rolling constraints become singular
(det A_d, the dependent-speed block, down to SINGULARITY_LIMIT of its upright
value; docs/falls.md).  The located times are checked against scipy's DOP853
on the reduced equations with the same event function, and the work of every
step is counted in right-hand-side evaluations (never timed).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bicycle import BenchmarkParameters, model
from bicycle.integrator import step_budget
from bicycle.simulator import Simulator
from support.fall_event import fall_event

H = 0.01
HORIZON = 6.0
ROLL_LIMIT = 0.5 * math.pi
RHS_PER_STEP = 6  # Dormand-Prince 5(4) with the first-same-as-last property


def release(params: BenchmarkParameters, roll: float, speed: float, backend: str = "native",
            roll_limit: float = ROLL_LIMIT) -> tuple[Simulator, object, int]:
    """Release at ``roll``; step 10 ms until it falls or the horizon; the most evaluations of one step."""
    sim = Simulator.from_start_values(params, roll=roll, speed=speed, tolerance=1e-8, roll_limit=roll_limit,
                                      backend=backend)
    most, result, t = 0, None, 0.0
    for k in range(round(HORIZON / H)):
        before = sim._solver.n_rhs  # noqa: SLF001 - counting the work is the point
        result = sim.advance((k + 1) * H)
        most = max(most, sim._solver.n_rhs - before)  # noqa: SLF001
        t = sim.time
        if result.status != "ok":
            break
    assert t <= HORIZON
    return sim, result, most


@pytest.mark.parametrize("speed", [0.5, 2.0, 5.0, 8.0])
@pytest.mark.parametrize("roll", [0.8, -0.8, 1.0, -1.0, 1.2, -1.2, 1.5, -1.5])
def test_a_release_at_a_large_lean_falls_as_an_event_with_bounded_work(roll, speed):
    sim, result, most = release(BenchmarkParameters.benchmark(), roll, speed)
    assert result.status == "fallen", result.message
    assert sim.fallen
    assert "the bicycle fell (" in result.message and f"{sim.time:.9f}" in result.message
    assert most <= RHS_PER_STEP * step_budget(H) + 200  # the event search adds its own trial steps


@pytest.mark.parametrize("speed", [0.5, 2.0, 5.0, 8.0])
@pytest.mark.parametrize("roll", [0.3, 0.8, -0.8, 1.0, -1.0, 1.5, -1.5])
def test_a_nearly_horizontal_steer_axis_falls_as_an_event(roll, speed):
    # lambda = 1.5: near the ground the holonomic constraint's rounding noise (1.4e-14 m) exceeds the
    # residual test and its slope is small; Newton must still end, or the steps shrink to nothing
    p = dataclasses.replace(BenchmarkParameters.benchmark(), lam=1.5)
    sim, result, most = release(p, roll, speed)
    assert result.status == "fallen", result.message
    assert most <= RHS_PER_STEP * step_budget(H) + 200


def test_a_nearly_horizontal_steer_axis_falls_in_python_at_the_native_time():
    p = dataclasses.replace(BenchmarkParameters.benchmark(), lam=1.5)
    times = []
    for backend in ("native", "python"):
        sim = Simulator.from_start_values(p, roll=1.5, speed=5.0, tolerance=1e-8, roll_limit=ROLL_LIMIT,
                                          backend=backend)
        k = 0
        while (result := sim.advance((k + 1) * H)).status == "ok" and k < HORIZON / H:
            k += 1
        assert result.status == "fallen", result.message
        times.append(sim.time)
    assert times[0] == pytest.approx(times[1], abs=1e-9)


@pytest.mark.parametrize("lam", [1.5707, -1.5707, 0.5 * math.pi - 1e-12])
def test_a_steer_axis_near_horizontal_is_refused_at_initialization(lam):
    with pytest.raises(ValueError, match=rf"^lam = {lam!r}: outside the physical bounds \[-1.5, 1.5\]"):
        Simulator.from_start_values(dataclasses.replace(BenchmarkParameters.benchmark(), lam=lam),
                                    roll=1.0, speed=5.0)


def test_a_wheel_of_a_nanometre_is_refused_at_initialization():
    with pytest.raises(ValueError, match="rR"):
        Simulator.from_start_values(dataclasses.replace(BenchmarkParameters.benchmark(), rR=1e-9),
                                    roll=1.0, speed=5.0)


def test_each_way_of_falling_is_named():
    p = BenchmarkParameters.benchmark()
    messages = {release(p, roll, speed, roll_limit=limit)[1].message
                for roll, speed, limit in ((0.3, 2.0, 0.5), (1.0, 5.0, ROLL_LIMIT), (1.2, 5.0, ROLL_LIMIT))}
    joined = " | ".join(messages)
    assert "reached rollLimit" in joined
    assert "rolling constraints became singular" in joined


@pytest.mark.parametrize(("roll", "speed", "lam"), [(1.0, 5.0, None), (-1.2, 3.0, None), (0.8, 0.5, None),
                                                    (0.3, 4.0, None), (1.0, 5.0, 1.5)])
def test_fall_times_agree_with_scipy_dop853_with_the_same_event(roll, speed, lam):
    p = BenchmarkParameters.benchmark()
    if lam is not None:
        p = dataclasses.replace(p, lam=lam)
    limit = 1.0 if roll == 0.3 else ROLL_LIMIT  # noqa: PLR2004 - one case falls by rollLimit
    sim = Simulator.from_start_values(p, roll=roll, speed=speed, tolerance=1e-10, roll_limit=limit,
                                      backend="python")
    k = 0
    while (result := sim.advance((k + 1) * H)).status == "ok" and k < HORIZON / H:
        k += 1
    assert result.status == "fallen", result.message

    wh = model.whipple(p, "python")
    rhs = model.reduced_rhs(wh)
    start = model.initial_state(p, roll=roll, speed=speed)

    ref = solve_ivp(rhs, (0.0, HORIZON), model.to_reduced(start), method="DOP853", rtol=1e-12, atol=1e-12,
                    events=fall_event(wh, limit))
    assert ref.status == 1 and len(ref.t_events[0]) == 1
    assert sim.time == pytest.approx(ref.t_events[0][0], abs=1e-6)
    assert np.allclose(sim._solver.y, ref.y_events[0][0], atol=1e-5)  # noqa: SLF001


# -- absurd inputs: refused at the step naming the input; at the bounds the state stays finite ----------
INPUTS = ("steer_torque", "roll_torque", "drive_torque", "lateral_force")


@pytest.mark.parametrize("backend", ["native", "python"])
@pytest.mark.parametrize("index", range(4))
@pytest.mark.parametrize("value", [1e308, -1e308, math.nan, math.inf, 1.5e5])
def test_an_absurd_input_is_refused_naming_it_and_nothing_changes(backend, index, value):
    sim = Simulator.from_start_values(BenchmarkParameters.benchmark(), roll=0.05, speed=5.0, backend=backend)
    assert sim.advance(0.1).status == "ok"
    before = sim.get_state()
    inputs = [0.0] * 4
    inputs[index] = value
    result = sim.advance(0.11, inputs)
    assert result.status == "failed"
    assert result.message.startswith(f"input {INPUTS[index]} = {value!r} at t = 0.1 s: outside")
    assert sim.get_state() == before
    assert sim.advance(0.11).status == "ok"


@pytest.mark.parametrize("backend", ["native", "python"])
@pytest.mark.parametrize("index", range(4))
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_at_the_input_bounds_the_bicycle_falls_or_rides_never_fails(backend, index, sign):
    from bicycle.parameters import INPUT_BOUNDS

    sim = Simulator.from_start_values(BenchmarkParameters.benchmark(), roll=0.05, speed=5.0, backend=backend)
    inputs = [0.0] * 4
    inputs[index] = sign * INPUT_BOUNDS[INPUTS[index]][1]
    for k in range(50):
        result = sim.advance((k + 1) * H, inputs)
        assert result.status in ("ok", "fallen"), result.message
        assert all(math.isfinite(v) for v in sim.outputs().values() if isinstance(v, float))
        if result.status == "fallen":
            break
