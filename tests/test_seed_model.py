"""bicycle.seed_model: the paper's zero-caster model (its section 9).

(a) linearization equals the exact model's (bicycle.linear) for zero-caster bicycles;
(b) the nonlinear accelerations agree with the exact model's to second order about upright;
(c) energy conservation; (d) the paper's assumptions are enforced;
(e) the claim about the exact zero-trail bicycle at roll 0.5 rad, steer 0.3 rad.

The paper's printed formulas against the derivation (derivation/seed.py) are
tests/test_seed_derivation.py's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from bicycle import FrosaliRicciParameters, linear, model
from bicycle import seed_model
from bicycle.integrator import IntegrationError

# -- parameter sets ------------------------------------------------------------------

# The paper's example (section 4 geometry, l = 1.02 m; masses and inertias as
# FrosaliRicciParameters.paper_example) with zero caster, no offset, 0.3 m wheels.
PAPER_ZERO_CASTER = dataclasses.replace(FrosaliRicciParameters.paper_example(),
                                        R=0.3, Rf=0.3, eps=0.0, d=0.0)

ZERO_CASTER_SETS = {
    "paper-example-0.3m": PAPER_ZERO_CASTER,
    "small-wheels-long": FrosaliRicciParameters(
        R=0.25, Rf=0.25, l=1.3, h=0.45, d=0.0, eps=0.0, m1=1.5, m2=70.0, m3=2.2, m4=6.0,
        I1=0.04, I2=0.07, I3=6.5, I4=8.0, I5=0.05, I6=0.09, I7=0.11, I8=0.02, g=9.81),
    "large-wheels-short": FrosaliRicciParameters(
        R=0.4, Rf=0.4, l=0.85, h=0.15, d=0.0, eps=0.0, m1=3.5, m2=95.0, m3=4.0, m4=2.5,
        I1=0.2, I2=0.38, I3=12.0, I4=14.5, I5=0.25, I6=0.45, I7=0.03, I8=0.012, g=9.80665),
}


def _seed_state(roll: float, steer: float, roll_rate: float, steer_rate: float,
                speed: float, params: FrosaliRicciParameters) -> seed_model.SeedState:
    return seed_model.SeedState(roll=roll, steer=steer, roll_rate=roll_rate, steer_rate=steer_rate,
                                rear_wheel_rate=speed / params.R)


# -- (a) linearization -----------------------------------------------------------------

NAMES = ("M", "C1", "K0", "K2")


@pytest.mark.parametrize("name", ZERO_CASTER_SETS)
def test_linearization_equals_exact_model(name):
    """The seed model's (M, C1, K0, K2) equal the exact Whipple model's for the same bicycle."""
    params = ZERO_CASTER_SETS[name]
    ours = seed_model.canonical_matrices(params)
    exact = linear.canonical_matrices(params.to_benchmark())
    for label, a, b in zip(NAMES, ours, exact):
        scale = np.abs(b).max()
        nonzero = np.abs(b) > 1e-12 * scale
        assert nonzero.any(), label
        rel = np.abs(a[nonzero] - b[nonzero]) / np.abs(b[nonzero])
        assert rel.max() < 1e-10, (label, rel.max())
        assert np.all(np.abs(a[~nonzero]) < 1e-12 * scale), label


def test_linearization_sets_differ():
    """The three parameter sets are genuinely different bicycles (not one set three times)."""
    m_values = [seed_model.canonical_matrices(p)[0][0, 0] for p in ZERO_CASTER_SETS.values()]
    assert len({round(m, 6) for m in m_values}) == 3


# -- (b) agreement with the exact model near upright -------------------------------------


def _acceleration_differences(params: FrosaliRicciParameters, direction: np.ndarray,
                              s: float, speed: float) -> np.ndarray:
    """|exact - seed| of roll, steer and forward acceleration at the scaled state."""
    roll, steer, roll_rate, steer_rate = direction * s
    bench = params.to_benchmark()
    exact_state = model.initial_state(bench, speed=speed, roll=roll, steer=steer,
                                      roll_rate=roll_rate, steer_rate=steer_rate)
    _, acc_exact = model.accelerations(bench, exact_state)
    _, acc_seed = seed_model.accelerations(
        params, _seed_state(roll, steer, roll_rate, steer_rate, speed, params))
    forward_exact = bench.rR * (acc_exact[2] + acc_exact[4])
    forward_seed = params.R * acc_seed[2]
    return np.abs([acc_exact[0] - acc_seed[0], acc_exact[1] - acc_seed[1],
                   forward_exact - forward_seed])


@pytest.mark.parametrize("trial", range(3))
def test_second_order_agreement_with_exact_model(trial):
    """Differences shrink at least as s**2 as the state is scaled toward upright (speed kept).

    Roll and steer accelerations are odd under the mirror image (roll, steer
    and their rates negated) in both models, and their linear parts agree
    (test (a)), so their difference is O(s**3); the forward acceleration is
    even, its difference at least O(s**2).
    """
    rng = np.random.default_rng(100 + trial)
    params = list(ZERO_CASTER_SETS.values())[trial]
    direction = rng.uniform(-1.0, 1.0, 4) * np.array([0.5, 0.5, 1.0, 1.0])
    scales = np.logspace(-1.0, -3.0, 9)
    diffs = np.array([_acceleration_differences(params, direction, s, 4.0) for s in scales])
    slopes = [np.polyfit(np.log(scales), np.log(diffs[:, k]), 1)[0] for k in range(3)]
    assert min(slopes) >= 1.9, slopes
    assert min(slopes[:2]) >= 2.8, slopes  # mirror symmetry: odd differences are O(s**3)
    # and the models are not identical: at s = 0.1 they differ visibly
    assert diffs[0, 0] > 1e-6 and diffs[0, 1] > 1e-6


# -- (c) energy ------------------------------------------------------------------------------


def test_energy_conserved():
    """Unforced, 10 s from nearly upright at 4 m/s: the weave grows to large roll and steer."""
    params = PAPER_ZERO_CASTER
    s0 = seed_model.SeedState(roll=1e-5, rear_wheel_rate=4.0 / params.R)
    run = seed_model.simulate(params, s0, 10.0, dt_output=0.02, rtol=1e-12, atol=1e-12)
    energies = np.array([sum(seed_model.energy(params, run.state(i))) for i in range(len(run.t))])
    drift = np.abs(energies - energies[0]).max() / abs(energies[0])
    assert drift < 1e-9
    # the motion is far from trivial: large lean and steer, kinetic energy exchanged
    assert np.abs(run["roll"]).max() > 0.3
    assert np.abs(run["steer"]).max() > 0.3
    speed = params.R * run["rear_wheel_rate"]
    assert speed.max() - speed.min() > 0.1


@pytest.mark.parametrize(("input_name", "rate"), [("roll_torque", "roll_rate"),
                                                  ("steer_torque", "steer_rate"),
                                                  ("drive_torque", "rear_wheel_rate")])
def test_torque_power(input_name, rate):
    """d(T + V)/dt equals the input torque times the rate it acts on."""
    params = PAPER_ZERO_CASTER
    s = _seed_state(0.2, -0.15, 0.4, -0.3, 4.0, params)
    torque = 3.0
    d = seed_model.derivatives(params, s, {input_name: torque})
    h = 1e-5

    def energy_at(sign: float) -> float:
        values = {n: getattr(s, n) + sign * h * getattr(d, n) for n in seed_model.STATE_NAMES}
        return sum(seed_model.energy(params, values))

    power = (energy_at(1.0) - energy_at(-1.0)) / (2 * h)
    assert abs(power - torque * getattr(s, rate)) < 1e-6 * max(1.0, abs(power))


def test_kinematics_are_the_constraints():
    """derivatives() applies the constraints (11): v_r = R chi', yaw' = v tan psi / l, chi_a' = chi' / cos psi."""
    params = PAPER_ZERO_CASTER
    s = dataclasses.replace(_seed_state(0.3, 0.2, 0.1, -0.2, 5.0, params), yaw=0.7)
    d = seed_model.derivatives(params, s)
    assert math.hypot(d.x, d.y) == pytest.approx(5.0, rel=1e-14)
    assert math.atan2(d.y, d.x) == pytest.approx(0.7, rel=1e-14)
    assert d.yaw == pytest.approx(5.0 * math.tan(0.2) / params.l, rel=1e-14)
    assert d.front_wheel_angle == pytest.approx(s.rear_wheel_rate / math.cos(0.2), rel=1e-14)
    speeds, acc = seed_model.accelerations(params, s)
    # yaw acceleration is the time derivative of the yaw constraint
    h = 1e-6
    ahead = dataclasses.replace(s, steer=s.steer + h * d.steer,
                                rear_wheel_rate=s.rear_wheel_rate + h * d.rear_wheel_rate)
    behind = dataclasses.replace(s, steer=s.steer - h * d.steer,
                                 rear_wheel_rate=s.rear_wheel_rate - h * d.rear_wheel_rate)
    yaw_dd = (seed_model.derivatives(params, ahead).yaw
              - seed_model.derivatives(params, behind).yaw) / (2 * h)
    assert acc[3] == pytest.approx(yaw_dd, rel=1e-7)
    assert speeds[4] == 0.0 and acc[4] == 0.0  # no pitch


def test_simulate_stops_at_the_steer_singularity():
    """From a larger lean the weave takes the steer to pi/2, where yaw' = v tan(psi)/l blows up."""
    params = PAPER_ZERO_CASTER
    with pytest.raises(IntegrationError):
        seed_model.simulate(params, seed_model.SeedState(roll=1e-3, rear_wheel_rate=4.0 / params.R),
                            10.0)


def test_simulate_matches_derivatives_for_a_short_step():
    params = PAPER_ZERO_CASTER
    s0 = _seed_state(0.1, 0.05, 0.2, 0.1, 4.0, params)
    dt = 1e-4
    run = seed_model.simulate(params, s0, dt, dt_output=dt, rtol=1e-12, atol=1e-14)
    d0 = seed_model.derivatives(params, s0)
    d1 = seed_model.derivatives(params, run.state(-1))
    for i, name in enumerate(seed_model.STATE_NAMES):
        step = run.states[-1, i] - run.states[0, i]
        trapezoid = 0.5 * dt * (getattr(d0, name) + getattr(d1, name))  # error O(dt**3)
        assert step == pytest.approx(trapezoid, rel=1e-6, abs=1e-10), name
    assert run.t[-1] == pytest.approx(1e-4)


# -- (d) assumptions ---------------------------------------------------------------------------


@pytest.mark.parametrize(("change", "pattern"), [
    ({"eps": 0.1}, r"eps = 0\.1"),
    ({"d": 0.05}, r"d = 0\.05"),
    ({"Rf": 0.35}, r"Rf = 0\.35"),
])
@pytest.mark.parametrize("call", ["derivatives", "accelerations", "energy", "canonical_matrices",
                                  "simulate"])
def test_assumptions_enforced(change, pattern, call):
    params = dataclasses.replace(PAPER_ZERO_CASTER, **change)
    s = _seed_state(0.1, 0.1, 0.0, 0.0, 4.0, PAPER_ZERO_CASTER)
    calls: dict[str, Callable[[], object]] = {
        "derivatives": lambda: seed_model.derivatives(params, s),
        "accelerations": lambda: seed_model.accelerations(params, s),
        "energy": lambda: seed_model.energy(params, s),
        "canonical_matrices": lambda: seed_model.canonical_matrices(params),
        "simulate": lambda: seed_model.simulate(params, s, 0.1),
    }
    with pytest.raises(ValueError, match=pattern):
        calls[call]()


def test_rejects_benchmark_parameters():
    with pytest.raises(TypeError, match="FrosaliRicciParameters"):
        seed_model.check_assumptions(PAPER_ZERO_CASTER.to_benchmark())


def test_rejects_lateral_force_and_steer_beyond_pi_over_2():
    s = _seed_state(0.1, 0.1, 0.0, 0.0, 4.0, PAPER_ZERO_CASTER)
    with pytest.raises(ValueError, match="lateral_force = 2.0"):
        seed_model.derivatives(PAPER_ZERO_CASTER, s, model.Inputs(lateral_force=2.0))
    with pytest.raises(ValueError, match="steer = 1.6"):
        seed_model.derivatives(PAPER_ZERO_CASTER, dataclasses.replace(s, steer=1.6))
    # bicycle.model.Inputs without lateral force is accepted
    a = seed_model.derivatives(PAPER_ZERO_CASTER, s, model.Inputs(steer_torque=1.0))
    b = seed_model.derivatives(PAPER_ZERO_CASTER, s, seed_model.SeedInputs(steer_torque=1.0))
    assert a == b


# -- (e) the claim about the exact zero-trail bicycle -------------------------------------------


def _exact_pitch_from_geometry(roll: float, steer: float, r: float, w: float) -> float:
    """Pitch of the exact zero-caster, zero-offset bicycle with equal wheels, by bisection.

    Rear hub at height r cos(roll); the front hub C at distance w along the
    pitched rear-frame axis, height r cos(roll) - w sin(pitch) cos(roll); the
    front axle (along the front frame's y axis) has vertical component
    ``a = sin(steer) sin(pitch) cos(roll) - cos(steer) sin(roll)``; the wheel
    touches the ground when the hub height equals r sqrt(1 - a**2).
    """
    def gap(mu: float) -> float:
        a = math.sin(steer) * math.sin(mu) * math.cos(roll) - math.cos(steer) * math.sin(roll)
        return r * math.cos(roll) - w * math.sin(mu) * math.cos(roll) - r * math.sqrt(1.0 - a * a)

    lo, hi = -0.3, 0.3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (gap(mid) > 0.0) == (gap(lo) > 0.0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _exact_yaw_rate_from_geometry(roll: float, steer: float, pitch: float, r: float, w: float,
                                  speed: float) -> float:
    """Yaw rate of the exact zero-caster bicycle at zero roll and steer rates (rigid-geometry kinematics).

    With constant roll, steer and pitch the bicycle moves as a planar rigid
    body: the rear contact at ``speed`` along the heading, turning at the yaw
    rate.  The front contact point then moves with ``v e_x + yaw' e_z x r``
    and must move along the front wheel's ground line, i.e. perpendicular to
    the horizontal projection n of the front axle.
    """
    sr, cr, ss, cs, sp, cp = (math.sin(roll), math.cos(roll), math.sin(steer), math.cos(steer),
                              math.sin(pitch), math.cos(pitch))
    # rolled frame (heading x, lateral y, up z); roll positive to the left
    lx, ly, lz = np.array([1.0, 0.0, 0.0]), np.array([0.0, cr, -sr]), np.array([0.0, sr, cr])
    bx = cp * lx - sp * lz  # rear-frame axis, front end down for positive pitch
    by = ly
    axle = -ss * bx + cs * by  # front frame y axis: steered by 'steer' about bz
    hub = r * lz + w * bx
    down = np.array([0.0, 0.0, -1.0])
    in_plane = down - down.dot(axle) * axle
    contact = hub + r * in_plane / np.linalg.norm(in_plane)
    assert abs(contact[2]) < 1e-12
    n = axle[:2]
    return -speed * n[0] / (-contact[1] * n[0] + contact[0] * n[1])


def test_claim_exact_zero_trail_pitch_and_yaw():
    """Wheels 0.3 m, zero trail (eps = 0, d = 0), wheelbase 1.02 m, roll 0.5, steer 0.3, 4 m/s.

    The claim: the exact model pitches by about -3.6 mrad and yaws about 8.6 %
    faster than v tan(psi) / l.  Measured: pitch -3.6449 mrad, yaw ratio
    1.08554 (8.55 %): both round to the claimed figures.  The exact model's
    numbers are checked against the rigid-geometry formulas above.
    """
    params = PAPER_ZERO_CASTER
    assert params.l == 1.02
    bench = params.to_benchmark()
    assert bench.w == pytest.approx(1.02) and bench.c == 0.0 and bench.lam == 0.0
    roll, steer, speed = 0.5, 0.3, 4.0
    s = model.initial_state(bench, speed=speed, roll=roll, steer=steer)
    yaw_rate = model.derivatives(bench, s).yaw
    ratio = yaw_rate / (speed * math.tan(steer) / params.l)
    # independent geometry
    assert s.pitch == pytest.approx(_exact_pitch_from_geometry(roll, steer, 0.3, 1.02), abs=1e-13)
    assert yaw_rate == pytest.approx(
        _exact_yaw_rate_from_geometry(roll, steer, s.pitch, 0.3, 1.02, speed), rel=1e-12)
    # the claim, to the precision it is stated in
    assert round(s.pitch * 1e3, 1) == -3.6
    assert round((ratio - 1.0) * 100.0, 1) == 8.6
    # the seed model has no pitch and yaws at exactly v tan(psi) / l
    d = seed_model.derivatives(params, _seed_state(roll, steer, 0.0, 0.0, speed, params))
    assert d.yaw == pytest.approx(speed * math.tan(steer) / params.l, rel=1e-15)
