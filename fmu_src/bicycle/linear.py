"""Linearization of the nonlinear model about upright, straight running.

The canonical matrices of Meijaard et al. (2007),

    M q'' + v C1 q' + (g K0 + v^2 K2) q = f,   q = (roll, steer),
    f = (roll torque, steer torque),

are obtained here by differentiating the *nonlinear* equations of
:mod:`bicycle.eom` at the upright equilibrium, not from Meijaard's closed-form
expressions (``tests/meijaard_closed_form.py`` has those, as an independent
check).  The derivatives are complex-step derivatives, exact to rounding
error: the generated code is evaluated in complex arithmetic with a
perturbation ``1e-30 i`` (Squire and Trapp, SIAM Review 40 (1998) 110-112).

With the accelerations ``a(q, q', T)`` of the nonlinear model at speed v:
``M^-1 = da/dT``, ``g K0 + v^2 K2 = -M da/dq``, ``v C1 = -M da/dq'``.
Evaluating at v = 0 and v = 1 with g = 1 separates K0, K2 and C1 exactly.

Only numpy and the standard library are needed (the rider FMU uses this
module at run time).
"""

from __future__ import annotations

import cmath
import importlib.util
import math
import warnings
from functools import lru_cache
from types import ModuleType

import numpy as np

from .eom import Whipple
from .parameters import BenchmarkParameters, InertiaWarning

__all__ = [
    "canonical_from_jacobians",
    "canonical_matrices",
    "capsize_speed",
    "complex_module",
    "eigenvalues",
    "state_space",
    "weave_speed",
]

_H = 1e-30


@lru_cache(maxsize=4)
def complex_module(name: str) -> ModuleType:
    """A private copy of the generated module ``name`` whose sin, cos and sqrt are cmath's."""
    full = f"{__package__}.{name}"
    spec = importlib.util.find_spec(full)
    if spec is None or spec.loader is None:  # pragma: no cover - packaging error
        msg = f"{full} not found"
        raise ImportError(msg)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.sin, module.cos, module.sqrt = cmath.sin, cmath.cos, cmath.sqrt
    return module


def _lateral_jacobian(wh: Whipple, v: float) -> np.ndarray:
    """d(roll acc, steer acc)/d(roll, steer, roll rate, steer rate, roll torque, steer torque)."""
    u_rear = v / wh.rR  # upright: pitch rate zero, so speed = rR * u_rear
    jac = np.zeros((2, 6))
    for j in range(6):
        x = [0.0] * 6
        x[j] = complex(0.0, _H)
        roll, steer, u_roll, u_steer, t_roll, t_steer = x
        pitch = wh.pitch(roll, steer)
        _, du = wh.accelerations(roll, pitch, steer, u_roll, u_steer, u_rear,
                                 (t_steer, t_roll, 0.0, 0.0))
        jac[0, j] = du[0].imag / _H
        jac[1, j] = du[1].imag / _H
    return jac


def canonical_matrices(params: BenchmarkParameters) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray, np.ndarray]:
    """Meijaard's (M, C1, K0, K2) from the linearized nonlinear model.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.

    Returns
    -------
    M, C1, K0, K2 : ndarray, shape (2, 2)
        Mass, velocity-damping, gravity-stiffness and velocity-squared
        stiffness matrices for q = (roll, steer) (the paper's signs, left
        positive; the matrices equal Meijaard's).
    """
    with warnings.catch_warnings():  # the set was validated (and warned about) when it was made
        warnings.simplefilter("ignore", InertiaWarning)
        unit_gravity = params.replace(g=1.0)
    wh = Whipple(unit_gravity, complex_module("_whipple_generated"))
    return canonical_from_jacobians(_lateral_jacobian(wh, 0.0), _lateral_jacobian(wh, 1.0))


def canonical_from_jacobians(j0: np.ndarray, j1: np.ndarray) -> tuple[np.ndarray, ...]:
    """(M, C1, K0, K2) from the lateral Jacobians at v = 0 and v = 1 (with g = 1).

    ``j`` is d(roll acc, steer acc)/d(roll, steer, roll rate, steer rate,
    roll torque, steer torque): ``M^-1`` is its torque block, ``g K0 + v^2
    K2 = -M`` times its angle block, ``v C1 = -M`` times its rate block.
    """
    mass = np.linalg.inv(j1[:, 4:6])
    k0 = -mass @ j0[:, 0:2]
    k2 = -mass @ j1[:, 0:2] - k0
    c1 = -mass @ j1[:, 2:4]
    mass = 0.5 * (mass + mass.T)  # symmetric by theory; remove rounding asymmetry
    return mass, c1, k0, k2


def state_space(params: BenchmarkParameters, v: float) -> tuple[np.ndarray, np.ndarray]:
    """State matrices (A, B) for x = (roll, steer, roll rate, steer rate), u = (roll torque, steer torque)."""
    mass, c1, k0, k2 = canonical_matrices(params)
    minv = np.linalg.inv(mass)
    a = np.zeros((4, 4))
    a[0:2, 2:4] = np.eye(2)
    a[2:4, 0:2] = -minv @ (params.g * k0 + v * v * k2)
    a[2:4, 2:4] = -minv @ (v * c1)
    b = np.zeros((4, 2))
    b[2:4, :] = minv
    return a, b


def _eigenvalues(matrices: tuple[np.ndarray, ...], g: float, v: float) -> np.ndarray:
    mass, c1, k0, k2 = matrices
    minv = np.linalg.inv(mass)
    a = np.zeros((4, 4))
    a[0:2, 2:4] = np.eye(2)
    a[2:4, 0:2] = -minv @ (g * k0 + v * v * k2)
    a[2:4, 2:4] = -minv @ (v * c1)
    ev = np.linalg.eigvals(a)
    return ev[np.argsort(-ev.real, kind="stable")]


def eigenvalues(params: BenchmarkParameters, v: float) -> np.ndarray:
    """The four eigenvalues [1/s] of the linearized bicycle at speed v, by decreasing real part."""
    return _eigenvalues(canonical_matrices(params), params.g, v)


def _bisect(f, a: float, b: float, tol: float = 1e-14) -> float:  # noqa: ANN001
    fa = f(a)
    for _ in range(200):
        m = 0.5 * (a + b)
        if b - a <= tol * max(1.0, abs(m)):
            break
        fm = f(m)
        if (fm > 0.0) == (fa > 0.0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def _weave_real(matrices: tuple[np.ndarray, ...], g: float, v: float) -> float:
    """Largest real part among the oscillatory eigenvalues (NaN if none)."""
    ev = _eigenvalues(matrices, g, v)
    osc = ev[np.abs(ev.imag) > 1e-9]
    return float(osc.real.max()) if osc.size else math.nan


def weave_speed(params: BenchmarkParameters, v_max: float = 30.0, dv: float = 0.05) -> float:
    """Lowest speed [m/s] at which the weave mode becomes stable (its real part crosses zero).

    Raises
    ------
    ValueError
        If the weave mode does not turn stable below ``v_max``.
    """
    matrices = canonical_matrices(params)
    g = params.g
    v_prev, r_prev = dv, _weave_real(matrices, g, dv)
    v = dv
    while v < v_max:
        v += dv
        r = _weave_real(matrices, g, v)
        if r_prev > 0.0 and r <= 0.0 and not math.isnan(r):
            return _bisect(lambda s: _weave_real(matrices, g, s), v_prev, v)
        v_prev, r_prev = v, r
    msg = f"the weave mode of this bicycle does not become stable below {v_max} m/s"
    raise ValueError(msg)


def capsize_speed(params: BenchmarkParameters, v_max: float = 30.0, dv: float = 0.05) -> float:
    """Speed [m/s] above the weave speed at which the capsize mode turns unstable.

    A real eigenvalue crosses zero where ``det(g K0 + v^2 K2) = 0``.

    Raises
    ------
    ValueError
        If no such speed lies between the weave speed and ``v_max``.
    """
    _, _, k0, k2 = canonical_matrices(params)
    g = params.g

    def det(v: float) -> float:
        return float(np.linalg.det(g * k0 + v * v * k2))

    v = weave_speed(params, v_max, dv)
    d_prev = det(v)
    while v < v_max:
        v_next = v + dv
        d = det(v_next)
        if (d > 0.0) != (d_prev > 0.0):
            return _bisect(det, v, v_next)
        v, d_prev = v_next, d
    msg = f"the capsize mode of this bicycle does not turn unstable below {v_max} m/s"
    raise ValueError(msg)
