"""Kinematics of Frosali and Ricci, sections 2-7: the printed formulas against independent derivations.

Every printed formula checked here is transcribed from the paper twice where
the paper has a typo: ``*_printed`` (as printed, OCR noise such as "+ -"
removed) and ``*_corrected``.  The independent derivations are

* symbolic products of elementary alias rotations built with
  ``sympy.physics.vector`` (``frame.dcm(N)``: rows are the frame's unit
  vectors in the inertial axes);
* numeric vector constructions of the paper's points A, B, C, D, E, F with
  rotation matrices from ``scipy.spatial.transform.Rotation`` (the alias
  matrix is the transpose of the active rotation), the true lowest point of a
  wheel by numerical minimisation, and a bracketing root finder for the pitch.

The erratum entries of ``docs/seed-errata.md`` name the test that checks them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sm
from scipy.optimize import brentq, minimize

from bicycle import kinematics as kin
from bicycle.parameters import BenchmarkParameters, FrosaliRicciParameters

from support.paper_kinematics import (
    al, alias, ALPHAS, alt, c_, E3, ep, geometry, is_trig_zero, is_zero, lowest_point_of_disc, mu, mut,
    PAPER, paper_points, pitch_grids, pitch_independent, ps, PSI_FINE, PSI_GRID, r1_ind, R1_PRINTED,
    R2_CORRECTED, R2_PRINTED, r3_ind, R3_PRINTED, RNG_SEED, RT_PRINTED, s_, SYM, th, tht, Z,
)


# ===========================================================================
# (a) the paper's claim about cos(mu), section 4
def test_pitch_claim_0278_percent():
    """max(1 - cos mu) of eq. (7) over the paper's grid is 0.278 %, as printed (with d = 0.05 m)."""
    worst = max(float(np.max(1.0 - np.cos(kin.pitch_eq7(PAPER, a, PSI_FINE)))) for a in ALPHAS)
    print(f"max(1 - cos mu), eq. (7), d = 0.05 m: {worst:.7f}")
    assert 0.00278 <= worst < 0.00279
    # the maximum sits at the ends of the steer range, with the largest lean
    a, s = np.meshgrid(ALPHAS, PSI_FINE, indexing="ij")
    k = np.unravel_index(np.argmax(1.0 - np.cos(kin.pitch_eq7(PAPER, a, s))), a.shape)
    assert abs(abs(a[k]) - math.pi / 4) < 1e-15
    assert abs(abs(s[k]) - math.pi / 2) < 1e-15


def test_pitch_claim_needs_offset_005():
    """The printed d = 0.5 m does not give 0.278 % (it gives 13.6 %, and a trail of -0.41 m)."""
    printed = geometry(d=0.5)
    worst = max(float(np.max(1.0 - np.cos(kin.pitch_eq7(printed, a, PSI_FINE)))) for a in ALPHAS)
    print(f"max(1 - cos mu), eq. (7), d = 0.5 m: {worst:.5f}")
    assert not 0.00278 <= worst < 0.00279
    assert worst > 0.1
    # d = 0.5 m exceeds the wheel radius and reverses the trail Rf tan(eps) - d / cos(eps)
    assert printed.Rf * math.tan(printed.eps) - printed.d / math.cos(printed.eps) < -0.4
    # "sin mu ... can assume slightly bigger values as d tends to zero" (section 4)
    sizes = [max(float(np.max(np.abs(np.sin(kin.pitch_eq7(geometry(d=d), a, PSI_FINE))))) for a in ALPHAS)
             for d in (0.05, 0.025, 0.0)]
    assert sizes[0] < sizes[1] < sizes[2]


# ===========================================================================
# (b) eq. (7) is exact at zero steer
@pytest.mark.parametrize("params", [PAPER, geometry(R=0.30), geometry(R=0.40, d=0.0)],
                         ids=["paper", "R<Rf", "R>Rf_d0"])
def test_eq7_exact_at_zero_steer(params):
    for a in ALPHAS:
        exact = kin.pitch_exact_paper(params, a, 0.0)
        assert abs(kin.pitch_eq7(params, a, 0.0) - exact) < 1e-12
        assert abs(exact - params.nominal_pitch) < 1e-12


# ===========================================================================
# (e) the exact pitch: machine precision, and the same as an independent construction
def test_exact_pitch_machine_precision():
    for bp in (PAPER.to_benchmark(), geometry(R=0.3).to_benchmark(), BenchmarkParameters.benchmark()):
        a, s = np.meshgrid(np.linspace(-math.pi / 4, math.pi / 4, 21),
                           np.linspace(-math.pi / 2, math.pi / 2, 41))
        residual = kin.front_contact_height(bp, a, kin.pitch(bp, a, s), s)
        assert np.max(np.abs(residual)) < 1e-15
    # scalar in, float out
    assert isinstance(kin.pitch(PAPER.to_benchmark(), 0.1, 0.2), float)


@pytest.mark.parametrize("params", [PAPER, geometry(R=0.30), geometry(d=0.0)], ids=["paper", "R<Rf", "d0"])
def test_exact_pitch_independent_construction(params):
    """bicycle.eom's constraint is the paper's geometry with the two approximations removed.

    And the paper's geometry with both approximations kept gives eq. (7).
    """
    for a in ALPHAS:
        for s in np.linspace(-math.pi / 2, math.pi / 2, 13):
            assert abs(kin.pitch_exact_paper(params, a, s) - pitch_independent(params, a, s, True)) < 1e-12
            assert abs(kin.pitch_eq7(params, a, s) - pitch_independent(params, a, s, False)) < 1e-12


# ===========================================================================
# (c) orders of the eq. (7) error
def fitted_order(params: FrosaliRicciParameters, exponents: range, corrected_lever: bool = False) -> float:
    scales = [2.0 ** -k for k in exponents]
    errors = []
    lever = params.l + params.d / math.cos(params.eps)
    for sc in scales:
        a, s = 0.6 * sc, 1.0 * sc
        paper = kin.pitch_eq7(params, a, s)
        if corrected_lever:
            paper = math.asin(math.sin(paper) * params.l / lever)
        errors.append(abs(paper - kin.pitch_exact_paper(params, a, s)))
    return float(np.polyfit(np.log(scales), np.log(errors), 1)[0])


def test_eq7_error_fourth_order_without_offset():
    order = fitted_order(geometry(d=0.0), range(3, 9))
    print(f"eq. (7) - exact, d = 0: order {order:.4f}")
    assert 3.95 < order < 4.05


def test_eq7_error_second_order_with_offset():
    order = fitted_order(PAPER, range(5, 11))
    print(f"eq. (7) - exact, d = 0.05 m: order {order:.4f}")
    assert 1.95 < order < 2.05
    assert 1.95 < fitted_order(geometry(d=-0.03), range(5, 11)) < 2.05


def test_eq7_lever_explains_second_order():
    """With the lever l replaced by l + d/cos(eps) (front frame pitching), the error is fourth order."""
    order = fitted_order(PAPER, range(3, 9), corrected_lever=True)
    print(f"eq. (7) with lever l + d/cos(eps) - exact, d = 0.05 m: order {order:.4f}")
    assert 3.9 < order < 4.1


def test_pitch_second_order_expansion():
    """Second-order pitch, derived by hand, for equal wheels.

    Exact model: pitching by mu about the rear hub lowers the front contact
    by (l + d/cos eps) mu = w mu (w the wheelbase); at mu = 0 the front
    contact height is, to second order, cos(eps) c (alpha psi + sin(eps) psi^2/2)
    (c the trail), the same in the exact model and in the paper's geometry
    (the E - F approximation errs at fourth order).  So
    mu_exact = c cos(eps) (alpha psi + sin(eps) psi^2/2) / w + O(4), while eq. (7)
    divides by l: mu_eq7 / mu_exact -> w / l.
    """
    p = PAPER
    trail = p.Rf * math.tan(p.eps) - p.d / math.cos(p.eps)
    wheelbase = p.l + p.d / math.cos(p.eps)
    previous = None
    for k in range(4, 10):
        sc = 2.0 ** -k
        a, s = 0.6 * sc, 1.0 * sc
        mu2 = trail * math.cos(p.eps) * (a * s + math.sin(p.eps) * s * s / 2.0) / wheelbase
        exact = kin.pitch_exact_paper(p, a, s)
        rel = abs(exact / mu2 - 1.0)
        assert rel < 3.0 * sc * sc  # relative error O(s^2)
        if previous is not None:
            assert 3.5 < previous / rel < 4.5
        previous = rel
        assert abs(kin.pitch_eq7(p, a, s) / exact - wheelbase / p.l) < 3.0 * sc * sc


def test_zero_caster_pitch_not_zero():
    """Eq. (7) gives mu = 0 for eps = d = 0, R = Rf (used in section 9); the exact pitch is not zero.

    Hand expansion: with eps = d = 0 the hub sits at C and the true contact is
    Rf sqrt(1 - cos^2 psi sin^2 alpha) below it, so at mu = 0 the contact is
    Rf (cos a - sqrt(cos^2 a + sin^2 psi sin^2 a)) ~ -Rf alpha^2 psi^2 / 2 above
    the ground: mu_exact ~ -Rf alpha^2 psi^2 / (2 l), front up.
    """
    p = geometry(d=0.0, eps=0.0)
    for a in ALPHAS:
        assert np.max(np.abs(kin.pitch_eq7(p, a, PSI_GRID[::40]))) < 1e-15
    for k in range(4, 9):
        sc = 2.0 ** -k
        a, s = 0.6 * sc, 1.0 * sc
        expected = -p.Rf * a * a * s * s / (2.0 * p.l)
        assert abs(kin.pitch_exact_paper(p, a, s) / expected - 1.0) < 2.0 * sc * sc
    worst = max(float(np.max(np.abs(kin.pitch_exact_paper(p, a, PSI_GRID[::20])))) for a in ALPHAS)
    print(f"eps = d = 0: eq. (7) gives mu = 0, exact |mu| up to {worst:.4f} rad")
    assert worst > 0.1


# ===========================================================================
# (d) the largest difference over the grid of (a)
def test_eq7_largest_difference_over_grid():
    eq7, exact = pitch_grids()
    diff = eq7 - exact
    k = np.unravel_index(np.argmax(np.abs(diff)), diff.shape)
    a_worst, s_worst = ALPHAS[k[0]], PSI_GRID[k[1]]
    print(f"largest |eq.(7) - exact| = {abs(diff[k]):.6f} rad at alpha = {a_worst:.4f}, psi = {s_worst:.4f}"
          f" (eq. 7: {eq7[k]:.6f}, exact: {exact[k]:.6f})")
    # the worst point is a corner: largest lean, steer at the end of its range, same sign
    assert abs(abs(a_worst) - math.pi / 4) < 1e-15
    assert abs(abs(s_worst) - math.pi / 2) < 1e-15
    assert a_worst * s_worst > 0.0
    # the exact value there, confirmed by the independent construction
    assert abs(exact[k] - pitch_independent(PAPER, a_worst, s_worst, True)) < 1e-12
    assert 0.2 < abs(diff[k]) < 0.3
    assert eq7[k] > 0.0 > exact[k]  # eq. (7): front down; exact: front up
    inner = np.abs(PSI_GRID) <= math.pi / 4 + 1e-12
    print(f"  over |psi| <= pi/4: {np.max(np.abs(diff[:, inner])):.6f} rad;"
          f" exact max(1 - cos mu) = {np.max(1.0 - np.cos(exact)):.6f}")
    # cos(mu) = 1 to 0.278 % holds for eq. (7), not for the exact pitch
    assert np.max(1.0 - np.cos(exact)) > 0.01


# ===========================================================================
# (f) rotation matrices (1), (2), (4), (5)
def test_rotation_matrices_equal_elementary_products():
    assert is_zero(R1_PRINTED - SYM["R1"])  # (1)
    assert is_zero(R2_CORRECTED - SYM["R2"])  # (2), corrected
    assert is_zero(R3_PRINTED - SYM["R3"])  # (4)
    assert is_zero(RT_PRINTED - SYM["Rt"])  # (5)


def test_eq2_printed_typo():
    diff = (R2_PRINTED - SYM["R2"]).applyfunc(sm.expand)
    assert [(i, j) for i in range(3) for j in range(3) if diff[i, j] != 0] == [(1, 2)]
    assert sm.expand(diff[1, 2] - (-s_(mu) * c_(al) + s_(al))) == 0
    # the printed (2) is not orthogonal: its second row is not a unit vector
    val = {th: 0.3, al: 0.4, mu: 0.2}
    m = np.array(R2_PRINTED.subs(val).evalf(), dtype=float)
    assert abs(np.linalg.norm(m[1]) - 1.0) > 1e-3


@pytest.mark.parametrize("name", ["R1", "R2_CORRECTED", "R3", "RT"])
def test_rotation_matrices_orthonormal(name):
    m = {"R1": R1_PRINTED, "R2_CORRECTED": R2_CORRECTED, "R3": R3_PRINTED, "RT": RT_PRINTED}[name]
    assert all(is_trig_zero(e) for e in (m * m.T - sm.eye(3)))
    assert is_trig_zero(m.det() - 1)
    assert not is_trig_zero(m[0, 0] - 1)  # the check can fail


def test_kinematics_matrices_match_symbolic():
    rng = np.random.default_rng(RNG_SEED)
    f1 = sm.lambdify((th, al), SYM["R1"])
    f2 = sm.lambdify((th, al, mu), SYM["R2"])
    f3 = sm.lambdify((th, al, ps, ep), SYM["R3"])
    f3p = sm.lambdify((th, al, ps, ep, mu), SYM["R3p"])
    ft = sm.lambdify((tht, alt, mut), SYM["Rt"])
    for _ in range(20):
        t, a, m, s, e = rng.uniform(-1.4, 1.4, 5)
        assert np.allclose(kin.rear_wheel_rotation(t, a), f1(t, a), atol=1e-15)
        assert np.allclose(kin.rear_frame_rotation(t, a, m), f2(t, a, m), atol=1e-15)
        assert np.allclose(kin.front_frame_rotation(t, a, s, e), f3(t, a, s, e), atol=1e-15)
        assert np.allclose(kin.front_frame_rotation(t, a, s, e, m), f3p(t, a, s, e, m), atol=1e-15)
        assert np.allclose(kin.auxiliary_rotation(t, a, m), ft(t, a, m), atol=1e-15)
        assert np.allclose(kin.front_frame_rotation(t, a, s, e, m), r3_ind(t, a, s, e, m), atol=1e-15)
    # vectorised
    t = rng.uniform(-1, 1, (4, 1))
    s = rng.uniform(-1, 1, 5)
    batch = kin.front_frame_rotation(t, 0.2, s, 0.3)
    assert batch.shape == (4, 5, 3, 3)
    assert np.allclose(batch[2, 3], f3(t[2, 0], 0.2, s[3], 0.3), atol=1e-15)
    assert np.allclose(kin.rotation_x(0.3) @ kin.rotation_x(-0.3), np.eye(3), atol=1e-15)
    assert np.allclose(kin.rotation_y(0.3), alias(1, 0.3), atol=1e-15)
    assert np.allclose(kin.rotation_z(0.3), alias(2, 0.3), atol=1e-15)


def test_caster_sign():
    """Section 2.2 calls eps negative; with R_y(-eps) in (4) the paper's eps = +0.1 pi tilts the axis back."""
    k3 = kin.front_frame_rotation(0.0, 0.0, 0.0, PAPER.eps)[2]
    assert k3[0] < 0.0 < k3[2]  # the top of the steering axis is behind its foot
    assert PAPER.Rf * math.tan(PAPER.eps) - PAPER.d / math.cos(PAPER.eps) > 0.0  # positive trail


# ===========================================================================
# (h) points and vectors of sections 3.1-3.3
def test_eq3_rear_frame_points():
    rng = np.random.default_rng(RNG_SEED + 1)
    for _ in range(10):
        t, a, m = rng.uniform(-1.2, 1.2, 3)
        length = rng.uniform(0.0, 1.0)
        printed = length * np.array([
            math.cos(m) * math.cos(t) + math.sin(m) * math.sin(a) * math.sin(t),
            math.cos(m) * math.sin(t) - math.sin(m) * math.sin(a) * math.cos(t),
            -math.sin(m) * math.cos(a)])
        assert np.allclose(printed, length * (alias(1, m) @ r1_ind(t, a))[0], atol=1e-15)


def torus_lowest_point(centre: np.ndarray, axle: np.ndarray, big: float, small: float) -> np.ndarray:
    """Lowest point of a torus (centre, axle, radius to the tube centre, tube radius), numerically."""
    e1 = np.cross(axle, E3[0] if abs(axle[0]) < 0.9 else E3[1])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axle, e1)

    def point(v: np.ndarray) -> np.ndarray:
        phi, chi_ = v
        rho = math.cos(phi) * e1 + math.sin(phi) * e2
        return centre + big * rho + small * (math.cos(chi_) * rho + math.sin(chi_) * axle)

    starts = [(f, g) for f in np.linspace(0, 2 * math.pi, 24, endpoint=False) for g in (-1.0, 0.0, 1.0)]
    best = min(starts, key=lambda v: point(np.array(v))[2])
    res = minimize(lambda v: point(v)[2], np.array(best), method="BFGS", options={"gtol": 1e-13})
    return point(res.x)


def test_rear_hub_B_minus_A():
    """(B - A)_S = (R + r cos a) k_S - r sin a j_S and (B - A)_Sigma, toroidal tyre of crown radius r."""
    rng = np.random.default_rng(RNG_SEED + 2)
    big, small = 0.33, 0.02
    for _ in range(8):
        t, a = rng.uniform(-1.2, 1.2, 2)
        r1 = r1_ind(t, a)
        hub = np.array([0.4, -0.2, 0.0]) + rng.uniform(-1, 1, 3)
        contact = torus_lowest_point(hub, r1[1], big, small)
        local = (big + small * math.cos(a)) * r1[2] - small * math.sin(a) * r1[1]
        sigma = np.array([-big * math.sin(a) * math.sin(t), big * math.sin(a) * math.cos(t),
                          big * math.cos(a) + small])
        assert np.allclose(hub - contact, local, atol=1e-7)
        assert np.allclose(local, sigma, atol=1e-15)


def e_minus_f_printed(rf: float, r: float, e: float, t: float, a: float, s: float) -> np.ndarray:
    se, ce, ss, cs, sa, ca, st, ct = (math.sin(e), math.cos(e), math.sin(s), math.cos(s),
                                      math.sin(a), math.cos(a), math.sin(t), math.cos(t))
    return np.array([
        rf * (ce * se * cs * ct - se * se * cs * sa * st - se * ss * ca * st - ce * se * ct
              - ce * ce * sa * st),
        rf * (ce * se * cs * st + se * se * cs * sa * ct + se * ss * ca * ct - ce * se * st
              + ce * ce * sa * ct),
        rf * (se * se * cs * ca - se * ss * sa + ce * ce * ca) + r])


def test_front_E_minus_F():
    """(E - F)_Sigma as printed = Rf (sin eps i3 + cos eps k3) + r k, the paper's approximation.

    The true lowest point of the front wheel is Rf (-sin a~ sin t~, sin a~ cos t~, cos a~)
    below the hub (auxiliary angles of (5), front frame pitched or not); the
    printed vector agrees with it only at zero steer.
    """
    rng = np.random.default_rng(RNG_SEED + 3)
    rf, e = PAPER.Rf, PAPER.eps
    gaps = []
    for k in range(12):
        t, a = rng.uniform(-1.0, 1.0, 2)
        s = 0.0 if k < 3 else rng.uniform(-1.2, 1.2)
        i3, _, k3 = r3_ind(t, a, s, e)
        printed = e_minus_f_printed(rf, 0.0, e, t, a, s)
        assert np.allclose(printed, rf * (math.sin(e) * i3 + math.cos(e) * k3), atol=1e-15)
        assert np.allclose(e_minus_f_printed(rf, 0.02, e, t, a, s) - printed, 0.02 * Z, atol=1e-15)
        for tilt in (0.0, rng.uniform(-0.1, 0.1)):
            hub = rng.uniform(-1, 1, 3)
            axle = r3_ind(t, a, s, e, tilt)[1]
            true = hub - lowest_point_of_disc(hub, axle, rf)
            tt, at, _ = kin.auxiliary_angles(t, a, s, e, tilt)
            exact = rf * np.array([-math.sin(at) * math.sin(tt), math.sin(at) * math.cos(tt), math.cos(at)])
            assert np.allclose(true, exact, atol=1e-10)
            if tilt == 0.0:
                gap = float(np.linalg.norm(exact - printed))
                if s == 0.0:
                    assert gap < 1e-15
                else:
                    gaps.append(gap)
    assert min(gaps) > 1e-4


def test_front_E_minus_F_is_mu_tilde_fixed_at_minus_eps():
    """The paper's E - F is the exact one with the auxiliary pitch mu~ frozen at its nominal value -eps."""
    rng = np.random.default_rng(RNG_SEED + 4)
    for _ in range(10):
        t, a, s = rng.uniform(-1.0, 1.0, 3)
        i3, _, k3 = kin.front_frame_rotation(t, a, s, PAPER.eps)
        _, _, mt = kin.auxiliary_angles(t, a, s, PAPER.eps)
        tt, at, _ = kin.auxiliary_angles(t, a, s, PAPER.eps)
        lowest = [-math.sin(at) * math.sin(tt), math.sin(at) * math.cos(tt), math.cos(at)]
        assert np.allclose(-math.sin(mt) * i3 + math.cos(mt) * k3, lowest, atol=1e-14)
        assert np.allclose(-math.sin(-PAPER.eps) * i3 + math.cos(-PAPER.eps) * k3,
                           e_minus_f_printed(1.0, 0.0, PAPER.eps, t, a, s), atol=1e-15)
    assert abs(kin.auxiliary_angles(0.3, 0.0, 0.0, PAPER.eps)[2] + PAPER.eps) < 1e-15


def d_minus_e_reconstructed(d: float, e: float, t: float, a: float, s: float) -> np.ndarray:
    se, ce, ss, cs, sa, ca, st, ct = (math.sin(e), math.cos(e), math.sin(s), math.cos(s),
                                      math.sin(a), math.cos(a), math.sin(t), math.cos(t))
    return d * np.array([se * cs * sa * st - ce * cs * ct + ss * ca * st,
                         -se * cs * sa * ct - ce * cs * st - ss * ca * ct,
                         ss * sa - se * cs * ca])


def d_minus_e_printed_j(d: float, e: float, t: float, a: float, s: float) -> float:
    """The OCR'd j component.

    d(-sin psi sin a cos psi sin a cos t - cos psi sin psi sin t - sin psi cos a cos t).
    """
    del e
    ss, cs, sa, ca, st, ct = math.sin(s), math.cos(s), math.sin(a), math.cos(a), math.sin(t), math.cos(t)
    return d * (-ss * sa * cs * sa * ct - cs * ss * st - ss * ca * ct)


def test_front_D_minus_E():
    """(D - E)_Sigma = -d i3: i and k components as printed, j reconstructed (the OCR garbles it)."""
    rng = np.random.default_rng(RNG_SEED + 5)
    d, e = PAPER.d, PAPER.eps
    for _ in range(10):
        t, a, s = rng.uniform(-1.2, 1.2, 3)
        pts = paper_points(PAPER, 0.0, 0.0, t, a, s, 0.01, exact=False)
        rec = d_minus_e_reconstructed(d, e, t, a, s)
        assert np.allclose(pts["D"] - pts["E"], rec, atol=1e-15)
        # D - E is perpendicular to the steering axis and has length d
        k3 = r3_ind(t, a, s, e)[2]
        assert abs(rec @ k3) < 1e-15
        assert abs(np.linalg.norm(rec) - d) < 1e-15
        assert abs(d_minus_e_printed_j(d, e, t, a, s) - rec[1]) > 1e-6


def test_front_C_minus_D():
    """(C - D)_Sigma = b k3 with b = d tan(eps), both printed forms."""
    rng = np.random.default_rng(RNG_SEED + 6)
    d, e = PAPER.d, PAPER.eps
    b = d * math.tan(e)
    se, ce, te = math.sin(e), math.cos(e), math.tan(e)
    for _ in range(10):
        t, a, s = rng.uniform(-1.2, 1.2, 3)
        sa, ca, st, ct = math.sin(a), math.cos(a), math.sin(t), math.cos(t)
        pts = paper_points(PAPER, 0.0, 0.0, t, a, s, 0.02, exact=False)
        first = b * np.array([-se * ct - ce * sa * st, -se * st + ce * sa * ct, ce * ca])
        second = d * np.array([-te * se * ct - se * sa * st, -te * se * st + se * sa * ct, se * ca])
        assert np.allclose(pts["C"] - pts["D"], first, atol=1e-15)
        assert np.allclose(first, second, atol=1e-15)
    # b = d tan(eps) is what puts C at the height of the front hub in the nominal configuration
    pts = paper_points(PAPER, 0.0, 0.0, 0.0, 0.0, 0.0, PAPER.nominal_pitch, exact=False)
    assert abs(pts["C"][2] - pts["E"][2]) < 1e-15


def test_trail_and_wheelbase():
    """Trail lambda = Rf tan(eps) - d/cos(eps) (section 2.2); wheelbase l cos(mu0) + d/cos(eps), not l."""
    for p in (PAPER, geometry(R=0.3, d=0.03), geometry(d=-0.02, eps=0.3)):
        ce, se = math.cos(p.eps), math.sin(p.eps)
        # independent: hub at height Rf, steering axis through the ground point P, tilted back by
        # eps, the hub ahead of the axis by the perpendicular distance d.
        forward_normal = np.array([ce, 0.0, se])

        def offset(trail: float, p: FrosaliRicciParameters = p, n: np.ndarray = forward_normal) -> float:
            hub = np.array([0.0, 0.0, p.Rf])
            foot = np.array([trail, 0.0, 0.0])
            return (hub - foot) @ n - p.d

        trail = brentq(offset, -2.0, 2.0, xtol=1e-15)
        assert abs(trail - (p.Rf * math.tan(p.eps) - p.d / ce)) < 1e-14
        assert abs(p.trail - trail) < 1e-14
        z, w = kin.front_contact_eq8_9(p, 0.0, 0.0, 0.0, 0.0, 0.0, p.nominal_pitch)
        assert abs(z - (p.l * math.cos(p.nominal_pitch) + p.d / ce)) < 1e-15
        assert abs(w) < 1e-15
        bp = p.to_benchmark()
        assert abs(kin.front_contact(bp, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[0] - bp.w) < 1e-15


# ===========================================================================
# eq. (6), (7), (8)-(9)
def eq6_sides(p: FrosaliRicciParameters, r: float, z: float, w: float, t: float, a: float, s: float,
              m: float, corrected: bool) -> tuple[np.ndarray, np.ndarray]:
    rf, d, big, ll = p.Rf, p.d, p.R, p.l
    e = p.eps
    se, ce, te = math.sin(e), math.cos(e), math.tan(e)
    ss, cs, sa, ca, st, ct = math.sin(s), math.cos(s), math.sin(a), math.cos(a), math.sin(t), math.cos(t)
    sm_, cm_ = math.sin(m), math.cos(m)
    sign_rf_y = 1.0 if corrected else -1.0  # printed: - s_e^2 c_psi s_a c_t in the second row
    front_rf = rf * np.array([
        ce * se * cs * ct - se * se * cs * sa * st - se * ss * ca * st - ce * se * ct - ce * ce * sa * st,
        ce * se * cs * st + sign_rf_y * se * se * cs * sa * ct + se * ss * ca * ct - ce * se * st
        + ce * ce * sa * ct,
        se * se * cs * ca - se * ss * sa + ce * ce * ca + r / rf])
    d_e = np.array([se * cs * sa * st - ce * cs * ct + ss * ca * st,
                    -se * cs * sa * ct - ce * cs * st - ss * ca * ct,
                    (ss * sa - se * cs * ca) if corrected else 0.0])  # printed: two rows only
    c_d = np.array([-te * se * ct - se * sa * st, -te * se * st + se * sa * ct,
                    se * ca if corrected else ss * sa - se * cs * ca])  # printed: D - E's k row here
    lhs = np.array([z, w, 0.0]) + front_rf + d * d_e + d * c_d
    sign_l_z = -1.0 if corrected else 1.0  # printed: + cos(a) sin(mu)
    rhs = (np.array([0.0, 0.0, 0.0]) + big * np.array([-sa * st, sa * ct, ca + r / big])
           + ll * np.array([cm_ * ct + sa * sm_ * st, cm_ * st - sa * sm_ * ct, sign_l_z * ca * sm_]))
    return lhs, rhs


def test_eq6_components():
    """Eq. (6): each side against the vector sums (F-O)+(E-F)+(D-E)+(C-D) and (A-O)+(B-A)+(C-B)."""
    rng = np.random.default_rng(RNG_SEED + 7)
    r = 0.015
    for _ in range(10):
        z, w = rng.uniform(-1, 1, 2)
        t, a, s = rng.uniform(-1.2, 1.2, 3)
        m = rng.uniform(-0.3, 0.3)
        i3, _, k3 = r3_ind(t, a, s, PAPER.eps)
        front = (np.array([z, w, 0.0]) + PAPER.Rf * (math.sin(PAPER.eps) * i3 + math.cos(PAPER.eps) * k3)
                 + r * Z - PAPER.d * i3 + PAPER.d * math.tan(PAPER.eps) * k3)
        r1 = r1_ind(t, a)
        rear = PAPER.R * r1[2] + r * Z + PAPER.l * (alias(1, m) @ r1)[0]
        lhs, rhs = eq6_sides(PAPER, r, z, w, t, a, s, m, corrected=True)
        assert np.allclose(lhs, front, atol=1e-15)
        assert np.allclose(rhs, rear, atol=1e-15)
        lhs_p, rhs_p = eq6_sides(PAPER, r, z, w, t, a, s, m, corrected=False)
        assert abs(lhs_p[0] - front[0]) < 1e-15  # first row as printed is right
        assert abs(lhs_p[1] - front[1]) > 1e-6  # sign of sin^2(eps) cos(psi) sin(a) cos(t)
        assert abs(lhs_p[2] - front[2]) > 1e-6  # d k-terms misplaced, d sin(eps) cos(a) missing
        assert np.allclose(rhs_p[:2], rear[:2], atol=1e-15)
        assert abs(rhs_p[2] - rear[2]) > 1e-6  # sign of l cos(a) sin(mu)


def test_eq7_follows_from_corrected_eq6():
    rf, rr, ll, d, r = sm.symbols("R_f R l d r", real=True)
    sin_mu = sm.Symbol("sin_mu", real=True)
    front_k = (rf * (s_(ep) ** 2 * c_(ps) * c_(al) - s_(ep) * s_(ps) * s_(al) + c_(ep) ** 2 * c_(al)) + r
               + d * (s_(ps) * s_(al) - s_(ep) * c_(ps) * c_(al)) + d * s_(ep) * c_(al))
    rear_k = rr * c_(al) + r - ll * c_(al) * sin_mu
    solved = sm.solve(sm.Eq(front_k, rear_k), sin_mu)[0]
    eq7 = (rf / ll * (s_(ep) * s_(ps) * sm.tan(al) - s_(ep) ** 2 * c_(ps) - c_(ep) ** 2)
           + d / ll * (s_(ep) * c_(ps) - s_(ps) * sm.tan(al) - s_(ep)) + rr / ll)
    assert sm.simplify(solved - eq7) == 0
    # the third row of (6) as printed gives something else
    printed_front_k = (rf * (s_(ep) ** 2 * c_(ps) * c_(al) - s_(ep) * s_(ps) * s_(al)
                             + c_(ep) ** 2 * c_(al)) + r
                       + d * (s_(ps) * s_(al) - s_(ep) * c_(ps) * c_(al)))
    printed_rear_k = rr * c_(al) + r + ll * c_(al) * sin_mu
    printed = sm.solve(sm.Eq(printed_front_k, printed_rear_k), sin_mu)[0]
    val = {rf: 0.35, rr: 0.35, ll: 1.02, d: 0.05, ep: 0.1 * math.pi, al: 0.3, ps: 0.5}
    assert abs(float((printed - eq7).subs(val))) > 1e-3
    # and the kinematics function is the printed (7)
    f = sm.lambdify((al, ps), sm.asin(eq7.subs({rf: 0.35, rr: 0.3, ll: 1.02, d: 0.05, ep: 0.1 * math.pi})))
    p = geometry(R=0.3)
    for a, s in [(0.3, 0.5), (-0.7, 1.2), (0.0, -1.5)]:
        assert abs(kin.pitch_eq7(p, a, s) - f(a, s)) < 1e-15


def test_eq8_9_vector_sum():
    """Eqs. (8)-(9) are the i and j components of C - (C-D) - (D-E) - (E-F)."""
    rng = np.random.default_rng(RNG_SEED + 8)
    for p in (PAPER, geometry(R=0.3, d=0.08)):
        for _ in range(10):
            x, y = rng.uniform(-2, 2, 2)
            t, a, s = rng.uniform(-1.4, 1.4, 3)
            m = rng.uniform(-0.2, 0.2)
            f = paper_points(p, x, y, t, a, s, m, exact=False)["F"]
            assert np.allclose(kin.front_contact_eq8_9(p, x, y, t, a, s, m), f[:2], atol=1e-15)
    a, s = np.meshgrid(ALPHAS, PSI_GRID[::100])
    z, w = kin.front_contact_eq8_9(PAPER, 0.0, 0.0, 0.3, a, s, kin.pitch_eq7(PAPER, a, s))
    assert z.shape == w.shape == a.shape


def test_front_contact_exact_vs_eq8_9():
    """Exact front contact = eqs. (8)-(9) at zero steer; elsewhere they differ (quantified)."""
    rng = np.random.default_rng(RNG_SEED + 9)
    for p in (PAPER, geometry(R=0.3)):
        bp = p.to_benchmark()
        for _ in range(10):
            x, y = rng.uniform(-2, 2, 2)
            t, a = rng.uniform(-1.4, 1.4, 2)
            exact = kin.front_contact(bp, x, y, t, a, kin.pitch(bp, a, 0.0), 0.0)
            paper = kin.front_contact_eq8_9(p, x, y, t, a, 0.0, kin.pitch_eq7(p, a, 0.0))
            assert np.allclose(exact, paper, atol=2e-15)
            # the exact contact is the independent construction (front frame pitched, true lowest point)
            s, m = rng.uniform(-1.4, 1.4), rng.uniform(-0.1, 0.1)
            ind = paper_points(p, x, y, t, a, s, m + p.nominal_pitch, exact=True)["F"]
            assert np.allclose(kin.front_contact(bp, x, y, t, a, m, s), ind[:2], atol=1e-14)
            assert abs(kin.front_contact_height(bp, a, m, s) - ind[2]) < 1e-14
    eq7, exact = pitch_grids()
    a, s = np.meshgrid(ALPHAS, PSI_GRID, indexing="ij")
    z, w = kin.front_contact_eq8_9(PAPER, 0.0, 0.0, 0.0, a, s, eq7)
    xf, yf = kin.front_contact(PAPER.to_benchmark(), 0.0, 0.0, 0.0, a, exact - PAPER.nominal_pitch, s)
    gap = np.hypot(z - xf, w - yf)
    inner = np.abs(PSI_GRID) <= math.pi / 4 + 1e-12
    small = np.abs(PSI_GRID) <= 0.1 + 1e-12
    print(f"front contact, eqs. (8)-(9) with eq. (7) vs exact, theta = 0: max {np.max(gap):.4f} m;"
          f" |psi| <= pi/4: {np.max(gap[:, inner]):.4f} m; |psi| <= 0.1, |alpha| <= pi/8:"
          f" {np.max(gap[1:4][:, small]):.5f} m")
    assert np.max(gap[:, PSI_GRID == 0.0]) < 1e-14
    assert np.max(gap) > 0.1


# ===========================================================================
# the nine relations between (4) and (5)
def sin_theta_t_printed(t: float, a: float, s: float, e: float, corrected: bool) -> float:
    num = math.cos(s) * math.cos(a) * math.sin(t) + math.sin(s) * (math.cos(e) * math.cos(t)
                                                                   - math.sin(e) * math.sin(a) * math.sin(t))
    last = math.cos(a) if corrected else math.cos(t)  # printed: ... sin(alpha) cos(theta)
    den = math.sqrt(1 - math.sin(e) ** 2 * math.sin(s) ** 2 * math.cos(a) ** 2
                    - math.cos(s) ** 2 * math.sin(a) ** 2
                    - 2 * math.sin(e) * math.sin(s) * math.cos(s) * math.sin(a) * last)
    return num / den


def cos_theta_t_printed(t: float, a: float, s: float, e: float) -> float:
    num = math.cos(s) * math.cos(a) * math.cos(t) - math.sin(s) * (math.cos(e) * math.sin(t)
                                                                   + math.sin(e) * math.sin(a) * math.cos(t))
    den = math.sqrt(1 - math.sin(e) ** 2 * math.sin(s) ** 2 * math.cos(a) ** 2
                    - math.cos(s) ** 2 * math.sin(a) ** 2
                    - 2 * math.sin(e) * math.sin(s) * math.cos(s) * math.sin(a) * math.cos(a))
    return num / den


def test_nine_relations():
    """R3 = R~ (all nine director cosines) for the auxiliary angles; sin a~ as printed."""
    rng = np.random.default_rng(RNG_SEED + 10)
    for _ in range(20):
        t, a, s = rng.uniform(-1.4, 1.4, 3)
        e = rng.uniform(-0.6, 0.6)
        tilt = rng.choice([0.0, rng.uniform(-0.2, 0.2)])
        tt, at, mt = kin.auxiliary_angles(t, a, s, e, tilt)
        assert np.allclose(kin.auxiliary_rotation(tt, at, mt), r3_ind(t, a, s, e, tilt), atol=1e-14)
        if tilt == 0.0:
            printed = math.sin(e) * math.sin(s) * math.cos(a) + math.cos(s) * math.sin(a)
            assert abs(math.sin(at) - printed) < 1e-15
    # front wheel heading: its axle's horizontal projection is perpendicular to (cos t~, sin t~)
    j3 = r3_ind(0.4, 0.3, 0.7, 0.3)[1]
    tt = kin.auxiliary_angles(0.4, 0.3, 0.7, 0.3)[0]
    assert abs(j3[0] * math.cos(tt) + j3[1] * math.sin(tt)) < 1e-15


def test_sin_cos_theta_tilde():
    rng = np.random.default_rng(RNG_SEED + 11)
    worst_printed = 0.0
    for _ in range(20):
        t, a, s = rng.uniform(-1.2, 1.2, 3)
        e = PAPER.eps
        tt, _, _ = kin.auxiliary_angles(t, a, s, e)
        assert abs(sin_theta_t_printed(t, a, s, e, corrected=True) - math.sin(tt)) < 1e-14
        assert abs(cos_theta_t_printed(t, a, s, e) - math.cos(tt)) < 1e-14
        printed = sin_theta_t_printed(t, a, s, e, corrected=False)
        worst_printed = max(worst_printed, abs(printed - math.sin(tt)))
    assert worst_printed > 1e-3


# ===========================================================================
# (h) the Whipple model's points (body_points: what the run's page draws)
@pytest.mark.parametrize("name", ["benchmark", "Browser"])
def test_body_points_are_the_models_points(name):
    """body_points equals the generated mass centres and front contact, and Meijaard's nominal points."""
    from bicycle.eom import Whipple

    bp = BenchmarkParameters.benchmark() if name == "benchmark" else BenchmarkParameters.from_bicycleparameters(name)
    model = Whipple(bp, backend="python")
    rng = np.random.default_rng(RNG_SEED)
    x, y, yaw = rng.uniform(-5, 5, 40), rng.uniform(-5, 5, 40), rng.uniform(-math.pi, math.pi, 40)
    roll, steer = rng.uniform(-1.0, 1.0, 40), rng.uniform(-1.3, 1.3, 40)
    pitch = np.array([model.pitch(float(a), float(s)) for a, s in zip(roll, steer)])
    b = kin.body_points(bp, x, y, yaw, roll, pitch, steer)
    for k in range(40):
        q = (float(yaw[k]), float(roll[k]), float(pitch[k]), float(steer[k]))
        centres = np.array(model.mass_centres(*q)).reshape(4, 3) + [x[k], y[k], 0.0]
        drawn = [b.rear_hub[k], b.rear_frame_centre[k], b.front_frame_centre[k], b.front_hub[k]]
        assert np.allclose(drawn, centres, rtol=0, atol=1e-14)
        assert np.allclose(b.front_contact[k, :2], np.array(model.front_contact(*q)) + [x[k], y[k]],
                           rtol=0, atol=1e-14)
        assert abs(b.front_contact[k, 2]) < 1e-13, "the front contact is on the ground"
        one = kin.body_points(bp, x[k], y[k], *q)  # scalars give the same points
        assert np.array_equal(one.front_hub, b.front_hub[k])
    # the steer axis passes through its base, at the fork offset from the front hub, in the wheel's plane
    offset = bp.rF * math.sin(bp.lam) - bp.c * math.cos(bp.lam)  # trail c = (rF sin lam - offset) / cos lam
    rel = b.front_hub - b.steer_axis_base
    along = np.sum(rel * b.steer_axis, axis=-1)
    assert np.allclose(np.linalg.norm(rel - along[:, None] * b.steer_axis, axis=-1), abs(offset), atol=1e-14)
    assert np.allclose(np.linalg.norm(b.rear_hub - b.rear_contact, axis=-1), bp.rR, atol=1e-15)
    # nominal: Meijaard's Table 1 points, X forward, Z up
    n = kin.body_points(bp, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert np.allclose(n.rear_hub, [0, 0, bp.rR], atol=1e-15)
    assert np.allclose(n.front_hub, [bp.w, 0, bp.rF], atol=1e-15)
    assert np.allclose(n.front_contact, [bp.w, 0, 0], atol=1e-15)
    assert np.allclose(n.steer_axis_base, [bp.w + bp.c, 0, 0], atol=1e-15)
    assert np.allclose(n.steer_axis, [-math.sin(bp.lam), 0, math.cos(bp.lam)], atol=1e-15)
    assert np.allclose(n.rear_frame_centre, [bp.xB, 0, -bp.zB], atol=1e-15)
    assert np.allclose(n.front_frame_centre, [bp.xH, 0, -bp.zH], atol=1e-15)
