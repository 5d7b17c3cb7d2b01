"""What tests/test_kinematics.py and tests/test_kinematics_velocities.py share: the paper's geometry,
independent numeric constructions of its points, and symbolic frames (sympy.physics.vector)."""


from __future__ import annotations

import dataclasses
import math
from functools import cache

import numpy as np
import sympy as sm
from scipy.optimize import brentq, minimize_scalar
from scipy.spatial.transform import Rotation
from sympy.physics.vector import ReferenceFrame

from bicycle import kinematics as kin
from bicycle.parameters import FrosaliRicciParameters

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
