"""derivation/seed.py against the paper's printed formulas (Frosali and Ricci, sections 3, 6, 8 and 9).

(f) the paper's printed L (section 8), L_c, A, B and the three equations of motion
    (section 9) against derivation/seed.py: printed form, corrected form, each erratum;
    the printed kinematics (sections 3 and 6), connection and curvature; and the
    derivation's own equations (curvature form, Lagrange-d'Alembert, mass matrix).

The errata found are documented in docs/seed-errata.md, section 5.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import sympy as sm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "derivation"))

import seed as derivation  # noqa: E402

# -- (f) the paper's printed formulas ------------------------------------------------------------

S = derivation  # the symbols of the derivation
(R, l, h, eps, m1, m2, m3, m4, I1, I2, I3, I4, I5, I6, I7, I8, g) = (
    S.R, S.l, S.h, S.eps, S.m1, S.m2, S.m3, S.m4, S.I1, S.I2, S.I3, S.I4, S.I5, S.I6, S.I7, S.I8,
    S.g)
al, ps, th, mu = S.alpha, S.psi, S.theta, S.mu
ad, pd, td, md, chd, cad = S.alphad, S.psid, S.thetad, S.mud, S.chid, S.chi_ad
add, pdd = S.alphadd, S.psidd
v, vd = S.v_r, S.v_rd
xd, yd = S.xd, S.yd

# the paper's section 8 constants, as printed
A = m1 + m2 + m3 + m4
B = m2 * l**2 / 4 + m3 * l**2 + m4 * l**2
C = m2 * l / 2 + m3 * l + m4 * l
D = m2 * R * l / 2 + m3 * R * l + m4 * R * l
half = sm.Rational(1, 2)
sa, ca, sp_, cp_, tp = sm.sin(al), sm.cos(al), sm.sin(ps), sm.cos(ps), sm.tan(ps)


def _replace(**new: sm.Expr) -> Callable[[dict], dict]:
    """An erratum: the named printed terms replaced by their corrected forms."""
    def apply(terms: dict) -> dict:
        unknown = set(new) - set(terms)
        assert not unknown, unknown
        return {**terms, **new}
    return apply


def _scale(factor: sm.Expr, *names: str) -> Callable[[dict], dict]:
    """An erratum: the named printed terms multiplied by ``factor``."""
    def apply(terms: dict) -> dict:
        assert set(names) <= set(terms)
        return {k: (factor * t if k in names else t) for k, t in terms.items()}
    return apply


@dataclass
class Printed:
    """A printed formula, term by term, with its errata (docs/seed-errata.md, section 5)."""

    terms: dict[str, sm.Expr]
    errata: dict[str, Callable[[dict], dict]] = field(default_factory=dict)

    def printed(self) -> sm.Expr:
        return sum(self.terms.values(), sm.S.Zero)

    def corrected(self, skip: str | None = None) -> sm.Expr:
        terms = dict(self.terms)
        for name, fix in self.errata.items():
            if name != skip:
                terms = fix(terms)
        return sum(terms.values(), sm.S.Zero)


def printed_lagrangian_8() -> Printed:
    """Section 8, the Lagrangian with trail and pitch (d = 0, r = 0, Rf = R), as printed.

    Repairs of the OCR: a closing parenthesis after m4 h R (...); "sin eps cos
    cos alpha" read as sin eps cos eps cos alpha; the end of the formula is
    lost in the OCR (") I7", the I8 term and the start of the potential) and
    is supplied as the term "lost in the OCR" (a reconstruction, not a check).
    """
    vr = xd * sm.cos(th) + yd * sm.sin(th)
    vp = xd * sm.sin(th) - yd * sm.cos(th)
    se, ce, sm_, cm = sm.sin(eps), sm.cos(eps), sm.sin(mu), sm.cos(mu)
    terms = {
        "1/2 A v_r^2": half * A * vr**2,
        "1/2 A R^2 (...)": half * A * R**2 * (ad**2 + td**2 * sa**2),
        "1/2 B (...)": half * B * (md**2 + ad * sm_**2 + td**2 * sa**2 * sm_**2 + td**2 * cm**2),
        "1/2 m4 h^2 (...)": half * m4 * h**2 * (td**2 * se**2 + td**2 * ce**2 * sa**2 + ad**2 * ce**2),
        "A R [...]": A * R * (-ad * ca * vp - td * sa * vr),
        "[C (...) + m4 h (...)] v_perp": (C * (md * cm * sa + ad * ca * sm_ - td * cm)
                                          + m4 * h * (td * se - ad * ce * ca)) * vp,
        "[C (...) - m4 h (...)] v_r": (C * (-md * sm_ + td * sa * sm_) - m4 * h * td * ce * sa) * vr,
        "D sin mu (...)": D * sm_ * (ad**2 - td**2 * sa**2 + md * td * sa),
        "D alpha' theta' cos alpha cos mu": D * ad * td * ca * cm,
        "m4 h R (...)": m4 * h * R * (ad**2 * ce - td * ad * se * ca + td**2 * ce * sa**2),
        "-B (...)": -B * (md * td * sa + ad * td * ca * sm_ * cm),
        "m4 h l [...]": m4 * h * l * (td * se * (ad * ca * sm_ + md * sa * cm)
                                      + ce * sm_ * (td * md * sa - ad**2)
                                      - td**2 * ce * sm_ * sa**2 + td * ad * ce * ca * cm
                                      - td**2 * se * cm),
        "m4 h^2 theta' alpha' cos eps sin eps cos alpha": m4 * h**2 * td * ad * ce * se * ca,
        "I1": half * (ad**2 + td**2 * ca**2) * I1,
        "I2": half * (td * sa + chd)**2 * I2,
        "I3": half * (ad * cm + td * ca * sm_)**2 * I3,
        "I4": half * ((md - td * sa)**2 + (td * ca * cm - ad * sm_)**2) * I4,
        "I5": half * ((ad * ce * cp_ + td * sp_ * sa - td * se * cp_ * ca)**2
                      + (ad * se + td * ce * ca + pd)**2) * I5,
        "I6": half * (ad * ce * sp_ - td * se * sp_ * ca - td * cp_ * sa + cad)**2 * I6,
        "I7": half * (ad**2 * ce**2 + td**2 * se**2 * ca**2 + td**2 * sa**2
                      - 2 * td * ad * se * ce * ca) * I7,
        "-m4 g h cos eps cos alpha": -m4 * g * h * ce * ca,
        "lost in the OCR": half * (ad * se + td * ce * ca + pd)**2 * I8 - A * g * R * ca
        + C * g * ca * sm_,
    }
    errata = {
        "L8-1 missing 1/2 A v_perp^2": _replace(**{"1/2 A v_r^2": half * A * (vr**2 + vp**2)}),
        "L8-2 alpha' sin^2 mu -> alpha'^2 sin^2 mu": _replace(**{
            "1/2 B (...)": half * B * (md**2 + ad**2 * sm_**2 + td**2 * sa**2 * sm_**2
                                       + td**2 * cm**2)}),
        "L8-3 D sin mu alpha'^2 has the wrong sign": _replace(**{
            "D sin mu (...)": D * sm_ * (-ad**2 - td**2 * sa**2 + md * td * sa)}),
        "L8-4 m4 h^2 theta' alpha' term has the wrong sign": _replace(**{
            "m4 h^2 theta' alpha' cos eps sin eps cos alpha": -m4 * h**2 * td * ad * ce * se * ca}),
        "L8-5 I2: (chi' - theta' sin alpha)^2": _replace(I2=half * (chd - td * sa)**2 * I2),
    }
    return Printed(terms, errata)


def printed_constrained_lagrangian() -> Printed:
    """Section 9, L_c, as printed (one unbalanced '[' before the I7 term dropped)."""
    terms = {
        "1/2 A v_r^2": half * A * v**2,
        "1/2 A R^2 (...)": half * A * R**2 * (ad**2 + v**2 / l**2 * tp**2 * sa**2),
        "1/2 (B + m4 h^2 sin^2 alpha) ...": half * (B + m4 * h**2 * sa**2) * v**2 / l**2 * tp**2,
        "(m4 h - A R) ...": v**2 / l * (m4 * h - A * R) * tp * sa,
        "(D + m4 h l) ...": v / l * (D + m4 * h * l) * v * ad * tp * ca,
        "m4 h R (...)": m4 * h * R * (ad**2 + v**2 / l**2 * tp**2 * sa**2),
        "I1": half * (ad**2 + v**2 / l**2 * tp**2 * ca**2) * I1,
        "I2": half * (v / l * tp * sa + v / R)**2 * I2,
        "I3": half * ad**2 * I3,
        "I4": half * v**2 / l**2 * tp**2 * I4,
        "I5": half * ((ad * cp_ + v / l * tp * sp_ * sa)**2 + (v / l * tp * ca + pd)**2) * I5,
        "I6": half * (ad * sp_ - v / l * sp_ * sa + v / (R * cp_))**2 * I6,
        "I7": half * (ad**2 + v**2 / l**2 * tp**2 * sa**2) * I7,
        "I8": half * (v / l * tp * ca + pd)**2 * I8,
        "potential": -A * g * R * ca - m4 * g * h * ca,
    }
    errata = {
        "Lc-1 missing 1/2 m4 h^2 alpha'^2": _replace(**{
            "1/2 (B + m4 h^2 sin^2 alpha) ...": half * (B + m4 * h**2 * sa**2) * v**2 / l**2 * tp**2
            + half * m4 * h**2 * ad**2}),
        "Lc-2 (m4 h - A R) -> -(A R + m4 h)": _replace(**{
            "(m4 h - A R) ...": -v**2 / l * (A * R + m4 * h) * tp * sa}),
        "Lc-3 one v_r too many in the (D + m4 h l) term": _replace(**{
            "(D + m4 h l) ...": v / l * (D + m4 * h * l) * ad * tp * ca}),
        "Lc-4 I2: (v_r/R - v_r/l tan psi sin alpha)^2": _replace(
            I2=half * (v / R - v / l * tp * sa)**2 * I2),
    }
    return Printed(terms, errata)


def printed_first_equation() -> Printed:
    """Section 9, the first equation (roll), as printed; the bracket terms split by parameter."""
    terms = {
        "alpha'' coefficient": (A * R**2 + 2 * m4 * h * R + I1 + I3 + I7 + I5 * cp_**2
                                + I6 * sp_**2) * add,
        "psi' alpha'": 2 * sp_ * cp_ * (I6 - I5) * pd * ad,
        "v psi' [(D + m4 h l) ...]": v / l * (((D + m4 * h * l) * ca + l / R * I6) / cp_**2) * pd,
        "v psi' [2 sin cos sin (I6 - I5)]": v / l * (2 * sp_ * cp_ * sa * (I6 - I5)) * pd,
        "v psi' tan sin (I5 + I8)": v / l * tp * sa * (I5 + I8) * pd,
        "v_r' [...]": vd / l * ((D + m4 * h * l) * tp * ca + sp_**2 * sa * (I5 - I6)
                                + l / R * I6 * tp),
        "v^2 tan^2 (A R^2 + 2 m4 h^2 + 2 m4 h R)": -v**2 / l**2 * (A * R**2 + 2 * m4 * h**2
                                                                  + 2 * m4 * h * R) * tp**2 * sa * ca,
        "v^2 tan^2 (I1 - I2 + I5 - I7 + I8)": -v**2 / l**2 * (I1 - I2 + I5 - I7 + I8)
        * tp**2 * sa * ca,
        "v^2 tan (A R^2 + I6)": v**2 / (l * R) * (A * R**2 + I6) * tp * ca,
        "v^2 tan (-m4 h R)": v**2 / (l * R) * (-m4 * h * R) * tp * ca,
        "v^2 tan (-I2)": v**2 / (l * R) * (-I2) * tp * ca,
        "v^2 I5": -v**2 / l**2 * tp**2 * sp_**2 * sa * ca * I5,
        "v^2 I6": -v**2 / l**2 * sp_**2 * sa * ca * I6,
        "gravity": -(A * R + m4 * h) * g * sa,
    }
    errata = {
        "E1-1 m4 h^2 missing from the alpha'' coefficient": _replace(**{
            "alpha'' coefficient": (A * R**2 + m4 * h**2 + 2 * m4 * h * R + I1 + I3 + I7
                                    + I5 * cp_**2 + I6 * sp_**2) * add}),
        "E1-2 (I6 - I5) -> (I5 - I6) in the v psi' bracket": _replace(**{
            "v psi' [2 sin cos sin (I6 - I5)]": v / l * (2 * sp_ * cp_ * sa * (I5 - I6)) * pd}),
        "E1-3 2 m4 h^2 -> m4 h^2": _replace(**{
            "v^2 tan^2 (A R^2 + 2 m4 h^2 + 2 m4 h R)": -v**2 / l**2 * (
                A * R**2 + m4 * h**2 + 2 * m4 * h * R) * tp**2 * sa * ca}),
        "E1-4 signs of I1, I2, I5, I7, I8 reversed": _replace(**{
            "v^2 tan^2 (I1 - I2 + I5 - I7 + I8)": -v**2 / l**2 * (-I1 + I2 - I5 + I7 - I8)
            * tp**2 * sa * ca}),
        "E1-5 -m4 h R -> +m4 h R (from Lc-2)": _replace(**{
            "v^2 tan (-m4 h R)": v**2 / (l * R) * (m4 * h * R) * tp * ca}),
        "E1-6 -I2 -> +I2 (from Lc-4)": _replace(**{"v^2 tan (-I2)": v**2 / (l * R) * I2 * tp * ca}),
    }
    return Printed(terms, errata)


def printed_second_equation() -> Printed:
    """Section 9, the second equation (forward speed, i.e. chi divided by R), as printed.

    Repair: the first line prints ``v_r'(A + I2/R^2 + B + I4 + ...) tan^2 psi /
    l^2``, which puts tan^2 psi / l^2 on A and I2/R^2 as well and is then
    dimensionally inconsistent; it is read as
    ``v_r'(A + I2/R^2 + (B + I4 + ...) tan^2 psi / l^2)``.  The bracket
    (m4 h R + I2 - I6 - A R^2), printed three times, is split by parameter.
    """
    K = A * R**2 + m4 * h**2 + 2 * m4 * h * R + I2 + I5 * sp_**2 + I7
    terms = {
        "v_r' (A + I2/R^2)": vd * (A + I2 / R**2),
        "v_r' (B + I4 + ...) tan^2/l^2": vd * (B + I4 + sa**2 * K + ca**2 * (I1 + I5 + I8))
        * tp**2 / l**2,
        "v_r' 2/(lR) tan sin (-I6 - A R^2)": vd * 2 / (l * R) * tp * sa * (-I6 - A * R**2),
        "v_r' 2/(lR) tan sin (m4 h R)": vd * 2 / (l * R) * tp * sa * (m4 * h * R),
        "v_r' 2/(lR) tan sin (I2)": vd * 2 / (l * R) * tp * sa * I2,
        "v_r' I6 (...)": vd * (I6 / l**2 * sp_**2 * sa**2 + I6 / (R**2 * cp_**2)),
        "-v/l^2 (...) K": -v / l**2 * (pd * tp / cp_**2 * sa**2 + 2 * ad * tp**2 * sa * ca) * K,
        "2 I5 v psi' ...": 2 * I5 * v / l**2 * pd * tp * sp_**2 * sa**2,
        "(B + I4) v psi' ...": v / l**2 * pd * tp / cp_**2 * (B + I4),
        "v psi' sin/cos^2 (-I6 - A R^2)": v / (l * R) * pd * sa / cp_**2 * (-I6 - A * R**2),
        "v psi' sin/cos^2 (m4 h R)": v / (l * R) * pd * sa / cp_**2 * (m4 * h * R),
        "v psi' sin/cos^2 (I2)": v / (l * R) * pd * sa / cp_**2 * I2,
        "v alpha' tan cos (-I6 - A R^2)": v / (l * R) * ad * tp * ca * (-I6 - A * R**2),
        "v alpha' tan cos (m4 h R)": v / (l * R) * ad * tp * ca * (m4 * h * R),
        "v alpha' tan cos (I2)": v / (l * R) * ad * tp * ca * I2,
        "(alpha'' cos - alpha'^2 cos) tan (D/l + m4 h)": (add * ca - ad**2 * ca) * tp
        * (D / l + m4 * h),
        "v/l^2 (...) (I1 + I5 + I8)": v / l**2 * (pd * tp / cp_**2 * ca**2
                                                  - 2 * ad * tp**2 * ca * sa) * (I1 + I5 + I8),
        "(I5 - I6)/l (...)": (add * sp_**2 * sa + 2 * ad * pd * sp_ * cp_ * sa
                              + ad**2 * sp_**2 * ca) * (I5 - I6) / l,
        "(I5 + I8)/l (...)": (pdd * ca - ad * pd * sa) * tp * (I5 + I8) / l,
        "2 I6 v/l^2 (...)": 2 * I6 * v / l**2 * (pd * cp_ * sp_ * sa**2 + ad * sp_**2 * ca * sa),
        "I6/R (...)": I6 / R * (add * tp + ad * pd / cp_**2),
        "I6/R^2 v psi' tan/cos^2": I6 / R**2 * v * pd * tp / cp_**2,
        "-I6/l^2 v psi' tan sin^2": -I6 / l**2 * v * pd * tp * sa**2,
        "(I6 - I5)/l alpha' psi' tan sin": (I6 - I5) / l * ad * pd * tp * sa,
        "-I6/R alpha' psi' tan^2": -I6 / R * ad * pd * tp**2,
        "I6 v psi' tan^2 sin^2/(R l)": v / (R * l) * I6 * pd * tp**2 * sa**2,
    }
    m4hr = ("v_r' 2/(lR) tan sin (m4 h R)", "v psi' sin/cos^2 (m4 h R)", "v alpha' tan cos (m4 h R)")
    i2 = ("v_r' 2/(lR) tan sin (I2)", "v psi' sin/cos^2 (I2)", "v alpha' tan cos (I2)")
    errata = {
        "E2-1 alpha'^2 cos alpha -> alpha'^2 sin alpha": _replace(**{
            "(alpha'' cos - alpha'^2 cos) tan (D/l + m4 h)": (add * ca - ad**2 * sa) * tp
            * (D / l + m4 * h)}),
        "E2-2 sign of the K term": _scale(-1, "-v/l^2 (...) K"),
        "E2-3 m4 h R -> -m4 h R (from Lc-2)": _scale(-1, *m4hr),
        "E2-4 I2 -> -I2 (from Lc-4)": _scale(-1, *i2),
        "E2-5 factor 2 missing on the v alpha' terms": _scale(
            2, "v alpha' tan cos (-I6 - A R^2)", "v alpha' tan cos (m4 h R)",
            "v alpha' tan cos (I2)"),
        "E2-6 sin^2 alpha -> sin alpha in the last term": _replace(**{
            "I6 v psi' tan^2 sin^2/(R l)": v / (R * l) * I6 * pd * tp**2 * sa}),
    }
    return Printed(terms, errata)


def printed_third_equation() -> Printed:
    """Section 9, the third equation (steer), as printed.

    The OCR of the second and third lines is not recoverable: an unbalanced
    '-2[' opens before (A R^2 + ...) and a ']' closes after the I5 factor
    (alpha' cos psi + ...); (B + I4) multiplies a bracket that contains D
    and (A R - m4 h), which cannot be meant (products of masses).  The
    "rear-body block" below reads every printed product on its own (the
    unbalanced brackets dropped, (B + I4) on its first term only); it is
    still dimensionally inconsistent (the first term has no rates).  Whatever
    the reading, the block consists of terms in A, B, D, m4 h, I1, I2, I4,
    I7, and the correct steer equation has none
    (test_steer_equation_has_only_front_assembly_inertias), so the erratum
    (delete the block) does not depend on the reading.
    """
    block = (-2 * (A * R**2 + m4 * h**2 + 2 * m4 * h * R + I7) * sa**2
             - (B + I4) * v**2 / l**2 * tp / cp_**2 * sa**2
             + 2 * (A * R - m4 * h) * v**2 / l * sp_ / cp_**2
             - 2 * D * v * ad / l * ca / cp_**2
             - 2 * m4 * h * v * ad * ca / cp_**2 - 2 * I1 * v**2 / l**2 * ca**2 / cp_**2
             - 2 * (R * tp * sa + l) * v**2 / (l * R) * sa / cp_**2 * I2)
    terms = {
        "(I5 + I8)(psi'' + ...)": (I5 + I8) * (pdd + vd / l * tp * ca + 2 * v * pd / l * ca / cp_**2
                                             - v * ad / l * tp * sa),
        "rear-body block": block,
        "I5 (alpha' cos + ...)(...)": (ad * cp_ + v / l * tp * sp_ * sa) * (
            ad * sp_ - v / l * sp_ / cp_**2 * sa - v / l * sp_ * sa) * I5,
        "-(2 v/l tan cos + psi') v/l cos/cos^2 (I5 + I8)": -(2 * v / l * tp * ca + pd) * v / l
        * ca / cp_**2 * (I5 + I8),
        "I6 (...)(...)": (ad * sp_ - v / l * sp_ * sa + v / (R * cp_)) * (
            v / l * cp_ * sa - ad * cp_ - v * tp / (R * cp_)) * I6,
        "v^2 ... (I5 sin^2 + I6 cos^2)": v**2 / l**2 * tp / cp_**2 * sa**2 * (I5 * sp_**2
                                                                          + I6 * cp_**2),
        "(I5 - I6 - I6 v/R tan) v alpha'/l tan sin": (I5 - I6 - I6 * v / R * tp) * v * ad / l
        * tp * sa,
        "-I6 v^2/(Rl) sin/cos^2": -I6 * v**2 / (R * l) * sa / cp_**2,
        "I6 v alpha'/R tan^2": I6 * v * ad / R * tp**2,
        "I6 v^2/R^2 tan/cos^2": I6 * v**2 / R**2 * tp / cp_**2,
    }
    errata = {
        "E3-1 the rear-body block must cancel": _replace(**{"rear-body block": sm.S.Zero}),
        "E3-2 (2 v/l tan cos + psi') -> psi'": _replace(**{
            "-(2 v/l tan cos + psi') v/l cos/cos^2 (I5 + I8)": -pd * v / l * ca / cp_**2
            * (I5 + I8)}),
        "E3-3 alpha' on (I5 - I6) only": _replace(**{
            "(I5 - I6 - I6 v/R tan) v alpha'/l tan sin": ((I5 - I6) * ad - I6 * v / R * tp) * v / l
            * tp * sa}),
    }
    return Printed(terms, errata)


# -- the derived counterparts, in the paper's variables (v_r = R chi') --------------------------


@pytest.fixture(scope="module")
def derived() -> dict[str, sm.Expr]:
    res = derivation.nonholonomic_residuals(forced=False)
    return {
        "L8": derivation.lagrangian(),
        "Lc": derivation.to_forward_speed(derivation.constrained_lagrangian()),
        "E1": derivation.to_forward_speed(res[0]),
        "E2": derivation.to_forward_speed(res[1]) / R,
        "E3": derivation.to_forward_speed(res[2]),
    }


PRINTED = {"L8": printed_lagrangian_8, "Lc": printed_constrained_lagrangian,
           "E1": printed_first_equation, "E2": printed_second_equation,
           "E3": printed_third_equation}

_SYMBOLS = (R, l, h, eps, m1, m2, m3, m4, I1, I2, I3, I4, I5, I6, I7, I8, g,
            al, ps, th, mu, ad, pd, td, md, chd, cad, add, pdd, v, vd, xd, yd)


def _random_points(n: int = 6) -> list[tuple[float, ...]]:
    """Random parameters and states (angles within +-1 rad, rates within +-2 rad/s, v in 1..6 m/s)."""
    rng = np.random.default_rng(7)
    points = []
    for _ in range(n):
        geometry = [rng.uniform(0.2, 0.5), rng.uniform(0.8, 1.3), rng.uniform(0.1, 0.8),
                    rng.uniform(-0.5, 0.5)]
        masses = list(rng.uniform(1.0, 90.0, 4))
        inertias = list(rng.uniform(0.01, 10.0, 8))
        state = list(rng.uniform(-1.0, 1.0, 4)) + list(rng.uniform(-2.0, 2.0, 8))
        speeds = [rng.uniform(1.0, 6.0), rng.uniform(-2.0, 2.0), rng.uniform(-6.0, 6.0),
                  rng.uniform(-6.0, 6.0)]
        points.append(tuple(geometry + masses + inertias + [9.81] + state + speeds))
    return points


POINTS = _random_points()


def _mismatch(a: sm.Expr, b: sm.Expr) -> float:
    """max |a - b| / max |b| over the random points."""
    fa = sm.lambdify(_SYMBOLS, a, "math")
    fb = sm.lambdify(_SYMBOLS, b, "math")
    va = np.array([fa(*p) for p in POINTS], dtype=float)
    vb = np.array([fb(*p) for p in POINTS], dtype=float)
    return float(np.abs(va - vb).max() / np.abs(vb).max())


@pytest.mark.parametrize("name", PRINTED)
def test_printed_formula_differs_from_derivation(name, derived):
    assert _mismatch(PRINTED[name]().printed(), derived[name]) > 1e-6


@pytest.mark.parametrize("name", PRINTED)
def test_corrected_formula_equals_derivation(name, derived):
    assert _mismatch(PRINTED[name]().corrected(), derived[name]) < 1e-12


@pytest.mark.parametrize(("name", "erratum"), [(n, e) for n, f in PRINTED.items()
                                               for e in f().errata])
def test_each_erratum_is_needed(name, erratum, derived):
    """With every correction but this one, the formula still differs from the derivation."""
    assert _mismatch(PRINTED[name]().corrected(skip=erratum), derived[name]) > 1e-6


def test_corrected_formulas_exactly_equal_derivation_symbolically(derived):
    """The same as the numerical check, exactly (canonical trigonometric polynomials)."""
    for name in ("L8", "Lc", "E1", "E2", "E3"):
        diff = sm.expand(PRINTED[name]().corrected() - derived[name])
        assert derivation.canonical_trig(diff) == 0, name


def test_first_equation_errata_1_5_6_come_from_the_printed_lc():
    """The roll equation of the printed L_c (Lc-3 repaired) is the printed E1 with only E1-2..4 fixed.

    So E1-1, E1-5 and E1-6 are Lc-1, Lc-2 and Lc-4 carried over, while E1-2,
    E1-3 and E1-4 are errors of their own.  (No curvature term enters the roll
    equation: B^b with alpha as an index vanishes.)
    """
    lc = printed_constrained_lagrangian()
    lc_printed = _replace(**{"(D + m4 h l) ...": v / l * (D + m4 * h * l) * ad * tp * ca})(lc.terms)
    lc_printed = sum(lc_printed.values(), sm.S.Zero)
    # d/dt with v_r as a coordinate rate: chi' = v / R, chi'' = v' / R
    to_chi = {v: R * chd}
    lc_chi = lc_printed.subs(to_chi)
    roll_equation = derivation.time_derivative(sm.diff(lc_chi, ad)) - sm.diff(lc_chi, al)
    roll_equation = derivation.to_forward_speed(roll_equation)
    e1 = printed_first_equation()
    keep = {"E1-2 (I6 - I5) -> (I5 - I6) in the v psi' bracket", "E1-3 2 m4 h^2 -> m4 h^2",
            "E1-4 signs of I1, I2, I5, I7, I8 reversed"}
    terms = dict(e1.terms)
    for name in keep:
        terms = e1.errata[name](terms)
    assert _mismatch(sum(terms.values(), sm.S.Zero), roll_equation) < 1e-12


def test_corrected_section8_lagrangian_at_zero_caster_gives_lc(derived):
    """The section 8 Lagrangian, corrected, at eps = 0 and mu = 0, with the constraints, is L_c."""
    lag8 = PRINTED["L8"]().corrected().subs({eps: 0, mu: 0, md: 0})
    on = {xd: v * sm.cos(th), yd: v * sm.sin(th), td: v / l * tp, cad: v / (R * cp_), chd: v / R}
    assert _mismatch(lag8.subs(on), derived["Lc"]) < 1e-12


def test_section8_constants(derived):
    """A, B, C, D as printed are the derived Lagrangian's coefficients."""
    lag = derived["L8"]
    zero = {th: 0, mu: 0, al: 0, ps: 0, eps: 0}
    assert sm.simplify(sm.diff(lag, xd, 2).subs(zero) - A) == 0  # total mass
    # pitching about the rear hub: B (plus the rear frame's I4)
    assert sm.simplify(sm.diff(lag, md, 2).subs(zero) - (B + I4)) == 0
    # potential: C g cos(alpha) sin(mu) and D: the alpha'-theta' coupling at mu = 0
    assert sm.simplify(sm.diff(lag, mu).subs({**zero, ad: 0, td: 0, md: 0, xd: 0, yd: 0}) - C * g) == 0
    coupling = sm.diff(lag, ad, td).subs({**zero, md: 0, xd: 0, yd: 0, pd: 0})
    assert sm.simplify(coupling - (D + m4 * h * l)) == 0


def test_steer_equation_has_only_front_assembly_inertias(derived):
    """The derived steer equation has no A, B, D, m4 h, I1..I4, I7 terms; the printed one has."""
    for p in (m1, m2, m3, m4, I1, I2, I3, I4, I7):
        assert derivation.canonical_trig(sm.diff(derived["E3"], p)) == 0, p
    block = PRINTED["E3"]().terms["rear-body block"]
    # I1 appears once in the printed block, so no reading of its brackets removes it
    assert sm.diff(block, I1) == -2 * v**2 / l**2 * ca**2 / cp_**2


@pytest.mark.parametrize("mass", [m2, m4])
def test_printed_steer_block_doubles_the_lagrangian_terms(mass):
    """The block's v alpha' terms (D and m4 h) are twice those of -dL_c/dpsi.

    In the correct equation they cancel against the curvature term
    -p_theta B^theta_{psi v} v_r; the printed block has them doubled, as if
    that term had been added with the opposite sign.
    """
    minus_dlc = -sm.diff(derivation.to_forward_speed(derivation.constrained_lagrangian()), ps)
    block = PRINTED["E3"]().terms["rear-body block"]
    coeff_printed = sm.Poly(sm.expand(sm.diff(block, mass)), ad).coeff_monomial(ad)
    coeff_lc = sm.Poly(sm.expand(sm.diff(minus_dlc, mass)), ad).coeff_monomial(ad)
    assert coeff_lc != 0
    assert derivation.canonical_trig(coeff_printed - 2 * coeff_lc) == 0


def test_steer_equation_compact_form(derived):
    """The steer equation of docs/seed-errata.md, section 5, in its compact form, is the derived one."""
    compact = ((I5 + I8) * (pdd + vd / l * tp * ca + v * pd * ca / (l * cp_**2))
               + (I5 - I6) * ad**2 * sp_ * cp_
               - v * ad / l * sa * tp * (2 * (I5 - I6) * cp_**2 + I6 + I8) - I6 * ad * v / R
               - (I5 - I6) * v**2 / l**2 * sa**2 * sp_**3 / cp_ - I6 * v**2 / (R * l) * sa * tp**2)
    assert derivation.canonical_trig(sm.expand(compact - derived["E3"])) == 0


def test_printed_kinematics_sections_3_and_6():
    """Found in passing: (1) and (4) are right; (2) and omega_3S each have one sign or symbol wrong."""
    rot = derivation.rotations()
    se, ce, sm_, cm, st, ct = sm.sin(eps), sm.cos(eps), sm.sin(mu), sm.cos(mu), sm.sin(th), sm.cos(th)
    printed_r1 = sm.Matrix([[ct, st, 0], [-ca * st, ca * ct, -sa], [-sa * st, sa * ct, ca]])
    printed_r2 = sm.Matrix([[cm * ct + sm_ * sa * st, cm * st - sm_ * sa * ct, -sm_ * ca],
                            [-ca * st, ca * ct, -sm_ * ca],  # printed; R1's row is (.., .., -sin alpha)
                            [sm_ * ct - cm * sa * st, sm_ * st + cm * sa * ct, cm * ca]])
    printed_r3 = sm.Matrix([
        [cp_ * (ce * ct - se * sa * st) - sp_ * ca * st, cp_ * (ce * st + se * sa * ct) + sp_ * ca * ct,
         se * cp_ * ca - sp_ * sa],
        [sp_ * (se * sa * st - ce * ct) - cp_ * ca * st, -sp_ * (ce * st + se * sa * ct) + cp_ * ca * ct,
         -se * sp_ * ca - cp_ * sa],
        [-se * ct - ce * sa * st, -se * st + ce * sa * ct, ce * ca]])
    assert sm.simplify(rot["R1"] - printed_r1) == sm.zeros(3, 3)
    assert sm.simplify(rot["R3"] - printed_r3) == sm.zeros(3, 3)
    diff_r2 = sm.simplify(rot["R2"] - printed_r2)
    assert diff_r2[1, 2] == -sa + sm_ * ca
    assert [diff_r2[i, j] for i in range(3) for j in range(3) if (i, j) != (1, 2)] == [0] * 8
    omega = derivation.angular_velocities()
    printed_omega2 = sm.Matrix([-ad * cm - td * ca * sm_, md - td * sa, td * ca * cm - ad * sm_])
    printed_omega3 = sm.Matrix([-ad * ce * cp_ + td * (se * cp_ * ca - sp_ * sa),
                                -ad * ce * sp_ - td * (se * sp_ * ca + cp_ * sa),
                                td * ce * ca + ad * se + pd])
    assert sm.simplify(omega["rear_frame"] - printed_omega2) == sm.zeros(3, 1)
    diff_omega3 = sm.simplify(omega["front_frame"] - printed_omega3)
    assert list(diff_omega3) == [0, 2 * ad * ce * sp_, 0]  # the sign of alpha' cos(eps) sin(psi)


def test_connection_and_curvature():
    """The printed A and B (base velocities (alpha', v_r, psi'), fibre (theta', v_perp, chi_a'))."""
    conn = derivation.connection()  # rows x, y, theta, chi_a; columns alpha, chi, psi
    # the paper's fibre rows: theta, v_perp = x' sin(theta) - y' cos(theta), chi_a; per unit v_r
    rows = {
        "theta": conn[2, :],
        "v_perp": sm.sin(th) * conn[0, :] - sm.cos(th) * conn[1, :],
        "chi_a": conn[3, :],
    }
    printed_a = sm.Matrix([[0, -tp / l, 0], [0, 0, 0], [0, -1 / (R * cp_), 0]])
    derived_a = sm.Matrix([[rows[k][0], rows[k][1] / R, rows[k][2]]
                           for k in ("theta", "v_perp", "chi_a")])
    assert sm.simplify(derived_a - printed_a) == sm.zeros(3, 3)
    # v_r = R chi' (the v_r row of the constraints)
    assert sm.simplify(sm.cos(th) * conn[0, 1] + sm.sin(th) * conn[1, 1]) == -R
    curv = derivation.curvature()  # [fibre, base, base]
    printed_b = {(0, 1, 2): -1 / (l * cp_**2), (0, 2, 1): 1 / (l * cp_**2),
                 (2, 1, 2): -sp_ / (R * cp_**2), (2, 2, 1): sp_ / (R * cp_**2)}
    fibre = {0: 2, 2: 3}  # paper's theta, chi_a -> derivation's fibre index
    for b in (0, 2):
        for i in range(3):
            for j in range(3):
                scale = (1 / R if 1 in (i, j) else 1)  # chi -> v_r in the base
                value = sm.simplify(curv[fibre[b], i, j] * scale)
                assert sm.simplify(value - printed_b.get((b, i, j), 0)) == 0, (b, i, j)
    # the x and y rows (hence v_perp) vanish, so the paper's reduced form is the full one
    for b in (0, 1):
        for i in range(3):
            for j in range(3):
                assert curv[b, i, j] == 0


def test_curvature_form_equals_lagrange_dalembert():
    """The nonholonomic Lagrange equations (curvature form) equal the Lagrange-d'Alembert principle."""
    for a, b in zip(derivation.nonholonomic_residuals(), derivation.dalembert_residuals()):
        assert derivation.canonical_trig(sm.expand(a - b)) == 0


def test_equations_of_motion_match_residuals():
    eq = derivation.equations_of_motion()
    res = derivation.nonholonomic_residuals()
    assert sm.simplify(eq.mass_matrix - eq.mass_matrix.T) == sm.zeros(3, 3)
    for i in range(3):
        lhs = sum(eq.mass_matrix[i, j] * derivation.BASE_ACCELERATIONS[j] for j in range(3))
        assert derivation.canonical_trig(sm.expand(res[i] - (lhs - eq.forcing[i]))) == 0
