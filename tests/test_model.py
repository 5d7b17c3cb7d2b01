"""bicycle.model: the published nonlinear benchmark, conservation laws, constraints, API."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bicycle import BenchmarkParameters
from bicycle import model
from bicycle.model import Inputs, State


@pytest.fixture(scope="module")
def benchmark() -> BenchmarkParameters:
    return BenchmarkParameters.benchmark()


ACCELERATION_KEYS = ["psi", "psif", "betar", "theta", "phi", "betaf"]


def _basu_state(ref: dict, params: BenchmarkParameters | None = None) -> State:
    """Basu-Mandal's state in this project's coordinates.

    With ``params`` the pitch is solved from the constraint (the printed
    pitch is rounded); without, the printed pitch is used.
    """
    q, u = ref["coordinates"], ref["rates"]
    roll, steer = q["psi"] - math.pi / 2, q["psif"]
    pitch = q["phi"] - math.pi if params is None else model.whipple(params).pitch(roll, steer)
    return State(x=0.0, y=0.0, yaw=q["theta"], roll=roll, pitch=pitch, steer=steer,
                 rear_wheel_angle=q["betar"], front_wheel_angle=q["betaf"],
                 roll_rate=u["psi"], steer_rate=u["psif"], rear_wheel_rate=u["betar"])


def _digits(value: float, sig: int = 13) -> float:
    """Half a unit in the last printed significant figure."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(value))) - sig + 1)


def test_basu_mandal_pitch(benchmark, basu_mandal2007):
    s = _basu_state(basu_mandal2007)
    pitch = model.whipple(benchmark).pitch(s.roll, s.steer)
    assert abs(pitch - s.pitch) < 2 * _digits(basu_mandal2007["coordinates"]["phi"], 14)


def test_basu_mandal_dependent_rates(benchmark, basu_mandal2007):
    u = basu_mandal2007["rates"]
    for printed_pitch in (True, False):
        state = _basu_state(basu_mandal2007, None if printed_pitch else benchmark)
        d = model.derivatives(benchmark, state)
        for ours, name in ((d.yaw, "theta"), (d.pitch, "phi"), (d.front_wheel_angle, "betaf")):
            assert abs(ours - u[name]) < 2 * _digits(u[name], 12), name


def _published_precision(ref: dict, params: BenchmarkParameters) -> np.ndarray:
    """How far the printed rounding of the inputs can move each acceleration.

    Table 1 prints its inputs to 13 decimals (psi, psif, and the rates), so
    each is uncertain by half a unit in the 13th decimal; propagated through
    the equations' Jacobian (central differences), plus half a unit of the
    printed output.
    """
    half = 0.5e-13
    fields = ("roll", "steer", "roll_rate", "steer_rate", "rear_wheel_rate")
    base = _basu_state(ref, params)
    spread = np.zeros(6)
    for name in fields:
        h = 1e-6
        plus = dict(base.to_dict(), **{name: getattr(base, name) + h})
        minus = dict(base.to_dict(), **{name: getattr(base, name) - h})
        if name in ("roll", "steer"):
            wh = model.whipple(params)
            plus["pitch"] = wh.pitch(plus["roll"], plus["steer"])
            minus["pitch"] = wh.pitch(minus["roll"], minus["steer"])
        da = (np.array(model.accelerations(params, plus)[1])
              - np.array(model.accelerations(params, minus)[1])) / (2 * h)
        spread += np.abs(da) * half
    printed = np.array([_digits(ref["accelerations"][k]) for k in ACCELERATION_KEYS])
    return spread + printed


@pytest.mark.parametrize("index", range(6), ids=ACCELERATION_KEYS)
def test_basu_mandal_accelerations(benchmark, basu_mandal2007, index):
    """Every coordinate's acceleration, at the consistent pitch, within the published precision."""
    _, acc = model.accelerations(benchmark, _basu_state(basu_mandal2007, benchmark))
    published = basu_mandal2007["accelerations"][ACCELERATION_KEYS[index]]
    tol = _published_precision(basu_mandal2007, benchmark)[index]
    assert tol < 5e-12  # the check stays sharp: 12 significant figures
    assert abs(acc[index] - published) < tol, (acc[index], published, tol)


@pytest.mark.parametrize(("name", "index"), [("roll_rate", 0), ("steer_rate", 1),
                                             ("rear_wheel_rate", 2)])
def test_basu_mandal_independent_accelerations_at_printed_pitch(benchmark, basu_mandal2007,
                                                                name, index):
    """derivatives() with the printed state as is (the printed pitch used as given)."""
    d = model.derivatives(benchmark, _basu_state(basu_mandal2007))
    published = basu_mandal2007["accelerations"][ACCELERATION_KEYS[index]]
    # the printed pitch is rounded too (14 significant figures)
    tol = _published_precision(basu_mandal2007, benchmark)[index] + 1e-12
    assert abs(d[name] - published) < tol


def test_basu_mandal_rear_hub_motion(benchmark, basu_mandal2007):
    """The rear hub's velocity and acceleration (Basu-Mandal's x, y, z) from our state."""
    s = _basu_state(basu_mandal2007, benchmark)
    (ur, us, uw, uy, up, uf), (ar, as_, aw, ay, ap, af) = model.accelerations(benchmark, s)
    r = benchmark.rR
    th, al = s.yaw, s.roll
    v, vd = r * (uw + up), r * (aw + ap)
    # hub = contact + r * (-sin(al) sin(th), sin(al) cos(th), cos(al)), contact' = v (cos th, sin th, 0)
    vel = np.array([
        v * math.cos(th) - r * (math.cos(al) * ur * math.sin(th) + math.sin(al) * math.cos(th) * uy),
        v * math.sin(th) + r * (math.cos(al) * ur * math.cos(th) - math.sin(al) * math.sin(th) * uy),
        -r * math.sin(al) * ur])
    acc = np.array([
        vd * math.cos(th) - v * math.sin(th) * uy
        - r * (-math.sin(al) * ur**2 * math.sin(th) + math.cos(al) * ar * math.sin(th)
               + 2 * math.cos(al) * ur * math.cos(th) * uy - math.sin(al) * math.sin(th) * uy**2
               + math.sin(al) * math.cos(th) * ay),
        vd * math.sin(th) + v * math.cos(th) * uy
        + r * (-math.sin(al) * ur**2 * math.cos(th) + math.cos(al) * ar * math.cos(th)
               - 2 * math.cos(al) * ur * math.sin(th) * uy - math.sin(al) * math.cos(th) * uy**2
               - math.sin(al) * math.sin(th) * ay),
        -r * (math.cos(al) * ur**2 + math.sin(al) * ar)])
    ref_v, ref_a = basu_mandal2007["rates"], basu_mandal2007["accelerations"]
    # Basu-Mandal's axes are (-X, -Y, Z)
    for ours, key, sign in zip(vel, "xyz", (-1, -1, 1)):
        assert abs(sign * ours - ref_v[key]) < 2 * _digits(ref_v[key], 12), key
    for ours, key, sign in zip(acc, "xyz", (-1, -1, 1)):
        assert abs(sign * ours - ref_a[key]) < 2e-12, key


def _reduced_solution(params, state, t_end, **kw):
    wh = model.whipple(params)
    rhs = model.reduced_rhs(wh)
    return solve_ivp(rhs, (0.0, t_end), model.to_reduced(state), method="DOP853",
                     dense_output=False, t_eval=np.linspace(0.0, t_end, 201), **kw)


@pytest.fixture(scope="module")
def perturbed_run(benchmark):
    """10 s from 5 m/s, roll 0.2 rad, steer rate 0.5 rad/s, unforced, tight tolerance (scipy DOP853)."""
    s0 = model.initial_state(benchmark, speed=5.0, roll=0.2, steer_rate=0.5)
    sol = _reduced_solution(benchmark, s0, 10.0, rtol=1e-12, atol=1e-12)
    assert sol.success
    wh = model.whipple(benchmark)
    return s0, [model.from_reduced(wh, y) for y in sol.y.T]


def test_energy_conserved(benchmark, perturbed_run):
    s0, states = perturbed_run
    energies = np.array([sum(model.energy(benchmark, s)) for s in states])
    drift = np.abs(energies - energies[0]).max() / abs(energies[0])
    assert drift < 1e-9
    # and the motion is not trivial: roll and steer change by a lot
    assert max(abs(s.roll - s0.roll) for s in states) > 0.1


def test_front_contact_stays_on_ground(benchmark, perturbed_run):
    _, states = perturbed_run
    wh = model.whipple(benchmark)
    assert max(abs(wh.holonomic(s.roll, s.pitch, s.steer)) for s in states) < 1e-12


def test_pitch_rate_is_derivative_of_pitch(benchmark):
    """The velocity constraints agree with the holonomic constraint they came from."""
    wh = model.whipple(benchmark)
    roll, steer, ur, us = 0.3, -0.4, 0.7, -1.1
    h = 1e-6
    dp = (wh.pitch(roll + h * ur, steer + h * us) - wh.pitch(roll - h * ur, steer - h * us)) / (2 * h)
    s = model.initial_state(benchmark, speed=3.0, roll=roll, steer=steer, roll_rate=ur, steer_rate=us)
    assert abs(model.derivatives(benchmark, s).pitch - dp) < 1e-8


def test_work_energy_with_inputs(benchmark):
    """With a drive torque, d(T + V)/dt equals the torque's power T * (rear wheel rate)."""
    s = model.initial_state(benchmark, speed=4.0, roll=0.1, steer=0.05, roll_rate=0.2)
    inputs = Inputs(drive_torque=7.0)
    d = model.derivatives(benchmark, s, inputs)
    h = 1e-5

    def e_at(sign):
        values = {n: getattr(s, n) + sign * h * getattr(d, n) for n in s.keys()}
        return sum(model.energy(benchmark, values))
    power = (e_at(1) - e_at(-1)) / (2 * h)
    assert abs(power - 7.0 * s.rear_wheel_rate) < 1e-5 * abs(power)


@pytest.mark.parametrize(("field", "value"), [("steer_torque", 3.0), ("roll_torque", -2.0)])
def test_torque_power(benchmark, field, value):
    """Steer torque does work at the steer rate, roll torque at the roll rate."""
    s = model.initial_state(benchmark, speed=4.0, roll=0.15, steer=-0.1, roll_rate=0.3,
                            steer_rate=-0.4)
    d = model.derivatives(benchmark, s, {field: value})
    h = 1e-5

    def e_at(sign):
        return sum(model.energy(benchmark, {n: getattr(s, n) + sign * h * getattr(d, n)
                                            for n in s.keys()}))
    rate = s.steer_rate if field == "steer_torque" else s.roll_rate
    assert abs((e_at(1) - e_at(-1)) / (2 * h) - value * rate) < 1e-6


def test_lateral_force_power(benchmark):
    """The lateral force does work at the velocity of the rear-frame mass centre along it."""
    s = model.initial_state(benchmark, speed=4.0, roll=0.15, steer=-0.1, roll_rate=0.3,
                            steer_rate=-0.4, yaw=0.3)
    d = model.derivatives(benchmark, s, {"lateral_force": 20.0})
    wh = model.whipple(benchmark)
    h = 1e-5

    def at(sign):
        return {n: getattr(s, n) + sign * h * getattr(d, n) for n in s.keys()}

    def centre(st):
        c = wh.mass_centres(st["yaw"], st["roll"], st["pitch"], st["steer"])
        return np.array([st["x"] + c[3], st["y"] + c[4]])
    vel = (centre(at(1)) - centre(at(-1))) / (2 * h)
    direction = np.array([-math.sin(s.yaw), math.cos(s.yaw)])
    power = (sum(model.energy(benchmark, at(1))) - sum(model.energy(benchmark, at(-1)))) / (2 * h)
    assert abs(power - 20.0 * vel @ direction) < 1e-6


def test_mirror_symmetry(benchmark):
    """Mirroring roll and steer (and their rates) mirrors the lateral accelerations."""
    a = model.initial_state(benchmark, speed=4.0, roll=0.3, steer=0.2, roll_rate=0.1, steer_rate=-0.5)
    b = model.initial_state(benchmark, speed=4.0, roll=-0.3, steer=-0.2, roll_rate=-0.1, steer_rate=0.5)
    da, db = model.derivatives(benchmark, a), model.derivatives(benchmark, b)
    assert math.isclose(da.roll_rate, -db.roll_rate, rel_tol=1e-12)
    assert math.isclose(da.steer_rate, -db.steer_rate, rel_tol=1e-12)
    assert math.isclose(da.rear_wheel_rate, db.rear_wheel_rate, rel_tol=1e-12)
    assert math.isclose(a.pitch, b.pitch, rel_tol=1e-12)


def test_derivatives_accepts_mapping_and_returns_named_fields(benchmark):
    s = model.initial_state(benchmark, speed=5.0, roll=0.1)
    d_obj = model.derivatives(benchmark, s)
    d_map = model.derivatives(benchmark, s.to_dict())
    assert d_obj == d_map
    assert d_obj["roll"] == d_obj.roll == s.roll_rate
    assert set(d_obj.keys()) == set(s.keys())
    assert math.isclose(d_obj.x, model.speed(benchmark, s))


def test_upright_straight_running_is_an_equilibrium(benchmark):
    s = model.initial_state(benchmark, speed=5.0)
    d = model.derivatives(benchmark, s)
    assert abs(d.roll_rate) < 1e-14 and abs(d.steer_rate) < 1e-14 and abs(d.rear_wheel_rate) < 1e-14
    assert math.isclose(d.x, 5.0) and d.y == 0.0
    assert math.isclose(d.front_wheel_angle, 5.0 / benchmark.rF)


def test_initial_state_speed(benchmark):
    s = model.initial_state(benchmark, speed=3.0, roll=0.4, steer=0.3, roll_rate=0.5, steer_rate=1.0)
    assert math.isclose(model.speed(benchmark, s), 3.0, rel_tol=1e-14)
    assert abs(model.whipple(benchmark).holonomic(s.roll, s.pitch, s.steer)) < 1e-15


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_state_rejected(benchmark, bad):
    s = model.initial_state(benchmark, speed=5.0).to_dict()
    s["roll_rate"] = bad
    with pytest.raises(ValueError, match="roll_rate"):
        model.derivatives(benchmark, s)


def test_non_finite_input_rejected(benchmark):
    with pytest.raises(ValueError, match="steer_torque"):
        model.derivatives(benchmark, model.initial_state(benchmark, speed=5.0),
                          {"steer_torque": math.nan})


def test_unknown_field_rejected(benchmark):
    with pytest.raises(ValueError, match="rol_rate"):
        model.derivatives(benchmark, {"rol_rate": 1.0})


def test_simulate_matches_scipy(benchmark):
    """The package's own integrator against scipy's DOP853."""
    s0 = model.initial_state(benchmark, speed=4.0, roll=0.05)
    ours = model.simulate(benchmark, s0, 3.0, dt_output=0.5, rtol=1e-10, atol=1e-12)
    ref = _reduced_solution(benchmark, s0, 3.0, rtol=1e-13, atol=1e-14)
    assert abs(ours["roll"][-1] - ref.y[3, -1]) < 1e-8
    assert abs(ours["steer"][-1] - ref.y[4, -1]) < 1e-8
