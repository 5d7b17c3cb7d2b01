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

import dataclasses
import math
from functools import cache

import numpy as np
import pytest
import sympy as sm
from scipy.optimize import brentq, minimize, minimize_scalar
from scipy.spatial.transform import Rotation
from sympy.physics.vector import ReferenceFrame

from bicycle import kinematics as kin
from bicycle.eom import Whipple
from bicycle.parameters import BenchmarkParameters, FrosaliRicciParameters

# ---------------------------------------------------------------------------
# The paper's geometry (section 4): R = Rf = 0.35 m, l = 1.02 m, eps = 0.1 pi,
# d = 0.05 m (printed 0.5 m; see test_pitch_claim_needs_offset_005).  Masses and
# inertias do not enter the kinematics.
PAPER = dataclasses.replace(FrosaliRicciParameters.paper_example(),
                            R=0.35, Rf=0.35, l=1.02, d=0.05, eps=0.1 * math.pi)
ALPHAS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0]) * math.pi / 8.0  # [-pi/4, pi/4], step pi/8
PSI_FINE = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 20001)  # includes both ends
PSI_GRID = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 2001)  # includes both ends and 0
E3 = np.eye(3)
Z = E3[2]
RNG_SEED = 20240607


def geometry(**changes: float) -> FrosaliRicciParameters:
    return dataclasses.replace(PAPER, **changes)


# ---------------------------------------------------------------------------
# Independent numeric construction (scipy rotations, no bicycle code).
def alias(axis: int, angle: float) -> np.ndarray:
    """Alias matrix of a rotation by ``angle`` about inertial axis ``axis``."""
    return Rotation.from_rotvec(angle * E3[axis]).as_matrix().T


def r1_ind(th: float, a: float) -> np.ndarray:
    return alias(0, -a) @ alias(2, th)


def r3_ind(th: float, a: float, psi: float, eps: float, tilt: float = 0.0) -> np.ndarray:
    return alias(2, psi) @ alias(1, -eps) @ alias(1, tilt) @ r1_ind(th, a)


def lowest_point_of_disc(centre: np.ndarray, axle: np.ndarray, radius: float) -> np.ndarray:
    """Lowest point of a circle (centre, axle normal, radius), by numerical minimisation."""
    e1 = np.cross(axle, E3[0] if abs(axle[0]) < 0.9 else E3[1])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axle, e1)

    def point(phi: float) -> np.ndarray:
        return centre + radius * (math.cos(phi) * e1 + math.sin(phi) * e2)

    phis = np.linspace(0.0, 2.0 * math.pi, 721)
    k = int(np.argmin([point(f)[2] for f in phis]))
    res = minimize_scalar(lambda f: point(f)[2], bounds=(phis[k] - 0.01, phis[k] + 0.01),
                          method="bounded", options={"xatol": 1e-12})
    return point(res.x)


def paper_points(p: FrosaliRicciParameters, x: float, y: float, th: float, a: float, psi: float,
                 mu: float, exact: bool) -> dict[str, np.ndarray]:
    """Points of the paper's Figures 1-2; ``exact`` pitches the front frame and takes the true contact.

    mu is the paper's pitch (from the horizontal).  Paper: front frame (4)
    without pitch and E - F = Rf (sin eps i3 + cos eps k3).  Exact: the front
    frame pitched with the rear frame (by mu - mu0) and F the lowest point of
    the front wheel (analytic projection of -Z onto the wheel plane).
    """
    r1 = r1_ind(th, a)
    pa = np.array([x, y, 0.0])
    pb = pa + p.R * r1[2]
    pc = pb + p.l * (alias(1, mu) @ r1)[0]
    i3, j3, k3 = r3_ind(th, a, psi, p.eps, mu - p.nominal_pitch if exact else 0.0)
    pd = pc - p.d * math.tan(p.eps) * k3
    pe = pd + p.d * i3
    if exact:
        u = Z - (Z @ j3) * j3
        u /= np.linalg.norm(u)
    else:
        u = math.sin(p.eps) * i3 + math.cos(p.eps) * k3
    return {"A": pa, "B": pb, "C": pc, "D": pd, "E": pe, "F": pe - p.Rf * u}


def pitch_independent(p: FrosaliRicciParameters, a: float, psi: float, exact: bool) -> float:
    """The paper's mu that puts F on the ground, by bracketing and Brent's method."""

    def height(mu: float) -> float:
        return paper_points(p, 0.0, 0.0, 0.0, a, psi, mu, exact)["F"][2]

    grid = p.nominal_pitch + np.linspace(-1.0, 1.0, 41)
    values = [height(m) for m in grid]
    for k in range(len(grid) - 1):
        if values[k] * values[k + 1] <= 0.0:
            return brentq(height, grid[k], grid[k + 1], xtol=1e-17, rtol=1e-15)
    msg = "no root"
    raise AssertionError(msg)


@cache
def pitch_grids() -> tuple[np.ndarray, np.ndarray]:
    """Eq. (7) and the exact pitch (both the paper's mu) over ALPHAS x PSI_GRID."""
    a, s = np.meshgrid(ALPHAS, PSI_GRID, indexing="ij")
    return kin.pitch_eq7(PAPER, a, s), kin.pitch_exact_paper(PAPER, a, s)


# ---------------------------------------------------------------------------
# Symbolic frames (sympy.physics.vector), the independent derivation of (1)-(5).
th, al, mu, ps, ep = sm.symbols("theta alpha mu psi epsilon", real=True)
tht, alt, mut = sm.symbols("theta_t alpha_t mu_t", real=True)
chi, chia = sm.symbols("chi chi_a", real=True)
s_, c_ = sm.sin, sm.cos


def sym_frames() -> dict[str, sm.Matrix]:
    n = ReferenceFrame("N")
    yawed = n.orientnew("A", "Axis", [th, n.z])
    rolled = yawed.orientnew("L", "Axis", [-al, yawed.x])
    rear = rolled.orientnew("B", "Axis", [mu, rolled.y])
    steer_axis = rolled.orientnew("S", "Axis", [-ep, rolled.y])
    front = steer_axis.orientnew("H", "Axis", [ps, steer_axis.z])
    steer_axis_p = rear.orientnew("Sp", "Axis", [-ep, rear.y])
    front_p = steer_axis_p.orientnew("Hp", "Axis", [ps, steer_axis_p.z])
    rear_wheel = rolled.orientnew("W1", "Axis", [chi, rolled.y])
    front_wheel = front.orientnew("W4", "Axis", [chia, front.y])
    a_yawed = n.orientnew("At", "Axis", [tht, n.z])
    a_rolled = a_yawed.orientnew("Lt", "Axis", [-alt, a_yawed.x])
    a_pitched = a_rolled.orientnew("Bt", "Axis", [mut, a_rolled.y])
    return {"R1": rolled.dcm(n), "R2": rear.dcm(n), "R3": front.dcm(n), "R3p": front_p.dcm(n),
            "W1": rear_wheel.dcm(n), "W4": front_wheel.dcm(n), "Rt": a_pitched.dcm(n)}


SYM = sym_frames()

R1_PRINTED = sm.Matrix([
    [c_(th), s_(th), 0],
    [-c_(al) * s_(th), c_(al) * c_(th), -s_(al)],
    [-s_(al) * s_(th), s_(al) * c_(th), c_(al)]])
R2_PRINTED = sm.Matrix([
    [c_(mu) * c_(th) + s_(mu) * s_(al) * s_(th), c_(mu) * s_(th) - s_(mu) * s_(al) * c_(th),
     -s_(mu) * c_(al)],
    [-c_(al) * s_(th), c_(al) * c_(th), -s_(mu) * c_(al)],
    [s_(mu) * c_(th) - c_(mu) * s_(al) * s_(th), s_(mu) * s_(th) + c_(mu) * s_(al) * c_(th),
     c_(mu) * c_(al)]])
R2_CORRECTED = R2_PRINTED.copy()
R2_CORRECTED[1, 2] = -s_(al)
R3_PRINTED = sm.Matrix([
    [c_(ps) * (c_(ep) * c_(th) - s_(ep) * s_(al) * s_(th)) - s_(ps) * c_(al) * s_(th),
     c_(ps) * (c_(ep) * s_(th) + s_(ep) * s_(al) * c_(th)) + s_(ps) * c_(al) * c_(th),
     s_(ep) * c_(ps) * c_(al) - s_(ps) * s_(al)],
    [s_(ps) * (s_(ep) * s_(al) * s_(th) - c_(ep) * c_(th)) - c_(ps) * c_(al) * s_(th),
     -s_(ps) * (c_(ep) * s_(th) + s_(ep) * s_(al) * c_(th)) + c_(ps) * c_(al) * c_(th),
     -s_(ep) * s_(ps) * c_(al) - c_(ps) * s_(al)],
    [-s_(ep) * c_(th) - c_(ep) * s_(al) * s_(th), -s_(ep) * s_(th) + c_(ep) * s_(al) * c_(th),
     c_(ep) * c_(al)]])
RT_PRINTED = sm.Matrix([
    [c_(mut) * c_(tht) + s_(mut) * s_(alt) * s_(tht), c_(mut) * s_(tht) - s_(mut) * s_(alt) * c_(tht),
     -s_(mut) * c_(alt)],
    [-c_(alt) * s_(tht), c_(alt) * c_(tht), -s_(alt)],
    [s_(mut) * c_(tht) - c_(mut) * s_(alt) * s_(tht), s_(mut) * s_(tht) + c_(mut) * s_(alt) * c_(tht),
     c_(mut) * c_(alt)]])


def is_zero(m: sm.Matrix) -> bool:
    return all(sm.expand(e) == 0 for e in m)


def is_trig_zero(expr: sm.Expr) -> bool:
    """Zero modulo cos^2 + sin^2 = 1 of each angle (polynomial reduction; a Groebner basis)."""
    angles = sorted(expr.free_symbols, key=str)
    cs = sm.symbols(f"c0:{len(angles)}")
    ss = sm.symbols(f"s0:{len(angles)}")
    rep = {}
    for v, ci, si in zip(angles, cs, ss):
        rep[sm.cos(v)] = ci
        rep[sm.sin(v)] = si
    poly = sm.expand(expr.subs(rep))
    if poly == 0:
        return True
    ideal = [ci**2 + si**2 - 1 for ci, si in zip(cs, ss)]
    return sm.reduced(poly, ideal, *cs, *ss)[1] == 0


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
