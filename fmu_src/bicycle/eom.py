"""Numerical evaluation of the nonlinear Whipple equations (hand-written part).

The generated module ``_whipple_generated`` gives, for the generalized speeds
``u = (roll rate, steer rate, rear wheel rate | yaw rate, pitch rate, front
wheel rate)`` (independent | dependent), Kane's mass matrix ``M`` and forcing
``F`` without the front-contact constraints, the constraint matrix ``A``
(``A u = 0``: the material point of the front wheel at the contact is at
rest) and ``A' u``.  This module imposes the constraints numerically:

* dependent speeds ``u_d = C u_i`` with ``C = -A_d^-1 A_i``;
* dependent accelerations ``u_d' = C u_i' + b`` with ``b = -A_d^-1 (A' u)``;
* Kane's nonholonomic equations ``T^T (F - M u') = 0`` with ``T = [I; C]``:
  ``(T^T M T) u_i' = T^T F - (M_id + C^T M_dd) b``.

Pitch is a dependent coordinate: :meth:`Whipple.pitch` solves the holonomic
constraint (front contact on the ground) by Newton's method to machine
precision.  Everything here is plain arithmetic on Python numbers, so the same
code runs on complex numbers (``bicycle.linear`` uses that for complex-step
differentiation).

With ``backend="native"`` (the default where the native kernel is built, see
``bicycle.native``) :meth:`Whipple.pitch` and :meth:`Whipple.accelerations`
run the same algorithm in C on floats.
"""

from __future__ import annotations

import ctypes
import math
from types import ModuleType
from typing import Any

from . import _whipple_generated, native
from .parameters import BenchmarkParameters

__all__ = ["PitchError", "Whipple"]

_PITCH_TOL = 1e-15
_PITCH_MAX_ITER = 50
# the holonomic constraint is a height [m]: a residual this small is rounding (near a fold of
# the solution, where its slope is small, the Newton steps stall above _PITCH_TOL)
_PITCH_RESIDUAL = 1e-14
# Newton steps that no longer halve once below this (relative) size are rounding noise: the
# solution is as good as the residual's rounding allows (a nearly horizontal steer axis near
# the ground makes that noise exceed _PITCH_RESIDUAL)
_PITCH_STALL = 1e-10


class PitchError(ArithmeticError):
    """The holonomic constraint has no solution near the guess (the bicycle cannot stand so)."""


def _inverse3(a00: Any, a01: Any, a02: Any, a10: Any, a11: Any, a12: Any,
              a20: Any, a21: Any, a22: Any) -> tuple[Any, ...]:
    """Inverse of a 3 x 3 matrix (row-major in, row-major out) by cofactors."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    if det == 0:
        msg = "singular 3 x 3 matrix"
        raise ZeroDivisionError(msg)
    r = 1.0 / det
    return (c00 * r, (a02 * a21 - a01 * a22) * r, (a01 * a12 - a02 * a11) * r,
            c01 * r, (a00 * a22 - a02 * a20) * r, (a02 * a10 - a00 * a12) * r,
            c02 * r, (a01 * a20 - a00 * a21) * r, (a00 * a11 - a01 * a10) * r)


def _det3(a00: Any, a01: Any, a02: Any, a10: Any, a11: Any, a12: Any,
          a20: Any, a21: Any, a22: Any) -> Any:
    """Determinant of a 3 x 3 matrix (row-major), by the cofactors of :func:`_inverse3`."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    return a00 * c00 + a01 * c01 + a02 * c02


class Whipple:
    """The nonlinear Whipple bicycle for one parameter set.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    generated : module, optional
        The generated code (a copy with complex math functions for
        complex-step differentiation); default the float module.
    backend : {"native", "python", None}
        Where :meth:`pitch` and :meth:`accelerations` run; None: the default
        of ``bicycle.native.resolve_backend``.  Another ``generated`` module
        always runs in Python.
    """

    def __init__(self, params: BenchmarkParameters, generated: ModuleType = _whipple_generated,
                 backend: str | None = None) -> None:
        self.params = params
        self.gen = generated
        self.k = generated.constants(params.as_tuple())
        self.rR = params.rR
        self.backend = native.resolve_backend(backend) if generated is _whipple_generated else "python"
        if self.backend == "native":
            self._lib = native.library()
            self.model = native.Model()
            self._lib.bk_model_init(ctypes.byref(self.model), native.doubles(params.as_tuple(),
                                                                             native.N_PARAMETERS))
            self._out, self._du = (ctypes.c_double * 6)(), (ctypes.c_double * 6)()
        try:
            self.det_upright = self.constraint_det(0.0, self.pitch(0.0, 0.0), 0.0)
        except PitchError:
            self.det_upright = math.nan  # the front wheel cannot touch the ground upright

    # -- configuration --------------------------------------------------------
    def holonomic(self, roll: Any, pitch: Any, steer: Any) -> Any:
        """Height of the front contact point above the ground [m] (zero when consistent)."""
        return self.gen.holonomic(roll, pitch, steer, self.k)[0]

    def pitch(self, roll: Any, steer: Any, guess: Any = 0.0) -> Any:
        """Pitch that puts the front wheel on the ground, by Newton's method.

        Raises
        ------
        PitchError
            If Newton's method does not converge from ``guess`` nor from 0.
        """
        if self.backend == "native" and type(roll) is float and type(steer) is float:
            out = self._out
            if self._lib.bk_pitch(ctypes.byref(self.model), roll, steer, float(guess), out) == native.OK:
                return out[0]
            msg = f"no pitch puts the front wheel on the ground at roll = {roll!r}, steer = {steer!r}"
            raise PitchError(msg)
        for start in (guess, 0.0):
            mu, previous = start, math.inf
            for _ in range(_PITCH_MAX_ITER):
                f, df = self.gen.holonomic(roll, mu, steer, self.k)
                if df == 0:
                    break
                if abs(f) <= _PITCH_RESIDUAL:  # on the ground to rounding: one last step
                    return mu - f / df
                step = f / df
                mu -= step
                if abs(step) <= _PITCH_TOL * (1.0 + abs(mu)):
                    f, df = self.gen.holonomic(roll, mu, steer, self.k)
                    return mu - f / df
                if abs(step) <= _PITCH_STALL * (1.0 + abs(mu)) and abs(step) > 0.5 * previous:
                    return mu  # stalled at the rounding level
                previous = abs(step)
            if start == 0.0:
                break
        msg = f"no pitch puts the front wheel on the ground at roll = {roll!r}, steer = {steer!r}"
        raise PitchError(msg)

    # -- speeds ---------------------------------------------------------------
    def constraint_det(self, roll: Any, pitch: Any, steer: Any) -> Any:
        """Determinant of A_d, the block of the rolling constraints that gives the dependent speeds.

        The yaw rate, pitch rate and front wheel rate are A_d^-1 times the
        independent speeds' terms; where det A_d = 0 the constraints demand
        unbounded speeds (the front wheel folded under the frame, or the
        pitch solution at a fold).  It changes sign there.
        """
        a = self.gen.constraint(roll, pitch, steer, self.k)
        return _det3(a[3], a[4], a[5], a[9], a[10], a[11], a[15], a[16], a[17])

    def singularity_measure(self, roll: float, steer: float) -> float:
        """The ratio det A_d / det A_d upright (pitch solved): 1 upright, 0 where singular.

        Raises
        ------
        PitchError
            If no pitch puts the front wheel on the ground there.
        """
        if self.backend == "native":
            out = self._out
            if self._lib.bk_singularity_measure(ctypes.byref(self.model), roll, steer, out) == native.OK:
                return out[0]
            msg = f"no pitch puts the front wheel on the ground at roll = {roll!r}, steer = {steer!r}"
            raise PitchError(msg)
        return self.constraint_det(roll, self.pitch(roll, steer), steer) / self.det_upright

    def _speed_map(self, roll: Any, pitch: Any, steer: Any) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """``A_d^-1`` and ``C = -A_d^-1 A_i`` (both row-major 3 x 3)."""
        (a0, a1, a2, a3, a4, a5, b0, b1, b2, b3, b4, b5,
         c0, c1, c2, c3, c4, c5) = self.gen.constraint(roll, pitch, steer, self.k)
        i00, i01, i02, i10, i11, i12, i20, i21, i22 = inv = _inverse3(
            a3, a4, a5, b3, b4, b5, c3, c4, c5)
        return inv, (
            -(i00 * a0 + i01 * b0 + i02 * c0), -(i00 * a1 + i01 * b1 + i02 * c1),
            -(i00 * a2 + i01 * b2 + i02 * c2),
            -(i10 * a0 + i11 * b0 + i12 * c0), -(i10 * a1 + i11 * b1 + i12 * c1),
            -(i10 * a2 + i11 * b2 + i12 * c2),
            -(i20 * a0 + i21 * b0 + i22 * c0), -(i20 * a1 + i21 * b1 + i22 * c1),
            -(i20 * a2 + i21 * b2 + i22 * c2))

    def dependent_speeds(self, roll: Any, pitch: Any, steer: Any,
                         u_roll: Any, u_steer: Any, u_rear: Any) -> tuple[Any, Any, Any]:
        """Yaw rate, pitch rate and front wheel rate that keep the front wheel rolling."""
        _, (c00, c01, c02, c10, c11, c12, c20, c21, c22) = self._speed_map(roll, pitch, steer)
        return (c00 * u_roll + c01 * u_steer + c02 * u_rear,
                c10 * u_roll + c11 * u_steer + c12 * u_rear,
                c20 * u_roll + c21 * u_steer + c22 * u_rear)

    def pitch_rate_coefficients(self, roll: Any, pitch: Any, steer: Any) -> tuple[Any, Any, Any]:
        """Pitch rate per unit (roll rate, steer rate, rear wheel rate)."""
        c = self._speed_map(roll, pitch, steer)[1]
        return c[3], c[4], c[5]

    def rear_contact_speed(self, u_rear: Any, u_pitch: Any) -> Any:
        """Forward speed of the rear contact point, ``rR (rear wheel rate + pitch rate)``."""
        return self.rR * (u_rear + u_pitch)

    # -- dynamics -------------------------------------------------------------
    def accelerations(self, roll: Any, pitch: Any, steer: Any,
                      u_roll: Any, u_steer: Any, u_rear: Any,
                      inputs: tuple[Any, Any, Any, Any] = (0.0, 0.0, 0.0, 0.0),
                      ) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """All six speeds and their time derivatives.

        Parameters
        ----------
        roll, pitch, steer : float
            Configuration [rad]; ``pitch`` must satisfy the holonomic constraint.
        u_roll, u_steer, u_rear : float
            Independent speeds: roll rate, steer rate, rear wheel rate [rad/s].
        inputs : tuple of 4 floats
            Steer torque, roll torque, drive torque [N m], lateral force [N].

        Returns
        -------
        u : tuple of 6
            (roll rate, steer rate, rear wheel rate, yaw rate, pitch rate, front wheel rate).
        du : tuple of 6
            Their time derivatives.
        """
        if self.backend == "native" and all(type(v) is float for v in (roll, pitch, steer, u_roll, u_steer,
                                                                          u_rear)):
            return self._native_accelerations(roll, pitch, steer, u_roll, u_steer, u_rear, inputs)
        inv, (c00, c01, c02, c10, c11, c12, c20, c21, c22) = self._speed_map(roll, pitch, steer)
        v0 = c00 * u_roll + c01 * u_steer + c02 * u_rear
        v1 = c10 * u_roll + c11 * u_steer + c12 * u_rear
        v2 = c20 * u_roll + c21 * u_steer + c22 * u_rear
        t_steer, t_roll, t_drive, f_lat = inputs
        (e0, e1, e2,
         m00, m01, m02, m03, m04, m05, m11, m12, m13, m14, m15, m22, m23, m24, m25,
         m33, m34, m35, m44, m45, m55,
         f0, f1, f2, f3, f4, f5) = self.gen.dynamics(
            roll, pitch, steer, u_roll, u_steer, u_rear, v0, v1, v2,
            t_steer, t_roll, t_drive, f_lat, self.k)
        i00, i01, i02, i10, i11, i12, i20, i21, i22 = inv
        # b = -A_d^-1 (A' u): dependent accelerations at zero independent ones
        b0 = -(i00 * e0 + i01 * e1 + i02 * e2)
        b1 = -(i10 * e0 + i11 * e1 + i12 * e2)
        b2 = -(i20 * e0 + i21 * e1 + i22 * e2)
        # P = M_dd C and Q = M_id C (rows of M_id: independent i, columns dependent r)
        p00 = m33 * c00 + m34 * c10 + m35 * c20
        p01 = m33 * c01 + m34 * c11 + m35 * c21
        p02 = m33 * c02 + m34 * c12 + m35 * c22
        p10 = m34 * c00 + m44 * c10 + m45 * c20
        p11 = m34 * c01 + m44 * c11 + m45 * c21
        p12 = m34 * c02 + m44 * c12 + m45 * c22
        p20 = m35 * c00 + m45 * c10 + m55 * c20
        p21 = m35 * c01 + m45 * c11 + m55 * c21
        p22 = m35 * c02 + m45 * c12 + m55 * c22
        q00 = m03 * c00 + m04 * c10 + m05 * c20
        q01 = m03 * c01 + m04 * c11 + m05 * c21
        q02 = m03 * c02 + m04 * c12 + m05 * c22
        q10 = m13 * c00 + m14 * c10 + m15 * c20
        q11 = m13 * c01 + m14 * c11 + m15 * c21
        q12 = m13 * c02 + m14 * c12 + m15 * c22
        q20 = m23 * c00 + m24 * c10 + m25 * c20
        q21 = m23 * c01 + m24 * c11 + m25 * c21
        q22 = m23 * c02 + m24 * c12 + m25 * c22
        # reduced mass matrix M_ii + Q + Q^T + C^T P (symmetric)
        r00 = m00 + 2.0 * q00 + c00 * p00 + c10 * p10 + c20 * p20
        r01 = m01 + q01 + q10 + c00 * p01 + c10 * p11 + c20 * p21
        r02 = m02 + q02 + q20 + c00 * p02 + c10 * p12 + c20 * p22
        r11 = m11 + 2.0 * q11 + c01 * p01 + c11 * p11 + c21 * p21
        r12 = m12 + q12 + q21 + c01 * p02 + c11 * p12 + c21 * p22
        r22 = m22 + 2.0 * q22 + c02 * p02 + c12 * p12 + c22 * p22
        # reduced forcing F_i + C^T F_d - (M_id + C^T M_dd) b
        g0 = f3 - (m33 * b0 + m34 * b1 + m35 * b2)
        g1 = f4 - (m34 * b0 + m44 * b1 + m45 * b2)
        g2 = f5 - (m35 * b0 + m45 * b1 + m55 * b2)
        h0 = f0 - (m03 * b0 + m04 * b1 + m05 * b2) + c00 * g0 + c10 * g1 + c20 * g2
        h1 = f1 - (m13 * b0 + m14 * b1 + m15 * b2) + c01 * g0 + c11 * g1 + c21 * g2
        h2 = f2 - (m23 * b0 + m24 * b1 + m25 * b2) + c02 * g0 + c12 * g1 + c22 * g2
        n00, n01, n02, n10, n11, n12, n20, n21, n22 = _inverse3(
            r00, r01, r02, r01, r11, r12, r02, r12, r22)
        d0 = n00 * h0 + n01 * h1 + n02 * h2
        d1 = n10 * h0 + n11 * h1 + n12 * h2
        d2 = n20 * h0 + n21 * h1 + n22 * h2
        return ((u_roll, u_steer, u_rear, v0, v1, v2),
                (d0, d1, d2,
                 c00 * d0 + c01 * d1 + c02 * d2 + b0,
                 c10 * d0 + c11 * d1 + c12 * d2 + b1,
                 c20 * d0 + c21 * d1 + c22 * d2 + b2))

    def _native_accelerations(self, roll: float, pitch: float, steer: float, u_roll: float,
                              u_steer: float, u_rear: float, inputs: tuple[float, ...],
                              ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        u, du = self._out, self._du
        status = self._lib.bk_accelerations(ctypes.byref(self.model), roll, pitch, steer, u_roll, u_steer,
                                            u_rear, native.doubles(inputs, native.N_INPUTS), u, du)
        if status != native.OK:
            msg = "singular 3 x 3 matrix"
            raise ZeroDivisionError(msg)
        return tuple(u), tuple(du)

    def energy(self, roll: Any, pitch: Any, steer: Any, u: tuple[Any, ...]) -> tuple[Any, Any]:
        """Kinetic and potential energy [J] for the six speeds ``u``."""
        return self.gen.energy(roll, pitch, steer, *u, self.k)

    def front_contact(self, yaw: Any, roll: Any, pitch: Any, steer: Any) -> tuple[Any, Any]:
        """Front contact point (X, Y) relative to the rear contact point [m]."""
        return self.gen.front_contact(yaw, roll, pitch, steer, self.k)

    def mass_centres(self, yaw: Any, roll: Any, pitch: Any, steer: Any) -> tuple[Any, ...]:
        """Mass centres of rear wheel, rear frame, front frame, front wheel (12 values) [m]."""
        return self.gen.mass_centres(yaw, roll, pitch, steer, self.k)
