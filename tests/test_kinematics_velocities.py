"""Kinematics of Frosali and Ricci, sections 6-7: angular velocities (eq. 10) and the rolling constraints,
against independent derivations (see tests/test_kinematics.py for the method)."""


from __future__ import annotations

import math

import numpy as np
import sympy as sm

from bicycle import kinematics as kin
from bicycle.eom import Whipple

from support.paper_kinematics import (
    al, c_, chi, chia, ep, mu, PAPER, ps, RNG_SEED, s_, SYM, th,
)


# ===========================================================================
# section 6: angular velocities through eq. (10)
QS = (th, al, mu, ps, chi, chia)
QD = sm.symbols("thd ald mud psd chid chiad", real=True)
thd, ald, mud, psd, chid, chiad = QD


def ddt(m: sm.Matrix) -> sm.Matrix:
    return sum((m.diff(q) * qd for q, qd in zip(QS, QD)), sm.zeros(*m.shape))


def omega_eq10(rot: sm.Matrix) -> sm.Matrix:
    """Eq. (10) with scalar products, symbolically."""
    rd = ddt(rot)
    return sm.Matrix([rd.row(1).dot(rot.row(2)), rd.row(2).dot(rot.row(0)), rd.row(0).dot(rot.row(1))])


OMEGA_PRINTED = {
    "1": sm.Matrix([-ald, chid - thd * s_(al), thd * c_(al)]),
    "2": sm.Matrix([-ald * c_(mu) - thd * c_(al) * s_(mu), mud - thd * s_(al),
                    thd * c_(al) * c_(mu) - ald * s_(mu)]),
    "3": sm.Matrix([-ald * c_(ep) * c_(ps) + thd * (s_(ep) * c_(ps) * c_(al) - s_(ps) * s_(al)),
                    -ald * c_(ep) * s_(ps) - thd * (s_(ep) * s_(ps) * c_(al) + c_(ps) * s_(al)),
                    thd * c_(ep) * c_(al) + ald * s_(ep) + psd]),
    # printed as a four-row vector; rows 1, 3, 4 (row 2 is a spurious duplicate)
    "4": sm.Matrix([-ald * c_(ep) * c_(ps) + thd * (s_(ep) * c_(ps) * c_(al) - s_(ps) * s_(al)),
                    -ald * c_(ep) * s_(ps) - thd * (s_(ep) * s_(ps) * c_(al) + c_(ps) * s_(al)) + chiad,
                    thd * c_(ep) * c_(al) + ald * s_(ep) + psd]),
}
OMEGA_CORRECTED = dict(OMEGA_PRINTED)
OMEGA_CORRECTED["3"] = OMEGA_PRINTED["3"].copy()
OMEGA_CORRECTED["3"][1] = ald * c_(ep) * s_(ps) - thd * (s_(ep) * s_(ps) * c_(al) + c_(ps) * s_(al))
OMEGA_CORRECTED["4"] = OMEGA_CORRECTED["3"] + sm.Matrix([0, chiad, 0])


def test_eq10_defines_angular_velocity():
    """Eq. (10) with scalar products gives the omega with de/dt = omega x e for all three axes."""
    rng = np.random.default_rng(RNG_SEED + 12)
    for name in ("W1", "R2", "W4"):
        rot = SYM[name]
        om_body = omega_eq10(rot)
        om_inertial = rot.T * om_body
        rd = ddt(rot)
        for _ in range(3):
            values = dict(zip(QS + QD + (ep,), rng.uniform(-1.2, 1.2, 13)))
            r = np.array(rot.subs(values).evalf(), dtype=float)
            rdn = np.array(rd.subs(values).evalf(), dtype=float)
            w = np.array(om_inertial.subs(values).evalf(), dtype=float).ravel()
            for k in range(3):
                assert np.allclose(rdn[k], np.cross(w, r[k]), atol=1e-13)
            assert np.allclose(kin.angular_velocity_eq10(r, rdn), np.array(om_body.subs(values).evalf(),
                                                                           dtype=float).ravel(), atol=1e-13)


def test_angular_velocities_section6():
    """omega_1S..omega_4S: eq. (10) applied to the rotation matrices, in the carrier frames' axes.

    The wheels' vectors are printed in the axes of R1 and R3 (not the spinning
    wheel axes): omega_W in the wheel axes is turned back by R_y(chi)^T.
    """
    rng = np.random.default_rng(RNG_SEED + 13)
    spin_r = sm.Matrix([[c_(chi), 0, -s_(chi)], [0, 1, 0], [s_(chi), 0, c_(chi)]])
    spin_f = spin_r.subs(chi, chia)
    derived = {"1": spin_r.T * omega_eq10(SYM["W1"]), "2": omega_eq10(SYM["R2"]),
               "3": omega_eq10(SYM["R3"]), "4": spin_f.T * omega_eq10(SYM["W4"])}
    for name, omega in derived.items():
        for _ in range(4):
            values = dict(zip(QS + QD + (ep,), rng.uniform(-1.2, 1.2, 13)))
            got = np.array(omega.subs(values).evalf(), dtype=float).ravel()
            corrected = np.array(OMEGA_CORRECTED[name].subs(values).evalf(), dtype=float).ravel()
            printed = np.array(OMEGA_PRINTED[name].subs(values).evalf(), dtype=float).ravel()
            assert np.allclose(got, corrected, atol=1e-13), name
            if name in ("3", "4"):
                assert abs(printed[1] - got[1]) > 1e-6
                assert np.allclose(printed[[0, 2]], got[[0, 2]], atol=1e-13)
            else:
                assert np.allclose(printed, got, atol=1e-13)


# ===========================================================================
# section 7: rolling constraints
def test_rear_rolling_constraints():
    """Rear contact velocity minus the material point's = R chi' (cos t, sin t, 0) for any motion.

    So no slip (material point at rest) is exactly the printed pair, with chi
    measured from R1 (not pitching).
    """
    x, y, rr = sm.symbols("x y R", real=True)
    xd, yd = sm.symbols("xd yd", real=True)
    rot = SYM["W1"]
    r1 = SYM["R1"]
    contact = sm.Matrix([x, y, 0])
    hub = contact + rr * r1.row(2).T
    omega = rot.T * omega_eq10(rot)
    hub_vel = ddt(hub) + sm.Matrix([xd, yd, 0])
    v_material = hub_vel + omega.cross(contact - hub)
    gap = sm.Matrix([xd, yd, 0]) - v_material - rr * chid * sm.Matrix([c_(th), s_(th), 0])
    rng = np.random.default_rng(RNG_SEED + 14)
    for _ in range(5):
        values = dict(zip((*QS, *QD, x, y, xd, yd, rr), rng.uniform(-1.2, 1.2, 17)))
        assert np.allclose(np.array(gap.subs(values).evalf(), dtype=float), 0.0, atol=1e-13)


def test_front_rolling_constraints():
    """Front: z' cos t~ + w' sin t~ = Rf (chi_a' + mu~'), z' sin t~ - w' cos t~ = 0 (exact).

    The true contact F = E - Rf (-sin a~ sin t~, sin a~ cos t~, cos a~) moves,
    relative to the front wheel's material point there, by Rf (chi_a' + mu~')
    along the wheel heading: the rear-wheel argument with (t~, a~) and the
    wheel angle chi_a + mu~ counted from R_x(-a~) R_z(t~).  The printed
    ``= R chi_a'`` lacks mu~' (nonzero whenever lean or steer change) and has R
    for Rf.  Checked on the exact front frame (pitched) and the true contact.
    """
    rf = sm.Symbol("R_f", positive=True)
    hub = sm.Matrix(sm.symbols("ex ey ez", real=True))
    hub_d = sm.Matrix(sm.symbols("exd eyd ezd", real=True))
    front = SYM["R3p"]
    wheel = sm.Matrix([[c_(chia), 0, -s_(chia)], [0, 1, 0], [s_(chia), 0, c_(chia)]]) * front
    j3 = front.row(1).T
    zed = sm.Matrix([0, 0, 1])
    u = zed - j3.dot(zed) * j3
    u = u / sm.sqrt(u.dot(u))
    contact_vel = hub_d - rf * ddt(u)  # hub velocity is independent of the angles
    omega = wheel.T * omega_eq10(wheel)
    v_material = hub_d + omega.cross(-rf * u)
    args = (*QS, *QD, ep, *hub, *hub_d, rf)
    gap_f = sm.lambdify(args, contact_vel - v_material, cse=True)
    rng = np.random.default_rng(RNG_SEED + 15)
    h = 1e-6
    for _ in range(5):
        values = dict(zip((*QS, *QD, ep, *hub, *hub_d), rng.uniform(-0.9, 0.9, 19)))
        values[rf] = 0.35
        gap = np.asarray(gap_f(*(values[v] for v in args)), dtype=float).ravel()
        t_, a_, m_, s_v, e_ = (values[th], values[al], values[mu], values[ps], values[ep])
        tt, _, _ = kin.auxiliary_angles(t_, a_, s_v, e_, m_)
        # mu~' by central differences along the angle rates
        rates = (values[thd], values[ald], values[mud], values[psd])

        def mu_t(step: float, q: tuple = (t_, a_, m_, s_v), r: tuple = rates) -> float:
            qq = [qi + step * ri for qi, ri in zip(q, r)]
            return kin.auxiliary_angles(qq[0], qq[1], qq[3], e_, qq[2])[2]

        mt_dot = (mu_t(h) - mu_t(-h)) / (2 * h)
        heading = np.array([math.cos(tt), math.sin(tt), 0.0])
        expected = 0.35 * (values[chiad] + mt_dot) * heading
        assert np.allclose(gap, expected, atol=1e-8)
        assert abs(mt_dot) > 1e-3  # the printed form (mu~' = 0) would be wrong here


def test_front_rolling_constraints_whipple():
    """The Whipple model's rolling front wheel obeys the corrected section-7 constraints."""
    bp = PAPER.to_benchmark()
    model = Whipple(bp)
    rng = np.random.default_rng(RNG_SEED + 16)
    h = 1e-6
    for _ in range(5):
        yaw, roll, steer = rng.uniform(-0.8, 0.8, 3)
        pit = model.pitch(roll, steer)
        u_roll, u_steer, u_rear = rng.uniform(-2.0, 2.0, 3)
        u_yaw, u_pitch, u_front = model.dependent_speeds(roll, pit, steer, u_roll, u_steer, u_rear)
        speed = bp.rR * (u_rear + u_pitch)  # rear contact speed (rear constraint)
        q = np.array([yaw, roll, pit, steer])
        qd = np.array([u_yaw, u_roll, u_pitch, u_steer])

        def contact(step: float, q: np.ndarray = q, qd: np.ndarray = qd) -> np.ndarray:
            y_, r_, p_, s_v = q + step * qd
            return np.array(model.front_contact(y_, r_, p_, s_v))

        def mu_t(step: float, q: np.ndarray = q, qd: np.ndarray = qd) -> float:
            y_, r_, p_, s_v = q + step * qd
            return kin.auxiliary_angles(y_, r_, s_v, bp.lam, p_)[2]

        vel = speed * np.array([math.cos(yaw), math.sin(yaw)]) + (contact(h) - contact(-h)) / (2 * h)
        mt_dot = (mu_t(h) - mu_t(-h)) / (2 * h)
        tt = kin.auxiliary_angles(yaw, roll, steer, bp.lam, pit)[0]
        along = vel[0] * math.cos(tt) + vel[1] * math.sin(tt)
        across = vel[0] * math.sin(tt) - vel[1] * math.cos(tt)
        assert abs(across) < 1e-8
        assert abs(along - bp.rF * (u_front + mt_dot)) < 1e-8
        assert abs(along - bp.rF * u_front) > 1e-4  # the printed form misses Rf mu~'
