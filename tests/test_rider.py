"""The rider's control law: its pieces, and the acceptance cases in the monolithic closed loop.

The closed loop (``tests/support/closed_loop.py``) is the nonlinear bicycle with the
rider's commands evaluated continuously (scipy DOP853, tight tolerance), and
its zero-order-hold variant.  Every case uses the benchmark bicycle of
Meijaard et al. (2007).  The expected values are the requirements of the
rider's brief and properties from the theory (the Riccati equation, the
double integrator's known solution, the steady turn of the linear model,
mirror symmetry, first-order convergence of a zero-order hold), never
numbers read off the code's own output.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from support.closed_loop import Pulse, fit_circle, simulate, simulate_zoh
from rider import Commands, Measurements, Rider, RiderSettings
from rider import lqr as rlqr
from rider import manoeuvres as rman
from scipy.integrate import quad, solve_ivp

from bicycle import BenchmarkParameters
from bicycle import linear as blinear
from bicycle.model import initial_state, whipple

ROOT = Path(__file__).resolve().parents[1]
P = BenchmarkParameters.benchmark()
CANONICAL = blinear.canonical_matrices(P)


def make_rider(v: float = 5.0, **kw) -> Rider:
    settings = RiderSettings(target_speed=v, **kw)
    return Rider(settings, CANONICAL, P.g, Measurements(speed=v))


# =============================================================================
# Riccati equation and LQR
# =============================================================================
def test_care_double_integrator_known_solution():
    # x'' = u, Q = I, R = 1: P = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3] (textbook result)
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    p = rlqr.care(a, b, np.eye(2), np.eye(1))
    s3 = math.sqrt(3.0)
    assert np.allclose(p, [[s3, 1.0], [1.0, s3]], rtol=0, atol=1e-13)
    assert np.allclose(rlqr.lqr(a, b, np.eye(2), np.eye(1)), [[1.0, s3]], atol=1e-13)


def test_care_scalar_known_solution():
    # x' = a x + b u: 2 a P - P^2 b^2 / r + q = 0, stabilizing root
    a, b, q, r = 2.0, 0.5, 3.0, 0.7
    expected = r * (a + math.sqrt(a * a + q * b * b / r)) / (b * b)
    p = rlqr.care(np.array([[a]]), np.array([[b]]), np.array([[q]]), np.array([[r]]))
    assert p[0, 0] == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("v", [1.0, 2.0, 4.3, 6.0, 10.0])
def test_care_on_bicycle_satisfies_equation_and_matches_scipy(v):
    s = RiderSettings()
    a, b = rlqr.state_space(CANONICAL, P.g, v)
    qd, rr = s.lqr_weights()
    q = np.diag(qd)
    r = np.array([[rr]])
    p = rlqr.care(a, b, q, r)
    res = rlqr.care_residual(a, b, q, r, p)
    assert np.abs(res).max() < 1e-10 * np.abs(p).max() * max(1.0, np.abs(a).max())
    assert np.allclose(p, p.T, atol=0.0)
    assert np.all(np.linalg.eigvalsh(p) > 0.0)
    ref = scipy.linalg.solve_continuous_are(a, b, q, r)
    assert np.allclose(p, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_state_space_matches_bicycle_linear():
    for v in (0.0, 3.0, 7.5):
        a, b = rlqr.state_space(CANONICAL, P.g, v)
        a_ref, b_ref = blinear.state_space(P, v)
        assert np.allclose(a, a_ref, rtol=1e-14, atol=1e-12)
        assert np.allclose(b[:, 0], b_ref[:, 1], rtol=1e-14, atol=1e-12)  # steer torque column


def test_care_raises_without_stabilizing_solution():
    # an unstable mode the input cannot reach
    a = np.diag([1.0, -1.0])
    b = np.array([[0.0], [1.0]])
    with pytest.raises(ValueError, match="stabilizing"):
        rlqr.care(a, b, np.eye(2), np.eye(1))


def test_lyapunov_solves_equation():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 4)) - 4.0 * np.eye(4)
    q = rng.normal(size=(4, 4))
    q = q @ q.T
    x = rlqr.lyapunov(a, q)
    assert np.abs(a.T @ x + x @ a + q).max() < 1e-12 * np.abs(q).max()


def test_gain_schedule_is_lqr_at_nodes_and_interpolates_between():
    rider = make_rider()
    sched = rider.schedule
    s = rider.settings
    # Bryson's rule: Q = diag(1/scale^2), R = 1/torque_scale^2
    q = np.diag([s.lqr_roll_scale ** -2, s.lqr_steer_scale ** -2, s.lqr_roll_rate_scale ** -2,
                 s.lqr_steer_rate_scale ** -2])
    r = np.array([[s.lqr_torque_scale ** -2]])
    for v in (1.0, 2.5, 5.0, 12.0):
        a, b = blinear.state_space(P, v)
        pref = scipy.linalg.solve_continuous_are(a, b[:, 1:], q, r)
        kref = (b[:, 1:].T @ pref / r[0, 0]).reshape(4)
        assert np.allclose(sched.gain(v), kref, rtol=1e-8)
    k_lo, k_hi = np.array(sched.gain(5.0)), np.array(sched.gain(5.25))
    assert np.allclose(sched.gain(5.1), k_lo + 0.4 * (k_hi - k_lo), rtol=1e-12)
    assert np.array_equal(sched.gain(0.2), sched.gain(s.gain_speed_min))
    assert np.array_equal(sched.gain(40.0), sched.gain(s.gain_speed_max))


def test_speed_grid_includes_both_ends():
    grid = RiderSettings(gain_speed_min=1.0, gain_speed_max=2.1, gain_speed_step=0.5).speed_grid()
    assert grid == [1.0, 1.5, 2.0, 2.1]


@pytest.mark.parametrize("controller", [1, 0])
def test_balance_loop_stable_over_speed_grid(controller):
    """Inner loop alone: the linearized bicycle (bicycle.linear) with u = -K(v) x."""
    rider = make_rider(controller=controller)
    for v in rider.schedule.speeds:
        if controller == 0 and v < 1.5:
            continue  # the fixed hand-tuned gains are meant for 1.5 m/s and faster
        a, b = blinear.state_space(P, float(v))
        k = rider.schedule.gain(float(v))
        ev = np.linalg.eigvals(a - np.outer(b[:, 1], k))
        assert ev.real.max() < -0.5, (v, ev)


def test_balance_loop_stable_under_zero_order_hold():
    """The LQR loop sampled every 20 ms (the coarsest communication step used) stays stable."""
    rider = make_rider()
    h = 0.02
    for v in rider.schedule.speeds:
        a, b = blinear.state_space(P, float(v))
        k = rider.schedule.gain(float(v))
        # ZOH discretization of (A, B) by the exponential of the augmented matrix
        aug = np.zeros((5, 5))
        aug[:4, :4] = a
        aug[:4, 4] = b[:, 1]
        e = scipy.linalg.expm(aug * h)
        phi, gam = e[:4, :4], e[:4, 4]
        rho = np.abs(np.linalg.eigvals(phi - np.outer(gam, k))).max()
        assert rho < 1.0 - 1e-3, (v, rho)


def _yaw_rate_coefficients(v: float) -> tuple[float, float]:
    """d(yaw rate)/d(steer) and d(yaw rate)/d(steer rate) of the nonlinear model, upright at speed v."""
    wh = whipple(P)
    eps = 1e-7

    def yaw_rate(steer: float, steer_rate: float) -> float:
        st = initial_state(P, speed=v, steer=steer, steer_rate=steer_rate)
        return wh.dependent_speeds(st.roll, st.pitch, st.steer, 0.0, st.steer_rate, st.rear_wheel_rate)[0]

    assert abs(yaw_rate(0.0, 0.0)) < 1e-15
    return ((yaw_rate(eps, 0.0) - yaw_rate(-eps, 0.0)) / (2 * eps),
            (yaw_rate(0.0, eps) - yaw_rate(0.0, -eps)) / (2 * eps))


def _cascade_matrix(rider: Rider, v: float) -> np.ndarray:
    """Linearized closed loop: bicycle (roll, steer, rates), heading and lateral position, straight path.

    The rider's commands are linearized numerically (central differences of
    ``Rider.commands``), the bicycle is ``bicycle.linear.state_space``, the
    yaw rate is linearized from the nonlinear rolling constraints and the
    lateral position obeys y' = v yaw.
    """
    a_b, b_b = blinear.state_space(P, v)
    c_steer, c_rate = _yaw_rate_coefficients(v)
    base = {"x": 20.0, "y": 0.0, "yaw": 0.0, "roll": 0.0, "roll_rate": 0.0, "steer": 0.0,
            "steer_rate": 0.0, "speed": v}
    names = ("roll", "steer", "roll_rate", "steer_rate", "yaw", "y")
    grad = np.zeros(6)
    eps = 1e-6
    for j, name in enumerate(names):
        up = rider.commands(0.0, Measurements(**{**base, name: eps})).steer_torque
        dn = rider.commands(0.0, Measurements(**{**base, name: -eps})).steer_torque
        grad[j] = (up - dn) / (2 * eps)
    a = np.zeros((6, 6))
    a[:4, :4] = a_b
    a[:4, :] += np.outer(b_b[:, 1], grad)
    a[4, 1], a[4, 3] = c_steer, c_rate
    a[5, 4] = v
    return a


def test_yaw_rate_linearization_is_meijaards_kinematics():
    # the linearized kinematics of Meijaard et al. (2007), appendix A:
    # yaw rate = (v steer + c steer rate) cos(lambda) / w
    for v in (2.0, 5.0):
        c_steer, c_rate = _yaw_rate_coefficients(v)
        assert c_steer == pytest.approx(v * math.cos(P.lam) / P.w, rel=1e-6)
        assert c_rate == pytest.approx(P.c * math.cos(P.lam) / P.w, rel=1e-6)


@pytest.mark.parametrize("controller", [1, 0])
def test_path_following_cascade_stable_from_1_5_to_10_m_s(controller):
    for v in (1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0):
        rider = make_rider(v, controller=controller)
        ev = np.linalg.eigvals(_cascade_matrix(rider, v))
        assert ev.real.max() < -0.2, (v, ev)


def test_steady_turn_feedforward_holds_the_nonlinear_bicycle():
    """At (roll, s_ss roll) with torque T_ss roll the nonlinear accelerations vanish to third order."""
    wh = whipple(P)
    for v in (2.0, 4.0, 8.0):
        steer_per_roll, torque_per_roll = rlqr.steady_turn(CANONICAL, P.g, v)
        acc, acc_free = [], []
        for roll in (0.02, 0.01):
            st = initial_state(P, speed=v, roll=roll, steer=steer_per_roll * roll)
            _, du = wh.accelerations(st.roll, st.pitch, st.steer, 0.0, 0.0, st.rear_wheel_rate,
                                     (torque_per_roll * roll, 0.0, 0.0, 0.0))
            _, du0 = wh.accelerations(st.roll, st.pitch, st.steer, 0.0, 0.0, st.rear_wheel_rate,
                                      (0.0, 0.0, 0.0, 0.0))
            acc.append(math.hypot(du[0], du[1]))
            acc_free.append(math.hypot(du0[0], du0[1]))
        # the mirror symmetry of the bicycle removes the second-order term: ratio 2^3
        assert acc[0] / acc[1] > 6.0, (v, acc)
        # without the torque the same pose is far from equilibrium (first order)
        assert acc_free[0] / acc_free[1] == pytest.approx(2.0, rel=0.05)
        assert acc[1] < 0.01 * acc_free[1]


# =============================================================================
# paths
# =============================================================================
def _normal_offset_points(path, us, ds):
    pts = []
    for u in us:
        f0, f1, _ = path.f(u)
        sec = math.sqrt(1 + f1 * f1)
        for d in ds:
            pts.append((u, d, u - d * f1 / sec, f0 + d / sec))
    return pts


@pytest.mark.parametrize("path", [rman.LaneChange(5.0, 3.5, 20.0), rman.LaneChange(5.0, -2.0, 8.0),
                                  rman.Slalom(5.0, 1.0, 20.0)])
def test_graph_path_projection_along_normals(path):
    for u, d, xi, eta in _normal_offset_points(path, np.linspace(-3, 60, 41), (-0.7, -0.1, 0.0, 0.25, 0.6)):
        pp = path.project(xi, eta, 0.0)
        assert pp.xi == pytest.approx(u, abs=1e-9)
        assert pp.lateral_error == pytest.approx(d, abs=1e-9)
        f0, f1, f2 = path.f(u)
        assert pp.heading == pytest.approx(math.atan(f1), abs=1e-12)
        assert pp.curvature == pytest.approx(f2 / (1 + f1 * f1) ** 1.5, abs=1e-12)


def test_graph_path_projection_is_the_closest_point():
    path = rman.LaneChange(5.0, 3.5, 20.0)
    dense = np.linspace(-10, 50, 600001)
    curve = np.array([path.f(u)[0] for u in dense])
    rng = np.random.default_rng(7)
    for _ in range(20):
        xi, eta = rng.uniform(0, 40), rng.uniform(-1, 4.5)
        pp = path.project(xi, eta, 0.0)
        best = np.sqrt((dense - xi) ** 2 + (curve - eta) ** 2).min()
        assert abs(pp.lateral_error) == pytest.approx(best, abs=1e-6)


def test_lane_change_shape():
    path = rman.LaneChange(5.0, 3.5, 20.0)
    assert path.f(4.99) == (0.0, 0.0, 0.0)
    assert path.f(25.0)[0] == pytest.approx(3.5, abs=1e-12)
    assert path.f(15.0)[0] == pytest.approx(1.75, abs=1e-12)  # half-way, by symmetry
    for x in (5.0, 25.0):  # heading and curvature continuous: zero at both ends
        assert path.f(x)[1:] == pytest.approx((0.0, 0.0), abs=1e-12)
    # derivatives are those of the function (finite differences)
    for x in (9.0, 14.0, 21.0):
        h = 1e-5
        assert path.f(x)[1] == pytest.approx((path.f(x + h)[0] - path.f(x - h)[0]) / (2 * h), rel=1e-7)
        assert path.f(x)[2] == pytest.approx((path.f(x + h)[1] - path.f(x - h)[1]) / (2 * h), rel=1e-6)


def test_slalom_shape():
    path = rman.Slalom(5.0, 1.0, 20.0)
    assert path.f(5.0) == (0.0, 0.0, 0.0)
    assert path.f(5.0 + 25.0)[0] == pytest.approx(1.0, abs=1e-12)   # 1.25 wavelengths: crest
    assert path.f(5.0 + 35.0)[0] == pytest.approx(-1.0, abs=1e-12)  # 1.75 wavelengths: trough
    for x in (12.0, 33.0):
        h = 1e-5
        assert path.f(x)[1] == pytest.approx((path.f(x + h)[0] - path.f(x - h)[0]) / (2 * h), rel=1e-6)
        assert path.f(x)[2] == pytest.approx((path.f(x + h)[1] - path.f(x - h)[1]) / (2 * h), rel=1e-5)


def test_graph_path_preview_heading_is_arc_length_ahead():
    path = rman.LaneChange(5.0, 3.5, 20.0)
    ahead = 6.0
    for u0 in (3.0, 10.0, 16.0):
        pp = path.project(u0, path.f(u0)[0], ahead)

        def arc(u, u0=u0):
            return quad(lambda s: math.sqrt(1 + path.f(s)[1] ** 2), u0, u, epsabs=1e-13)[0]

        lo, hi = u0, u0 + ahead
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if arc(mid) < ahead else (lo, mid)
        assert pp.heading_ahead == pytest.approx(math.atan(path.f(lo)[1]), abs=1e-7)


@pytest.mark.parametrize("radius", [10.0, -10.0, 4.0])
def test_turn_path(radius):
    start = 4.0
    path = rman.Turn(start, radius)
    sign = math.copysign(1.0, radius)
    cy = radius
    # lead-in: point 0.2 m left of the line
    pp = path.project(1.0, 0.2, 3.0)
    assert (pp.lateral_error, pp.heading, pp.curvature) == (0.2, 0.0, 0.0)
    assert pp.heading_ahead == pytest.approx(0.0)  # 1 + 3 m ahead: still on the lead-in
    pp = path.project(2.0, 0.0, 3.0)
    assert pp.heading_ahead == pytest.approx(1.0 / radius)  # 1 m of the 3 m on the circle
    # on the circle, a quarter lap on, 0.3 m towards the centre
    r = abs(radius)
    xi, eta = start + r - 0.3, cy
    pp = path.project(xi, eta, 2.0, turned=sign * 0.5 * math.pi)
    assert pp.heading == pytest.approx(sign * 0.5 * math.pi, abs=1e-12)
    assert pp.curvature == pytest.approx(1.0 / radius)
    # the centre lies to the left of travel for a left turn, to the right for a right turn
    assert pp.lateral_error == pytest.approx(sign * 0.3, abs=1e-12)
    assert (pp.xi, pp.eta) == pytest.approx((start + r, cy), abs=1e-12)
    assert pp.heading_ahead - pp.heading == pytest.approx(2.0 / radius)
    # end of a lap, just before the entry, slightly inside: the circle, not the lead-in
    xi, eta = start - 0.5, sign * 0.05
    late = path.project(xi, eta, 1.0, turned=sign * 1.9 * math.pi)
    early = path.project(xi, eta, 1.0, turned=0.0)
    assert early.lateral_error == pytest.approx(sign * 0.05) and early.heading == 0.0
    assert late.heading == pytest.approx(-sign * math.asin(0.5 / r), abs=2e-3)
    # continuity across the entry line xi = start
    a = path.project(start - 1e-9, sign * 0.1, 2.0)
    b = path.project(start + 1e-9, sign * 0.1, 2.0)
    for f in ("lateral_error", "heading", "heading_ahead"):
        assert getattr(a, f) == pytest.approx(getattr(b, f), abs=1e-8)


def test_make_path_rejects_unknown_maneuver():
    with pytest.raises(ValueError, match="maneuver = 7"):
        rman.make_path(7, 1.0, lane_offset=1, lane_change_length=1, turn_radius=5,
                       slalom_amplitude=1, slalom_wavelength=1)


def test_path_is_laid_out_from_the_start_pose():
    """A lane change from a rotated, shifted start pose: errors are measured in that frame."""
    yaw0 = 0.7
    start = Measurements(x=3.0, y=-2.0, yaw=yaw0, speed=5.0)
    rider = Rider(RiderSettings(maneuver=1, lane_offset=3.5), CANONICAL, P.g, start)
    # 40 m along the start heading and 3.5 m to its left: on the new lane, no error
    c, s = math.cos(yaw0), math.sin(yaw0)
    m = Measurements(x=3.0 + 40 * c - 3.5 * s, y=-2.0 + 40 * s + 3.5 * c, yaw=yaw0, speed=5.0)
    cmd = rider.commands(0.0, m)
    assert cmd.lateral_error == pytest.approx(0.0, abs=1e-12)
    assert cmd.heading_reference == pytest.approx(yaw0, abs=1e-12)
    assert cmd.roll_reference == pytest.approx(0.0, abs=1e-12)
    # before the manoeuvre start (5 m at 5 m/s x 1 s), on the start line 1 m to the right
    m = Measurements(x=3.0 + 2 * c + s, y=-2.0 + 2 * s - c, yaw=yaw0, speed=5.0)
    assert rider.commands(0.0, m).lateral_error == pytest.approx(-1.0, abs=1e-12)


# =============================================================================
# the control law
# =============================================================================
def test_references_have_the_papers_signs():
    rider = make_rider()
    # right of the path (y < 0), heading straight: turn left, so lean left
    cmd = rider.commands(0.0, Measurements(x=0.0, y=-0.5, speed=5.0))
    assert cmd.lateral_error == pytest.approx(-0.5)
    assert cmd.heading_reference > 0.0
    assert cmd.roll_reference > 0.0
    # on a left turn the steady-state lean is to the left: tan(roll) = v^2 kappa / g
    turn = make_rider(4.0, maneuver=2, turn_radius=10.0, curvature_preview_time=0.5)
    on_circle = Measurements(x=4.0 + 10.0, y=10.0, yaw=0.5 * math.pi, speed=4.0)
    cmd = turn.commands(0.0, on_circle)
    assert cmd.roll_reference == pytest.approx(math.atan(16.0 / (P.g * 10.0)), rel=1e-9)


def test_steady_turn_feedforward_is_what_the_rider_applies():
    """On the circle, at the reference lean and steer with no rates, the torque is the steady-turn torque."""
    v = 4.0  # a grid speed: the table holds the exact values there
    rider = make_rider(v, maneuver=2, turn_radius=10.0)
    on_circle = Measurements(x=4.0 + 10.0, y=10.0, yaw=0.5 * math.pi, speed=v)
    roll_ref = rider.commands(0.0, on_circle).roll_reference
    steer_per_roll, torque_per_roll = rlqr.steady_turn(CANONICAL, P.g, v)
    pose = Measurements(x=4.0 + 10.0, y=10.0, yaw=0.5 * math.pi, roll=roll_ref,
                        steer=steer_per_roll * roll_ref, speed=v)
    cmd = rider.commands(0.0, pose)
    assert cmd.roll_reference == roll_ref
    assert cmd.steer_torque == pytest.approx(torque_per_roll * roll_ref, rel=1e-9)
    assert torque_per_roll * roll_ref < -0.1  # below the capsize speed the rider holds against the turn


@pytest.mark.parametrize("controller", [1, 0])
def test_steer_into_the_fall(controller):
    rider = make_rider(controller=controller)
    left = rider.commands(0.0, Measurements(roll=0.02, speed=5.0))
    right = rider.commands(0.0, Measurements(roll=-0.02, speed=5.0))
    assert left.steer_torque > 0.0  # leaning left: turn the front frame left
    assert right.steer_torque == pytest.approx(-left.steer_torque, rel=1e-12)


def test_commands_are_direct_feedthrough_and_pure():
    rider = make_rider()
    rider.drive_integral = 1.25
    before = rider.get_state()
    a = rider.commands(0.3, Measurements(roll=0.01, speed=4.9))
    b = rider.commands(0.3, Measurements(roll=0.02, speed=4.9))
    assert a.steer_torque != b.steer_torque
    assert rider.get_state() == before
    assert rider.commands(0.3, Measurements(roll=0.01, speed=4.9)) == a
    assert isinstance(a, Commands)


def test_steer_torque_saturation():
    for controller in (1, 0):
        rider = make_rider(controller=controller, max_steer_torque=7.5)
        hi = rider.commands(0.0, Measurements(roll=1.0, roll_rate=3.0, speed=5.0))
        lo = rider.commands(0.0, Measurements(roll=-1.0, roll_rate=-3.0, speed=5.0))
        assert hi.steer_torque == 7.5
        assert lo.steer_torque == -7.5


def test_drive_torque_saturation_and_pi():
    rider = make_rider(5.0, max_drive_torque=12.0)
    assert rider.commands(0.0, Measurements(speed=1.0)).drive_torque == 12.0
    assert rider.commands(0.0, Measurements(speed=9.0)).drive_torque == -12.0
    s = rider.settings
    small = rider.commands(0.0, Measurements(speed=4.9)).drive_torque
    assert small == pytest.approx(s.speed_kp * 0.1, rel=1e-12)
    assert rider.derivatives(0.0, Measurements(speed=4.9)) == pytest.approx([s.speed_ki * 0.1])


def test_anti_windup_bounds_the_integral():
    rider = make_rider(5.0)
    s = rider.settings
    m = Measurements(speed=1.0)  # 4 m/s short: saturated for good
    for k in range(100):
        rider.advance(0.1 * k, 0.1, m)
    e = 4.0
    # back-calculation: the integral settles where Ki e = (u_raw - Tmax) / Tt
    expected = s.max_drive_torque - s.speed_kp * e + s.speed_ki * e * s.speed_tracking_time
    assert rider.drive_integral == pytest.approx(expected, rel=1e-3)
    assert abs(rider.drive_integral) < 0.25 * s.speed_ki * e * 10.0  # plain integration: Ki e t = 400


@pytest.mark.parametrize(("speed", "i0", "h"), [
    (4.95, 0.0, 2.0),      # linear range throughout
    (4.0, 0.0, 3.0),       # enters the upper saturation
    (6.5, 0.0, 3.0),       # enters the lower saturation
    (5.3, 60.0, 4.0),      # starts wound up, leaves the saturation, crosses the linear range
    (4.7, -70.0, 4.0),
    (5.0, 55.0, 2.0),      # zero error, starts saturated: decays to the limit
])
def test_advance_is_the_exact_solution_of_derivatives(speed, i0, h):
    rider = make_rider(5.0)
    m = Measurements(speed=speed)
    rider.drive_integral = i0

    def rhs(t, z):
        rider.drive_integral = float(z[0])
        return rider.derivatives(t, m)

    sol = solve_ivp(rhs, (0.0, h), [i0], method="DOP853", rtol=1e-13, atol=1e-12, max_step=0.01)
    rider.drive_integral = i0
    rider.advance(0.0, h, m)
    assert rider.drive_integral == pytest.approx(sol.y[0, -1], abs=1e-8)
    # splitting the step changes nothing (beyond rounding)
    rider.drive_integral = i0
    rider.advance(0.0, 0.37 * h, m)
    rider.advance(0.37 * h, 0.63 * h, m)
    assert rider.drive_integral == pytest.approx(sol.y[0, -1], abs=1e-8)


def test_state_save_restore_bit_for_bit():
    settings = RiderSettings(maneuver=1)
    start = Measurements(speed=5.0)
    a = Rider(settings, CANONICAL, P.g, start)
    rng = np.random.default_rng(11)
    ms = [Measurements(x=5.0 * k * 0.05, y=rng.normal(0, 0.2), yaw=rng.normal(0, 0.1),
                       roll=rng.normal(0, 0.05), roll_rate=rng.normal(0, 0.1), steer=rng.normal(0, 0.05),
                       steer_rate=rng.normal(0, 0.1), speed=5.0 + rng.normal(0, 1.5)) for k in range(60)]
    for k, m in enumerate(ms[:30]):
        a.advance(0.05 * k, 0.05, m)
    snapshot = json.loads(json.dumps(a.get_state()))
    tail_a = []
    for k, m in enumerate(ms[30:], start=30):
        tail_a.append((a.commands(0.05 * k, m), a.derivatives(0.05 * k, m)))
        a.advance(0.05 * k, 0.05, m)
    b = Rider(settings, CANONICAL, P.g, start)
    b.set_state(snapshot)
    tail_b = []
    for k, m in enumerate(ms[30:], start=30):
        tail_b.append((b.commands(0.05 * k, m), b.derivatives(0.05 * k, m)))
        b.advance(0.05 * k, 0.05, m)
    assert tail_a == tail_b  # exact equality of every float
    assert a.get_state() == b.get_state()
    assert a.drive_integral != 0.0


def test_set_state_rejects_garbage():
    rider = make_rider()
    with pytest.raises(ValueError, match="version"):
        rider.set_state({"drive_integral": 1.0})
    with pytest.raises(ValueError, match="drive_integral"):
        rider.set_state({"version": 1, "drive_integral": float("nan")})


@pytest.mark.parametrize(("field", "value"), [
    ("controller", 2), ("controller", 0.5), ("controller", True), ("maneuver", 4), ("maneuver", -1),
    ("target_speed", 0.0), ("target_speed", float("nan")), ("turn_radius", 0.5), ("turn_radius", -0.2),
    ("slalom_amplitude", -1.0), ("slalom_wavelength", 0.0), ("max_steer_torque", 0.0),
    ("max_drive_torque", -3.0), ("maneuver_start", -0.1), ("lane_offset", float("inf")),
    ("lane_change_length", 0.0), ("preview_time", 0.0), ("heading_time", -1.0),
    ("curvature_preview_time", -0.5), ("max_roll_reference", 1.3), ("lqr_roll_scale", 0.0),
    ("lqr_torque_scale", -3.0), ("lqr_steer_rate_scale", float("inf")),
    ("gain_speed_min", 0.0), ("gain_speed_max", 0.5),
    ("speed_tracking_time", 0.0), ("speed_kp", -1.0), ("hand_roll_gain", -5.0), ("target_speed", "5"),
])
def test_bad_settings_raise_naming_field_and_value(field, value):
    with pytest.raises(ValueError) as err:
        RiderSettings(**{field: value})
    text = str(err.value)
    assert text.startswith(f"{field} = ")
    assert repr(value) in text


def test_settings_table_lists_every_field_with_an_fmi_unit():
    import dataclasses

    from bicycle_fmi.slave import UNITS

    from rider.control import SETTINGS_TABLE
    assert [row[0] for row in SETTINGS_TABLE] == [f.name for f in dataclasses.fields(RiderSettings)]
    defaults = RiderSettings()
    for name, unit, text, ranges in SETTINGS_TABLE:
        assert unit in UNITS, (name, unit)
        assert text
        if ranges:  # the default lies in the range
            value = getattr(defaults, name)
            assert float(ranges.get("min", "-inf")) <= value <= float(ranges.get("max", "inf")), name


def test_path_point_is_the_foot_of_the_lateral_error():
    yaw0 = -0.4
    start = Measurements(x=1.0, y=2.0, yaw=yaw0, speed=4.0)
    for maneuver in (0, 1, 2, 3):
        rider = Rider(RiderSettings(maneuver=maneuver, target_speed=4.0), CANONICAL, P.g, start)
        for k in range(8):
            m = Measurements(x=1.0 + 3.0 * k, y=2.0 - 1.3 * k + 0.3 * (-1) ** k, yaw=yaw0, speed=4.0)
            px, py = rider.path_point(m)
            e = rider.commands(0.0, m).lateral_error
            assert math.hypot(m.x - px, m.y - py) == pytest.approx(abs(e), abs=1e-9)


def test_settings_accept_integral_floats():
    s = RiderSettings(controller=0.0, maneuver=2.0)
    assert (s.controller, s.maneuver) == (0, 2)
    assert type(s.controller) is int


def test_rider_rejects_bad_construction():
    good = Measurements(speed=5.0)
    with pytest.raises(ValueError, match="gain_speed_min"):
        Rider(RiderSettings(gain_speed_min=0.5), CANONICAL, P.g, good)  # the steady-turn singularity
    with pytest.raises(ValueError, match="canonical"):
        Rider(RiderSettings(), CANONICAL[:3], P.g, good)
    with pytest.raises(ValueError, match="g = "):
        Rider(RiderSettings(), CANONICAL, 0.0, good)
    with pytest.raises(ValueError, match="measurement yaw"):
        Rider(RiderSettings(), CANONICAL, P.g, Measurements(yaw=float("nan")))
    rider = Rider(RiderSettings(), CANONICAL, P.g, good)
    with pytest.raises(ValueError, match="measurement roll_rate"):
        rider.commands(0.0, Measurements(roll_rate=float("inf"), speed=5.0))
    with pytest.raises(ValueError, match="h = "):
        rider.advance(0.0, -0.1, good)


def test_rider_package_needs_only_numpy_and_the_standard_library():
    code = (
        "import sys\n"
        "sys.modules['bicycle'] = None\n"  # importing bicycle would now fail
        f"sys.path.insert(0, {str(ROOT / 'fmu_src')!r})\n"
        "import rider, rider.control, rider.lqr, rider.manoeuvres\n"
        "top = {m.split('.')[0] for m, mod in sys.modules.items() if mod is not None}\n"
        "extra = sorted(t for t in top - set(sys.stdlib_module_names) - {'numpy', 'rider'}"
        " if not t.startswith('_'))\n"
        "print(','.join(extra))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


# =============================================================================
# acceptance in the monolithic closed loop
# =============================================================================
def _saturated_fraction(run, limit):
    return float(np.mean(np.abs(run.steer_torque) >= limit * (1 - 1e-12)))


def test_without_rider_the_pushed_bicycle_falls_at_2_m_s():
    run = simulate(None, 2.0, 10.0, pulse=Pulse())
    assert run.fallen_at is not None
    assert run.fallen_at < 10.0
    assert np.abs(run["roll"]).max() == pytest.approx(1.2, abs=1e-6)


@pytest.mark.parametrize("controller", [1, 0])
@pytest.mark.parametrize("v", [2.0, 3.0, 5.0, 8.0])
def test_straight_push(v, controller):
    settings = RiderSettings(controller=controller, target_speed=v)
    run = simulate(settings, v, 10.0, pulse=Pulse(force=50.0, start=1.0, duration=0.1))
    assert run.fallen_at is None
    assert np.abs(run["roll"]).max() < 0.35
    assert np.abs(run["roll"]).max() > 1e-3  # the push did something
    assert abs(run["yaw"][-1]) < 0.05
    assert abs(run["y"][-1]) < 0.1  # back on the line
    assert np.abs(run.steer_torque).max() <= settings.max_steer_torque
    assert abs(run.speed[-1] - v) < 0.01


@pytest.mark.parametrize("controller", [1, 0])
def test_slow_balance_2_m_s(controller):
    # from a 0.05 rad lean: alone the bicycle falls, with the rider it recovers
    alone = simulate(None, 2.0, 10.0, roll=0.05)
    assert alone.fallen_at is not None
    run = simulate(RiderSettings(controller=controller, target_speed=2.0), 2.0, 10.0, roll=0.05)
    assert run.fallen_at is None
    assert np.abs(run["roll"]).max() < 0.35
    assert np.abs(run["roll"][run.t >= 8.0]).max() < 0.01
    assert abs(run["yaw"][-1]) < 0.05


@pytest.fixture(scope="module")
def lane_change():
    return simulate(RiderSettings(maneuver=1, lane_offset=3.5, target_speed=5.0), 5.0, 10.0)


@pytest.mark.parametrize("controller", [1, 0])
def test_lane_change(controller, lane_change):
    settings = RiderSettings(controller=controller, maneuver=1, lane_offset=3.5, target_speed=5.0)
    run = lane_change if controller == 1 else simulate(settings, 5.0, 10.0)
    assert run.fallen_at is None
    late = run.t >= 8.0
    assert np.abs(run["y"][late] - 3.5).max() < 0.10
    assert np.abs(run["yaw"][late]).max() < 0.02
    assert np.abs(run["roll"]).max() < 0.35
    assert np.abs(run.steer_torque).max() <= settings.max_steer_torque
    assert _saturated_fraction(run, settings.max_steer_torque) < 0.05
    assert np.abs(run.lateral_error).max() < 0.3
    assert abs(run.at("y", 1.0)) < 0.05  # the manoeuvre has not begun before 1 s


def test_lane_change_mirror_symmetry(lane_change):
    mirrored = simulate(RiderSettings(maneuver=1, lane_offset=-3.5, target_speed=5.0), 5.0, 10.0)
    for name in ("y", "yaw", "roll", "steer"):
        assert np.abs(mirrored[name] + lane_change[name]).max() < 1e-6, name
    assert np.abs(mirrored["x"] - lane_change["x"]).max() < 1e-6


def test_lane_change_with_saturated_steer_torque():
    settings = RiderSettings(maneuver=1, max_steer_torque=0.3)
    run = simulate(settings, 5.0, 10.0)
    assert run.fallen_at is None
    assert np.abs(run.steer_torque).max() <= 0.3
    assert 0.02 < _saturated_fraction(run, 0.3) < 0.5
    assert np.abs(run["roll"]).max() < 0.35
    assert abs(run["y"][-1] - 3.5) < 0.2


@pytest.mark.parametrize("radius", [10.0, -10.0])
def test_steady_turn(radius):
    run = simulate(RiderSettings(maneuver=2, turn_radius=radius, target_speed=4.0), 4.0, 20.0)
    assert run.fallen_at is None
    late = run.t >= 12.0
    cx, cy, r = fit_circle(run["x"][late], run["y"][late])
    assert r == pytest.approx(10.0, rel=0.05)
    # the circle is entered from the straight at 4 m/s x 1 s = 4 m: centre (4, radius)
    assert math.hypot(cx - 4.0, cy - radius) < 0.3
    yaw_rate = np.gradient(run["yaw"], run.t)[late]
    assert np.median(run.speed[late] / np.abs(yaw_rate)) == pytest.approx(10.0, rel=0.05)
    assert np.sign(yaw_rate).min() == np.sign(radius) == np.sign(yaw_rate).max()
    # leaning into the turn: left for a left turn
    assert np.all(np.sign(run["roll"][late]) == np.sign(radius))
    assert np.abs(run["roll"]).max() < 0.35


def test_slalom():
    """Tolerance: |lateral error| < 0.25 m throughout (amplitude 1 m, wavelength 20 m, 5 m/s)."""
    settings = RiderSettings(maneuver=3, slalom_amplitude=1.0, slalom_wavelength=20.0, target_speed=5.0)
    run = simulate(settings, 5.0, 15.0)
    assert run.fallen_at is None
    assert np.abs(run["roll"]).max() < 0.35
    assert np.abs(run.lateral_error).max() < 0.25
    late = run.t >= 7.0  # after the one-wavelength ramp-in (start 5 m, ramp 20 m)
    assert run["y"][late].max() > 0.75 and run["y"][late].min() < -0.75
    assert np.abs(run.steer_torque).max() <= settings.max_steer_torque


# =============================================================================
# zero-order hold: convergence to the continuous loop
# =============================================================================
def _roll_error(run, ref):
    """Max |roll difference| at the times common to both (multiples of 20 ms)."""
    step = int(round(0.02 / (run.t[1] - run.t[0])))
    ref_step = int(round(0.02 / (ref.t[1] - ref.t[0])))
    a, b = run["roll"][::step], ref["roll"][::ref_step]
    n = min(a.size, b.size)
    assert np.allclose(run.t[::step][:n], ref.t[::ref_step][:n], atol=1e-9)
    return float(np.abs(a[:n] - b[:n]).max())


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_zero_order_hold_converges_at_first_order(scheme, lane_change):
    settings = RiderSettings(maneuver=1, lane_offset=3.5, target_speed=5.0)
    errors = [_roll_error(simulate_zoh(settings, 5.0, 10.0, h, scheme=scheme), lane_change)
              for h in (0.02, 0.01, 0.005, 0.0025)]
    ratios = [errors[k] / errors[k + 1] for k in range(3)]
    assert all(1.7 < q < 2.3 for q in ratios), (errors, ratios)


@pytest.mark.slow
def test_zero_order_hold_at_1_ms_is_within_1e_3_rad(lane_change):
    settings = RiderSettings(maneuver=1, lane_offset=3.5, target_speed=5.0)
    run = simulate_zoh(settings, 5.0, 10.0, 0.001)
    assert _roll_error(run, lane_change) < 1e-3
    assert abs(run["y"][-1] - lane_change["y"][-1]) < 1e-3
