"""Frosali and Ricci's zero-caster bicycle (the paper's section 9): a constrained-Lagrangian derivation.

This is the paper's own method, carried out from its kinematics, independently
of the Kane derivation of the exact bicycle in ``derivation/whipple.py`` (no
code or expression is shared).

Assumptions (the paper's, section 4 and section 9)
--------------------------------------------------
Knife-edge wheels (crown radius r = 0), equal wheels R = Rf, no fork offset
(d = 0), zero caster angle (eps = 0) and zero pitch (mu = 0).  The rolling
constraints are replaced by the paper's constraints (11)::

    v_r = R chi',   v_perp = 0,   theta' = (R / l) chi' tan(psi),   chi_a' = chi' / cos(psi),

with ``v_r = x' cos(theta) + y' sin(theta)`` and ``v_perp = x' sin(theta) -
y' cos(theta)``.  The last two are the planar ("kinematic bicycle") rolling of
a front wheel whose ground contact is the point a distance l ahead of the rear
contact along the heading: they ignore the lean, and mu = 0 ignores the pitch
that a leaned, steered front wheel needs to touch the ground.  The model is
therefore an approximation of the exact zero-caster Whipple bicycle that agrees
with it to first order about upright straight running, not a special case.

Kinematics
----------
Alias rotation matrices as the paper writes them; the rows of each matrix are
the body axes (i, j, k) in inertial components (X forward, Y left, Z up):

* (1) ``R1 = Rx(-alpha) Rz(theta)``: the rear wheel without its spin, the
  rear frame's heading-and-roll frame;
* (2) ``R2 = Ry(mu) R1``: the rear frame;
* (4) ``R3 = Rz(psi) Ry(-eps) R1``: the front frame (the paper's (4) does not
  pitch with the rear frame);
* section 6: rear wheel ``Ry(chi) R1``, front wheel ``Ry(chi_a) R3``.

Angular velocities follow from eq. (10), ``omega = (j'.k) i + (k'.i) j + (i'.j) k``
in body components.  Mass centres, in the reading documented by
``bicycle.parameters.FrosaliRicciParameters``: rear contact A = (x, y, 0);
rear wheel m1 at the hub B = A + R k1; rear frame m2 at G = B + (l/2) i2; front
wheel m3 at the front hub E = C = B + l i2 (d = 0); front frame m4 at
H = C + h k3.  Inertia tensors in body axes: diag(I1, I2, I1), diag(I3, I4,
I4), diag(I5, I6, I5), diag(I7, I7, I8).  ``L = T - V`` with V = g sum(m z).

:func:`lagrangian` keeps eps and mu (the paper's section 8 Lagrangian, trail
and pitch, no offset), :func:`simplified_lagrangian` sets eps = mu = 0.

Nonholonomic Lagrange equations
-------------------------------
Base coordinates r = (alpha, chi, psi), fibre coordinates s = (x, y, theta,
chi_a).  The constraints (11) are ``s' + A(r, s) r' = 0`` with the Ehresmann
connection A (:func:`connection`); A depends on the fibre coordinate theta.
The constrained Lagrangian is ``L_c(r, s, r') = L(r, s, r', -A r')`` and the
equations are (Bloch, Nonholonomic Mechanics and Control, 2003, section 5.2)::

    d/dt dL_c/dr'^i - dL_c/dr^i + A^b_i dL_c/ds^b = -(dL/ds'^b) B^b_ij r'^j + Q_i - A^b_i Q_b,

    B^b_ij = dA^b_i/dr^j - dA^b_j/dr^i + A^c_i dA^b_j/ds^c - A^c_j dA^b_i/ds^c,

(i, j over the base, b, c over the fibre, summed when repeated), dL/ds'
evaluated on the constraints, Q the generalized forces.  The right-hand side
follows from the Lagrange-d'Alembert principle by the chain rule;
:func:`dalembert_residuals` evaluates that principle directly from the
unconstrained L (a check of the curvature form).  The curvature is computed
with the full formula, s-derivative terms included; here they vanish
identically (only the chi column of A is non-zero, and the s-terms of B_ij
need two different non-zero columns), and so do the x and y rows of B.  L_c
does not depend on s.  The paper's section 9 writes A and B for the base
velocities (alpha', v_r, psi') with ``v_r = R chi'`` and the quasi-velocity
v_perp in the fibre: its A and B are these with the chi column divided by R
(the v_perp row is zero, and v_r = R chi' is the v_r row).

The front wheel radius Rf and the offset d do not appear: the front wheel is
centred at C (d = 0) and its spin constraint chi_a' = chi' / cos(psi)
assumes Rf = R.

Inputs: roll torque on alpha, steer torque on psi, drive torque (rear frame on
rear wheel) on chi, as generalized forces (their power is T alpha', T psi',
T chi'); no force acts on the fibre.

The results are the mass matrix M (3 x 3) and forcing F (3) of ``M r'' = F``,
the energies, and the pieces (L, L_c, A, B) for the tests that check the
paper's printed formulas.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sm

__all__ = [
    "COORDINATES",
    "INPUT_SYMBOLS",
    "PARAMETER_SYMBOLS",
    "SeedEquations",
    "angular_velocities",
    "canonical_trig",
    "connection",
    "constrained_lagrangian",
    "curvature",
    "dalembert_residuals",
    "equations_of_motion",
    "kinetic_energy",
    "lagrangian",
    "mass_centres",
    "nonholonomic_residuals",
    "potential_energy",
    "rotations",
    "simplified_lagrangian",
    "time_derivative",
    "to_forward_speed",
]

# The FrosaliRicciParameters fields, in order.
PARAMETER_NAMES = ("R", "Rf", "l", "h", "d", "eps", "m1", "m2", "m3", "m4",
                   "I1", "I2", "I3", "I4", "I5", "I6", "I7", "I8", "g")
PARAMETER_SYMBOLS = sm.symbols(PARAMETER_NAMES, real=True)
(R, Rf, l, h, d, eps, m1, m2, m3, m4,
 I1, I2, I3, I4, I5, I6, I7, I8, g) = PARAMETER_SYMBOLS

INPUT_NAMES = ("steer_torque", "roll_torque", "drive_torque")
INPUT_SYMBOLS = sm.symbols(INPUT_NAMES, real=True)

# Coordinates q, their rates and second derivatives, as plain symbols; time
# derivatives are taken by the chain rule (time_derivative).
COORDINATES = sm.symbols("x y theta alpha psi chi chi_a mu", real=True)
RATES = sm.symbols("xd yd thetad alphad psid chid chi_ad mud", real=True)
ACCELERATIONS = sm.symbols("xdd ydd thetadd alphadd psidd chidd chi_add mudd", real=True)
x, y, theta, alpha, psi, chi, chi_a, mu = COORDINATES
xd, yd, thetad, alphad, psid, chid, chi_ad, mud = RATES
xdd, ydd, thetadd, alphadd, psidd, chidd, chi_add, mudd = ACCELERATIONS
v_r, v_rd = sm.symbols("v_r v_rd", real=True)  # forward speed R chi' and its derivative

BASE = (alpha, chi, psi)
BASE_RATES = (alphad, chid, psid)
BASE_ACCELERATIONS = (alphadd, chidd, psidd)
FIBRE = (x, y, theta, chi_a)
FIBRE_RATES = (xd, yd, thetad, chi_ad)


def time_derivative(expr: sm.Expr) -> sm.Expr:
    """Total time derivative of an expression in the coordinates and rates (chain rule)."""
    pairs = zip(COORDINATES + RATES, RATES + ACCELERATIONS)
    return sum((sm.diff(expr, q) * qd for q, qd in pairs), sm.S.Zero)


# -- kinematics -------------------------------------------------------------------


def _rot_x(a: sm.Expr) -> sm.Matrix:
    """Alias rotation about x by a (the frame turns by +a)."""
    return sm.Matrix([[1, 0, 0], [0, sm.cos(a), sm.sin(a)], [0, -sm.sin(a), sm.cos(a)]])


def _rot_y(a: sm.Expr) -> sm.Matrix:
    """Alias rotation about y by a."""
    return sm.Matrix([[sm.cos(a), 0, -sm.sin(a)], [0, 1, 0], [sm.sin(a), 0, sm.cos(a)]])


def _rot_z(a: sm.Expr) -> sm.Matrix:
    """Alias rotation about z by a."""
    return sm.Matrix([[sm.cos(a), sm.sin(a), 0], [-sm.sin(a), sm.cos(a), 0], [0, 0, 1]])


def rotations(caster: sm.Expr = eps, pitch: sm.Expr = mu) -> dict[str, sm.Matrix]:
    """The paper's rotation matrices (rows: body axes in inertial components).

    Keys ``R1`` (eq. 1), ``R2`` (eq. 2, rear frame), ``R3`` (eq. 4, front
    frame), ``rear_wheel`` (``Ry(chi) R1``) and ``front_wheel``
    (``Ry(chi_a) R3``), section 6.
    """
    r1 = _rot_x(-alpha) * _rot_z(theta)
    r3 = _rot_z(psi) * _rot_y(-caster) * r1
    return {"R1": r1, "R2": _rot_y(pitch) * r1, "R3": r3,
            "rear_wheel": _rot_y(chi) * r1, "front_wheel": _rot_y(chi_a) * r3}


def _omega(rot: sm.Matrix) -> sm.Matrix:
    """Body components of the angular velocity, the paper's eq. (10)."""
    i, j, k = (rot.row(n).T for n in range(3))
    di, dj, dk = (v.applyfunc(time_derivative) for v in (i, j, k))
    return sm.Matrix([dj.dot(k), dk.dot(i), di.dot(j)]).applyfunc(_trig_tidy)


def angular_velocities(caster: sm.Expr = eps, pitch: sm.Expr = mu) -> dict[str, sm.Matrix]:
    """Body-axis angular velocities of rear wheel, rear frame, front frame and front wheel."""
    rot = rotations(caster, pitch)
    return {"rear_wheel": _omega(rot["rear_wheel"]), "rear_frame": _omega(rot["R2"]),
            "front_frame": _omega(rot["R3"]), "front_wheel": _omega(rot["front_wheel"])}


def mass_centres(caster: sm.Expr = eps, pitch: sm.Expr = mu) -> dict[str, sm.Matrix]:
    """Inertial positions of the four mass centres (offset d = 0, crown radius r = 0)."""
    rot = rotations(caster, pitch)
    i2 = rot["R2"].row(0).T
    k1 = rot["R1"].row(2).T
    k3 = rot["R3"].row(2).T
    a = sm.Matrix([x, y, 0])
    b = a + R * k1
    c = b + l * i2
    return {"rear_wheel": b, "rear_frame": b + l / 2 * i2, "front_wheel": c,
            "front_frame": c + h * k3}


_MASSES = {"rear_wheel": m1, "rear_frame": m2, "front_wheel": m3, "front_frame": m4}
_INERTIAS = {"rear_wheel": (I1, I2, I1), "rear_frame": (I3, I4, I4),
             "front_wheel": (I5, I6, I5), "front_frame": (I7, I7, I8)}


@cache
def kinetic_energy(caster: sm.Expr = eps, pitch: sm.Expr = mu) -> sm.Expr:
    """Kinetic energy of the four bodies, unconstrained (all seven rates free)."""
    centres = mass_centres(caster, pitch)
    omegas = angular_velocities(caster, pitch)
    total = sm.S.Zero
    for body, mass in _MASSES.items():
        vel = centres[body].applyfunc(time_derivative)
        total += mass * _trig_tidy(vel.dot(vel)) / 2
        total += _trig_tidy(sum(i * w**2 for i, w in zip(_INERTIAS[body], omegas[body]))) / 2
    return sm.expand(total)


_ANGLES = (x, y, theta, alpha, psi, chi, chi_a, mu, eps)


def _trig_tidy(expr: sm.Expr) -> sm.Expr:
    """Expand and reduce every ``cos(a)**n``, n >= 2, with ``cos(a)**2 = 1 - sin(a)**2``.

    Sums of ``sin**2 + cos**2`` then cancel, and angles that the expression
    does not depend on (the yaw, the wheel angles) drop out.
    """
    expr = sm.expand(expr)
    for a in _ANGLES:
        cos_a = sm.cos(a)

        def is_even_power(e: sm.Expr, cos_a: sm.Expr = cos_a) -> bool:
            return e.is_Pow and e.base == cos_a and e.exp.is_Integer and e.exp >= 2

        def reduced(e: sm.Expr, a: sm.Symbol = a) -> sm.Expr:
            n = int(e.exp)
            return sm.cos(a) ** (n % 2) * (1 - sm.sin(a) ** 2) ** (n // 2)

        if expr.has(cos_a):
            expr = sm.expand(expr.replace(is_even_power, reduced))
    return expr


def potential_energy(caster: sm.Expr = eps, pitch: sm.Expr = mu) -> sm.Expr:
    """Gravitational potential energy, zero with every mass centre on the ground."""
    centres = mass_centres(caster, pitch)
    return sm.expand(g * sum(mass * centres[body][2] for body, mass in _MASSES.items()))


def lagrangian(caster: sm.Expr = eps, pitch: sm.Expr = mu) -> sm.Expr:
    """``L = T - V`` with trail and pitch (the paper's section 8: d = 0, r = 0, Rf = R)."""
    return kinetic_energy(caster, pitch) - potential_energy(caster, pitch)


def _zero_pitch(expr: sm.Expr) -> sm.Expr:
    return expr.subs({mud: 0, mudd: 0})


def simplified_lagrangian() -> sm.Expr:
    """L of the simplified model: eps = 0 and mu = 0 (so mu' = 0)."""
    return _zero_pitch(lagrangian(0, 0))


# -- constraints and the nonholonomic equations -------------------------------------


def connection() -> sm.Matrix:
    """Ehresmann connection A (rows: fibre x, y, theta, chi_a; columns: base alpha, chi, psi).

    The constraints (11) read ``s' + A r' = 0``.
    """
    a = sm.zeros(4, 3)
    a[0, 1] = -R * sm.cos(theta)
    a[1, 1] = -R * sm.sin(theta)
    a[2, 1] = -R / l * sm.tan(psi)
    a[3, 1] = -1 / sm.cos(psi)
    return a


def _constraint_substitution() -> dict[sm.Symbol, sm.Expr]:
    """Fibre rates and accelerations on the constraints, in base rates and accelerations."""
    a = connection()
    rates = {s: -sum(a[b, j] * BASE_RATES[j] for j in range(3)) for b, s in enumerate(FIBRE_RATES)}
    fibre_acc = (xdd, ydd, thetadd, chi_add)
    acc = {}
    for b, sdd in enumerate(fibre_acc):
        acc[sdd] = time_derivative(rates[FIBRE_RATES[b]]).subs(rates)
    return {**rates, **acc}


def curvature() -> sm.ImmutableDenseNDimArray:
    """Curvature B[b, a1, a2] of the connection, fibre index first (full formula)."""
    a = connection()
    arr = [[[sm.S.Zero] * 3 for _ in range(3)] for _ in range(4)]
    for b in range(4):
        for i in range(3):
            for j in range(3):
                value = sm.diff(a[b, i], BASE[j]) - sm.diff(a[b, j], BASE[i])
                value += sum(a[c, i] * sm.diff(a[b, j], FIBRE[c])
                             - a[c, j] * sm.diff(a[b, i], FIBRE[c]) for c in range(4))
                arr[b][i][j] = sm.simplify(value)
    return sm.ImmutableDenseNDimArray(arr)


@cache
def constrained_lagrangian() -> sm.Expr:
    """``L_c(alpha, psi, alpha', chi', psi') = L(r, s, r', -A r')``."""
    rates = {k: v for k, v in _constraint_substitution().items() if k in FIBRE_RATES}
    return _trig_tidy(simplified_lagrangian().subs(rates))


def _generalized_forces() -> tuple[sm.Expr, sm.Expr, sm.Expr]:
    steer_torque, roll_torque, drive_torque = INPUT_SYMBOLS
    return (roll_torque, drive_torque, steer_torque)


@cache
def nonholonomic_residuals(forced: bool = True) -> tuple[sm.Expr, sm.Expr, sm.Expr]:
    """Residuals ``E_a`` (zero on solutions) of the curvature form, for a = alpha, chi, psi.

    ``E_a = d/dt dL_c/dr'^a - dL_c/dr^a + A^b_a dL_c/ds^b + (dL/ds'^b) B^b_ab r'^b - Q_a``,
    in alpha, psi, their rates and accelerations, chi' and chi''.
    """
    lc = constrained_lagrangian()
    lag = simplified_lagrangian()
    a = connection()
    b_arr = curvature()
    on_constraint = _constraint_substitution()
    momenta = [sm.diff(lag, sd).subs(on_constraint) for sd in FIBRE_RATES]
    forces = _generalized_forces() if forced else (0, 0, 0)
    out = []
    for i, (r, rd) in enumerate(zip(BASE, BASE_RATES)):
        res = time_derivative(sm.diff(lc, rd)) - sm.diff(lc, r)
        res += sum(a[bb, i] * sm.diff(lc, FIBRE[bb]) for bb in range(4))
        res += sum(momenta[bb] * b_arr[bb, i, j] * BASE_RATES[j]
                   for bb in range(4) for j in range(3))
        out.append(sm.expand(res - forces[i]))
    return tuple(out)


@cache
def dalembert_residuals(forced: bool = True) -> tuple[sm.Expr, sm.Expr, sm.Expr]:
    """Residuals from the Lagrange-d'Alembert principle, without the curvature.

    With ``E_q = d/dt dL/dq' - dL/dq - Q_q`` for all seven coordinates of the
    unconstrained L, evaluated on the constraints, the virtual displacements
    ``ds = -A dr`` give ``E_a - A^b_a E_b = 0``.  Equal to
    :func:`nonholonomic_residuals` when the curvature form is right.
    """
    lag = simplified_lagrangian()
    a = connection()
    on_constraint = _constraint_substitution()
    forces = dict(zip(BASE, _generalized_forces() if forced else (0, 0, 0)))
    coords = (x, y, theta, alpha, psi, chi, chi_a)
    rates = dict(zip(COORDINATES, RATES))
    euler = {q: (time_derivative(sm.diff(lag, rates[q])) - sm.diff(lag, q)).subs(on_constraint)
             - forces.get(q, 0) for q in coords}
    return tuple(sm.expand(euler[r] - sum(a[bb, i] * euler[FIBRE[bb]] for bb in range(4)))
                 for i, r in enumerate(BASE))


@dataclass(frozen=True)
class SeedEquations:
    """``M r'' = F`` for r = (alpha, chi, psi), and the energies on the constraints.

    Attributes
    ----------
    mass_matrix : sympy.Matrix
        3 x 3, symmetric, in alpha and psi.
    forcing : sympy.Matrix
        3, in alpha, psi, alpha', chi', psi' and the inputs.
    kinetic_energy, potential_energy : sympy.Expr
        On the constraints.
    """

    mass_matrix: sm.Matrix
    forcing: sm.Matrix
    kinetic_energy: sm.Expr
    potential_energy: sm.Expr


def _tidy(expr: sm.Expr) -> sm.Expr:
    """A compact canonical form: one fraction with a power of cos(psi) as denominator.

    tan and sec become sin/cos; in the numerator ``cos(alpha)**2`` is replaced
    by ``1 - sin(alpha)**2`` and ``sin(psi)**2`` by ``1 - cos(psi)**2``, so
    identities such as ``tan**2 + 1 = 1/cos**2`` cancel instead of surviving
    as terms that sum to zero, and common powers of cos(psi) cancel.
    """
    s_a, c_a, s_p, c_p = sm.symbols("_s_alpha _c_alpha _s_psi _c_psi")
    expr = _trig_tidy(expr)  # drops theta (and the wheel angles)
    expr = expr.replace(sm.tan, lambda arg: sm.sin(arg) / sm.cos(arg))
    expr = expr.replace(sm.sec, lambda arg: 1 / sm.cos(arg))
    expr = expr.subs({sm.sin(alpha): s_a, sm.cos(alpha): c_a, sm.sin(psi): s_p, sm.cos(psi): c_p})
    num, den = sm.fraction(sm.together(sm.expand(expr)))
    for even, odd in ((c_a, s_a), (s_p, c_p)):
        poly = sm.Poly(sm.expand(num), even)
        num = sum(coef * even ** (n % 2) * (1 - odd**2) ** (n // 2) for (n,), coef in poly.terms())
    num, den = sm.fraction(sm.cancel(sm.expand(num) / den))
    num = sm.collect(sm.expand(num), [*BASE_RATES, *INPUT_SYMBOLS])
    back = {s_a: sm.sin(alpha), c_a: sm.cos(alpha), s_p: sm.sin(psi), c_p: sm.cos(psi)}
    return num.subs(back) / sm.factor(den).subs(back)


@cache
def equations_of_motion() -> SeedEquations:
    """Mass matrix and forcing of the nonholonomic equations, and the energies."""
    res = nonholonomic_residuals()
    mass = sm.Matrix(3, 3, lambda i, j: _tidy(sm.diff(res[i], BASE_ACCELERATIONS[j])))
    zero_acc = dict.fromkeys(BASE_ACCELERATIONS, 0)
    forcing = sm.Matrix([_tidy(-res[i].subs(zero_acc)) for i in range(3)])
    rates = {k: v for k, v in _constraint_substitution().items() if k in FIBRE_RATES}
    kinetic = _tidy(_zero_pitch(kinetic_energy(0, 0)).subs(rates))
    potential = sm.factor(potential_energy(0, 0))
    return SeedEquations(mass, forcing, kinetic, potential)


def to_forward_speed(expr: sm.Expr) -> sm.Expr:
    """Replace chi' and chi'' by ``v_r / R`` and ``v_r' / R`` (the paper's section 9 variables)."""
    return expr.subs({chid: v_r / R, chidd: v_rd / R})


# -- comparing trigonometric polynomials -------------------------------------------


def canonical_trig(expr: sm.Expr, angles: tuple[sm.Symbol, ...] = (alpha, psi, theta, mu, eps),
                   ) -> sm.Expr:
    """A canonical polynomial form of a trigonometric expression, for term-by-term comparison.

    tan and sec are written with sin and cos, the expression is put over one
    denominator, and in the numerator every ``cos(a)**n`` is reduced with
    ``cos(a)**2 = 1 - sin(a)**2``.  Two expressions are equal iff their
    canonical forms are (for polynomial numerators in sin and cos).
    """
    s = {a: sm.Symbol(f"s_{a}") for a in angles}
    c = {a: sm.Symbol(f"c_{a}") for a in angles}
    expr = sm.expand_trig(sm.sympify(expr))
    expr = expr.replace(sm.tan, lambda arg: sm.sin(arg) / sm.cos(arg))
    expr = expr.replace(sm.sec, lambda arg: 1 / sm.cos(arg))
    expr = expr.subs({sm.cos(a): c[a] for a in angles}).subs({sm.sin(a): s[a] for a in angles})
    num, den = sm.fraction(sm.together(expr))

    def reduce(poly_expr: sm.Expr) -> sm.Expr:
        poly_expr = sm.expand(poly_expr)
        for a in angles:
            ca, sa = c[a], s[a]
            poly = sm.Poly(poly_expr, ca)
            poly_expr = sm.expand(sum(coef * ca ** (n % 2) * (1 - sa**2) ** (n // 2)
                                      for (n,), coef in poly.terms()))
        return poly_expr

    return reduce(num) / reduce(den)
