"""Kinematics of the bicycle: the paper's rotation matrices, pitch and front contact.

Rotation matrices are *alias* matrices, as in Frosali and Ricci (the paper,
section 3): the rows of a matrix are the body's unit vectors (i_S, j_S, k_S)
written in the inertial axes (X forward, Y left, Z up), so that the body
components of a vector v are ``R @ v``.  Composition reads right to left:
``rotation_y(mu) @ rotation_x(-roll) @ rotation_z(yaw)`` is yaw first, then
roll about the new forward axis, then pitch about the new lateral axis.

Two kinds of functions live here:

* the paper's own formulas, typos corrected (``docs/seed-errata.md``): the
  matrices (1), (2), (4), (5), the pitch of eq. (7) (:func:`pitch_eq7`) and
  the front contact of eqs. (8)-(9) (:func:`front_contact_eq8_9`).  They
  inherit the paper's two approximations: the front frame (4) does not pitch
  with the rear frame, and the front contact is taken along a fixed direction
  of the front frame (angle ``eps`` from the steering axis) instead of at the
  true lowest point of the leaned, steered wheel;
* the exact holonomic constraint of the Whipple model (:mod:`bicycle.eom`):
  :func:`pitch`, :func:`pitch_exact_paper`, :func:`front_contact`,
  :func:`front_contact_height`; and the Whipple model's points and axes in a
  configuration (:func:`body_points`: wheel centres, contact points, mass
  centres, the steer axis), to draw the bicycle to scale.

Pitch is measured in two ways (``docs/conventions.md``): the paper's ``mu``
from the horizontal (the direction of the rear-frame axis BC), and this
project's ``pitch`` from the nominal configuration; ``mu = pitch +
FrosaliRicciParameters.nominal_pitch``.  Each function says which it takes.

Functions accept scalars or numpy arrays (broadcast together); matrices come
back with shape ``broadcast_shape + (3, 3)``, scalar results as ``float`` for
scalar input.  Only numpy and the standard library are used.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .eom import Whipple
from .parameters import BenchmarkParameters, FrosaliRicciParameters

__all__ = [
    "BodyPoints",
    "angular_velocity_eq10",
    "auxiliary_angles",
    "auxiliary_rotation",
    "body_points",
    "front_contact",
    "front_contact_eq8_9",
    "front_contact_height",
    "front_frame_rotation",
    "pitch",
    "pitch_eq7",
    "pitch_exact_paper",
    "rear_frame_rotation",
    "rear_wheel_rotation",
    "rotation_x",
    "rotation_y",
    "rotation_z",
]

Scalar = float | NDArray[np.float64]


def _as_float(x: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(x, dtype=float)


def _out(x: ArrayLike) -> Scalar:
    """A 0-d result as a Python float, an array otherwise."""
    a = np.asarray(x, dtype=float)
    return float(a) if a.ndim == 0 else a


def _matrix(rows: list[list[ArrayLike]]) -> NDArray[np.float64]:
    """Stack a 3 x 3 nested list of broadcastable arrays into shape (..., 3, 3)."""
    flat = np.broadcast_arrays(*[_as_float(v) for row in rows for v in row])
    return np.stack(flat, axis=-1).reshape((*flat[0].shape, 3, 3))


# -- elementary rotations ----------------------------------------------------
def rotation_x(angle: ArrayLike) -> NDArray[np.float64]:
    """Alias rotation about the x axis.

    Parameters
    ----------
    angle : float or array_like
        Rotation angle [rad], right-hand rule about x.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``[[1, 0, 0], [0, c, s], [0, -s, c]]``: rows are the rotated axes in
        the original axes.
    """
    a = _as_float(angle)
    c, s = np.cos(a), np.sin(a)
    zero, one = np.zeros_like(a), np.ones_like(a)
    return _matrix([[one, zero, zero], [zero, c, s], [zero, -s, c]])


def rotation_y(angle: ArrayLike) -> NDArray[np.float64]:
    """Alias rotation about the y axis.

    Parameters
    ----------
    angle : float or array_like
        Rotation angle [rad], right-hand rule about y.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``[[c, 0, -s], [0, 1, 0], [s, 0, c]]``.
    """
    a = _as_float(angle)
    c, s = np.cos(a), np.sin(a)
    zero, one = np.zeros_like(a), np.ones_like(a)
    return _matrix([[c, zero, -s], [zero, one, zero], [s, zero, c]])


def rotation_z(angle: ArrayLike) -> NDArray[np.float64]:
    """Alias rotation about the z axis.

    Parameters
    ----------
    angle : float or array_like
        Rotation angle [rad], right-hand rule about z.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``[[c, s, 0], [-s, c, 0], [0, 0, 1]]``.
    """
    a = _as_float(angle)
    c, s = np.cos(a), np.sin(a)
    zero, one = np.zeros_like(a), np.ones_like(a)
    return _matrix([[c, s, zero], [-s, c, zero], [zero, zero, one]])


# -- the paper's body matrices -----------------------------------------------
def rear_wheel_rotation(yaw: ArrayLike, roll: ArrayLike) -> NDArray[np.float64]:
    """The paper's eq. (1): ``R1 = R_x(-roll) R_z(yaw)`` (rear wheel without its spin).

    Parameters
    ----------
    yaw, roll : float or array_like
        Yaw theta and roll alpha [rad] (roll positive leaning left).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rows: the rear wheel's forward, axle (left) and in-plane "up" axes.
    """
    return rotation_x(-_as_float(roll)) @ rotation_z(yaw)


def rear_frame_rotation(yaw: ArrayLike, roll: ArrayLike, pitch: ArrayLike) -> NDArray[np.float64]:
    """The paper's eq. (2), corrected: ``R2 = R_y(pitch) R1``.

    The paper prints ``-sin(mu) cos(alpha)`` as entry (2, 3); the product
    gives ``-sin(alpha)`` (``docs/seed-errata.md``).

    Parameters
    ----------
    yaw, roll : float or array_like
        Yaw and roll [rad].
    pitch : float or array_like
        Rotation about the lateral axis, positive front down [rad].  Pass the
        paper's mu (from the horizontal) for the frame of the axis BC, or this
        project's pitch (from the nominal configuration) for the Whipple
        model's rear frame; the two frames differ by ``R_y(nominal_pitch)``.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    return rotation_y(pitch) @ rear_wheel_rotation(yaw, roll)


def front_frame_rotation(yaw: ArrayLike, roll: ArrayLike, steer: ArrayLike, eps: ArrayLike,
                         pitch: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Front frame: the paper's eq. (4) for ``pitch = 0``, the exact frame otherwise.

    ``R3 = R_z(steer) R_y(-eps) R_y(pitch) R_x(-roll) R_z(yaw)``.  The paper
    leaves ``R_y(pitch)`` out: its steering axis does not pitch with the rear
    frame.  In the exact model the steering axis is fixed in the rear frame, so
    the front frame turns with the rear frame's pitch.

    Parameters
    ----------
    yaw, roll, steer : float or array_like
        Yaw, roll and steer [rad].
    eps : float or array_like
        Caster angle (steer-axis tilt, backward positive) [rad].
    pitch : float or array_like, optional
        Pitch of the steering axis away from its nominal tilt, i.e. this
        project's pitch (from the nominal configuration) [rad]; 0 gives the
        paper's eq. (4).  For equal wheels it equals the paper's mu.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Rows i3, j3, k3: the front frame's forward axis, the front wheel axle,
        the steering axis (pointing up).
    """
    return (rotation_z(steer) @ rotation_y(-_as_float(eps)) @ rotation_y(pitch)
            @ rear_wheel_rotation(yaw, roll))


def auxiliary_rotation(yaw_t: ArrayLike, roll_t: ArrayLike, pitch_t: ArrayLike) -> NDArray[np.float64]:
    """The paper's eq. (5): ``R~ = R_y(mu~) R_x(-alpha~) R_z(theta~)``.

    Parameters
    ----------
    yaw_t, roll_t, pitch_t : float or array_like
        The auxiliary angles theta~, alpha~, mu~ of the front wheel [rad].

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    return rear_frame_rotation(yaw_t, roll_t, pitch_t)


def auxiliary_angles(yaw: ArrayLike, roll: ArrayLike, steer: ArrayLike, eps: ArrayLike,
                     pitch: ArrayLike = 0.0) -> tuple[Scalar, Scalar, Scalar]:
    """The auxiliary angles theta~, alpha~, mu~ with ``R~ = R3`` (the paper's "nine relations").

    From the second row and the third column of the front frame matrix:
    ``sin alpha~ = -R3[1, 2]`` (= sin eps sin psi cos alpha + cos psi sin alpha
    for pitch 0), ``cos alpha~ sin theta~ = -R3[1, 0]``,
    ``cos alpha~ cos theta~ = R3[1, 1]``, ``cos alpha~ sin mu~ = -R3[0, 2]``,
    ``cos alpha~ cos mu~ = R3[2, 2]``, taking ``cos alpha~ > 0``.

    theta~ is the heading of the front wheel (its forward rolling direction
    on the ground is (cos theta~, sin theta~)), alpha~ its lean, and -mu~
    the angle, about the axle, from the steering axis to the line from the
    true contact point to the hub: the true hub-to-contact vector is
    ``F - E = -Rf (-sin alpha~ sin theta~, sin alpha~ cos theta~, cos alpha~)``.
    The paper's eqs. (6)-(9) use the fixed value mu~ = -eps instead.

    Parameters
    ----------
    yaw, roll, steer, eps, pitch : float or array_like
        As for :func:`front_frame_rotation`.

    Returns
    -------
    yaw_t, roll_t, pitch_t : float or ndarray
        theta~, alpha~, mu~ [rad].
    """
    m = front_frame_rotation(yaw, roll, steer, eps, pitch)
    roll_t = np.arcsin(np.clip(-m[..., 1, 2], -1.0, 1.0))
    yaw_t = np.arctan2(-m[..., 1, 0], m[..., 1, 1])
    pitch_t = np.arctan2(-m[..., 0, 2], m[..., 2, 2])
    return _out(yaw_t), _out(roll_t), _out(pitch_t)


def angular_velocity_eq10(rot: ArrayLike, rot_dot: ArrayLike) -> NDArray[np.float64]:
    """Body components of the angular velocity from an alias matrix and its rate (eq. (10)).

    ``omega = (dj/dt . k) i + (dk/dt . i) j + (di/dt . j) k`` with i, j, k the
    rows of ``rot``; the products are scalar products (the paper prints a
    wedge).

    Parameters
    ----------
    rot, rot_dot : array_like, shape (..., 3, 3)
        The alias matrix and its time derivative.

    Returns
    -------
    ndarray, shape (..., 3)
        Components of omega along the body axes (the rows of ``rot``).
    """
    r = _as_float(rot)
    rd = _as_float(rot_dot)
    i, j, k = r[..., 0, :], r[..., 1, :], r[..., 2, :]
    di, dj, dk = rd[..., 0, :], rd[..., 1, :], rd[..., 2, :]
    return np.stack([np.sum(dj * k, axis=-1), np.sum(dk * i, axis=-1), np.sum(di * j, axis=-1)], axis=-1)


# -- pitch ---------------------------------------------------------------------
def pitch_eq7(params: FrosaliRicciParameters, roll: ArrayLike, steer: ArrayLike) -> Scalar:
    """Pitch mu of the paper's eq. (7), measured from the horizontal like the paper's mu.

    ``sin mu = Rf/l (sin eps sin psi tan alpha - sin^2 eps cos psi - cos^2 eps)
    + d/l (sin eps cos psi - sin psi tan alpha - sin eps) + R/l``.

    Eq. (7) follows from the third component of the corrected eq. (6); it is
    exact at zero steer and approximate otherwise (second order in the angles
    for d != 0, fourth order for d = 0; see ``docs/seed-errata.md``).

    Parameters
    ----------
    params : FrosaliRicciParameters
        Uses R, Rf, l, d, eps.
    roll, steer : float or array_like
        Roll alpha and steer psi [rad], ``|alpha| < pi/2``.

    Returns
    -------
    float or ndarray
        mu [rad]; nan where the right-hand side leaves [-1, 1].
    """
    a, s = _as_float(roll), _as_float(steer)
    se, ce = np.sin(params.eps), np.cos(params.eps)
    ta, sp, cp = np.tan(a), np.sin(s), np.cos(s)
    sin_mu = (params.Rf / params.l * (se * sp * ta - se * se * cp - ce * ce)
              + params.d / params.l * (se * cp - sp * ta - se) + params.R / params.l)
    with np.errstate(invalid="ignore"):
        return _out(np.arcsin(sin_mu))


def _map(func: Callable[..., float], *args: ArrayLike) -> Scalar:
    """Apply a scalar function elementwise over broadcast arguments."""
    arrays = np.broadcast_arrays(*[_as_float(a) for a in args])
    out = np.empty(arrays[0].shape)
    for idx in np.ndindex(out.shape):
        out[idx] = func(*(float(a[idx]) for a in arrays))
    return _out(out)


def pitch(params: BenchmarkParameters, roll: ArrayLike, steer: ArrayLike, guess: ArrayLike = 0.0) -> Scalar:
    """Exact pitch (from the nominal configuration) that puts the front wheel on the ground.

    Newton's method on the holonomic constraint of :class:`bicycle.eom.Whipple`
    (front contact = true lowest point of the leaned, steered front wheel;
    steering axis fixed in the rear frame), to machine precision.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    roll, steer : float or array_like
        Roll and steer [rad].
    guess : float or array_like, optional
        Starting pitch for Newton's method [rad].

    Returns
    -------
    float or ndarray
        Pitch [rad], positive front down, zero in the nominal configuration.

    Raises
    ------
    bicycle.eom.PitchError
        Where the front wheel cannot reach the ground.
    """
    model = Whipple(params)
    return _map(model.pitch, roll, steer, guess)


def pitch_exact_paper(params: FrosaliRicciParameters, roll: ArrayLike, steer: ArrayLike) -> Scalar:
    """Exact pitch measured like the paper's mu (from the horizontal).

    ``pitch(params.to_benchmark(), roll, steer) + params.nominal_pitch``.

    Parameters
    ----------
    params : FrosaliRicciParameters
        The bicycle in the paper's notation.
    roll, steer : float or array_like
        Roll and steer [rad].

    Returns
    -------
    float or ndarray
        mu [rad].
    """
    return _out(_as_float(pitch(params.to_benchmark(), roll, steer)) + params.nominal_pitch)


# -- front contact ---------------------------------------------------------------
def front_contact_eq8_9(params: FrosaliRicciParameters, x: ArrayLike, y: ArrayLike, yaw: ArrayLike,
                        roll: ArrayLike, steer: ArrayLike, pitch: ArrayLike) -> tuple[Scalar, Scalar]:
    """Front contact point (z, w) of the paper's eqs. (8)-(9).

    The point F = C - (C - D) - (D - E) - (E - F) of the paper's geometry:
    C = B + l i2 on the steering axis, C - D = d tan(eps) k3,
    D - E = -d i3, E - F = Rf (sin eps i3 + cos eps k3), with i2 from eq. (2)
    and i3, k3 from eq. (4) (no pitch).  Wheel crown radius r = 0.

    Parameters
    ----------
    params : FrosaliRicciParameters
        Uses R, Rf, l, d, eps.
    x, y : float or array_like
        Rear contact point [m].
    yaw, roll, steer : float or array_like
        Yaw, roll, steer [rad].
    pitch : float or array_like
        The paper's mu (from the horizontal) [rad], e.g. :func:`pitch_eq7`.

    Returns
    -------
    z, w : float or ndarray
        Inertial X and Y of the front contact [m].
    """
    R, Rf, l, d = params.R, params.Rf, params.l, params.d
    se, ce, te = np.sin(params.eps), np.cos(params.eps), np.tan(params.eps)
    th, a, s, mu = _as_float(yaw), _as_float(roll), _as_float(steer), _as_float(pitch)
    st, ct, sa, ca = np.sin(th), np.cos(th), np.sin(a), np.cos(a)
    sp, cp, sm, cm = np.sin(s), np.cos(s), np.sin(mu), np.cos(mu)
    z = (_as_float(x) - R * sa * st + l * cm * ct + l * sa * sm * st
         + d * (te * se * ct + se * sa * st - se * cp * sa * st + ce * cp * ct - sp * ca * st)
         + Rf * (se * se * cp * sa * st - ce * se * cp * ct + ce * ce * sa * st
                 + se * sp * ca * st + ce * se * ct))
    w = (_as_float(y) + R * sa * ct + l * cm * st - l * sa * sm * ct
         + d * (te * se * st - se * sa * ct + se * cp * sa * ct + ce * cp * st + sp * ca * ct)
         + Rf * (ce * se * st - se * se * cp * sa * ct - ce * se * cp * st
                 - ce * ce * sa * ct - se * sp * ca * ct))
    return _out(z), _out(w)


def front_contact(params: BenchmarkParameters, x: ArrayLike, y: ArrayLike, yaw: ArrayLike,
                  roll: ArrayLike, pitch: ArrayLike, steer: ArrayLike) -> tuple[Scalar, Scalar]:
    """Exact front contact point (X, Y): the lowest point of the front wheel.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    x, y : float or array_like
        Rear contact point [m].
    yaw, roll : float or array_like
        Yaw and roll [rad].
    pitch : float or array_like
        This project's pitch (from the nominal configuration) [rad], e.g.
        :func:`pitch`.
    steer : float or array_like
        Steer [rad].

    Returns
    -------
    X, Y : float or ndarray
        Inertial coordinates of the front contact [m].
    """
    model = Whipple(params)
    dx = _map(lambda *q: model.front_contact(*q)[0], yaw, roll, pitch, steer)
    dy = _map(lambda *q: model.front_contact(*q)[1], yaw, roll, pitch, steer)
    return _out(_as_float(x) + dx), _out(_as_float(y) + dy)


def front_contact_height(params: BenchmarkParameters, roll: ArrayLike, pitch: ArrayLike,
                         steer: ArrayLike) -> Scalar:
    """Height of the front wheel's lowest point above the ground (the holonomic residual) [m].

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    roll, pitch, steer : float or array_like
        Roll, this project's pitch, steer [rad].

    Returns
    -------
    float or ndarray
        Zero when the configuration is consistent.
    """
    model = Whipple(params)
    return _map(model.holonomic, roll, pitch, steer)


# -- the Whipple model's points ----------------------------------------------------
@dataclass(frozen=True)
class BodyPoints:
    """The Whipple model's points and axes in one or many configurations (:func:`body_points`).

    Every point is an array of shape ``(..., 3)``: inertial X, Y, Z [m]; every
    axis a unit vector of the same shape.  The points are those of
    ``derivation/whipple.py`` (the same construction; ``tests/test_kinematics.py``
    checks them against the generated mass centres and front contact).
    """

    rear_contact: NDArray[np.float64]
    rear_hub: NDArray[np.float64]  # the rear wheel's centre
    rear_frame_centre: NDArray[np.float64]  # B, the rear frame's (with rider) mass centre
    steer_axis_base: NDArray[np.float64]  # the steer axis' point on the ground in the nominal configuration
    front_hub: NDArray[np.float64]  # the front wheel's centre
    front_frame_centre: NDArray[np.float64]  # H, the front frame's mass centre
    front_contact: NDArray[np.float64]  # the lowest point of the front wheel
    rear_frame: NDArray[np.float64]  # (..., 3, 3) rows: the rear frame's forward, left and up axes
    front_frame: NDArray[np.float64]  # (..., 3, 3) rows: the front frame's forward, axle, steer axis (up)

    @property
    def steer_axis(self) -> NDArray[np.float64]:
        """The steer axis' direction, pointing up (the third row of ``front_frame``)."""
        return self.front_frame[..., 2, :]


def body_points(params: BenchmarkParameters, x: ArrayLike, y: ArrayLike, yaw: ArrayLike,
                roll: ArrayLike, pitch: ArrayLike, steer: ArrayLike) -> BodyPoints:
    """The points of the bicycle in the configurations given (the Whipple model's construction).

    Rear hub = P + rR L_z (L: yawed and rolled, not pitched; P = (x, y, 0) the
    rear contact); steer axis base S = rear hub + (w + c) B_x - rR B_z (B: the
    rear frame, pitched); front hub = S + (-c cos lam + rF sin lam) H_x +
    (c sin lam + rF cos lam) H_z (H: the front frame); mass centres at (xB, -zB)
    from P in the rear frame and (xH, -zH) in the front frame, both given in the
    nominal configuration; front contact = front hub - rF d/|d|, d the upward
    vertical's part in the front wheel's plane.  In the nominal configuration
    (upright, straight, pitch 0) these are Meijaard's points: hubs (0, rR) and
    (w, rF), the axis through (w + c, 0) tilted back by lam.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    x, y : float or array_like
        Rear contact point [m].
    yaw, roll, pitch, steer : float or array_like
        The coordinates [rad] (pitch from the nominal configuration, e.g. :func:`pitch`).

    Returns
    -------
    BodyPoints
        Arrays broadcast over the arguments.
    """
    p = params
    shape = np.broadcast_shapes(*(np.shape(v) for v in (x, y, yaw, roll, pitch, steer)))
    x, y, yaw, roll, pitch, steer = (np.broadcast_to(_as_float(v), shape) for v in (x, y, yaw, roll, pitch,
                                                                                      steer))
    lean = rear_wheel_rotation(yaw, roll)
    rear = rear_frame_rotation(yaw, roll, pitch)
    front = front_frame_rotation(yaw, roll, steer, p.lam, pitch)
    bx, bz = rear[..., 0, :], rear[..., 2, :]
    hx, hy, hz = front[..., 0, :], front[..., 1, :], front[..., 2, :]
    cl, sl = np.cos(p.lam), np.sin(p.lam)

    def in_steer_frame(dx: float, dz: float) -> NDArray[np.float64]:
        """A vector given in the nominal configuration (dx forward, dz up), turned with the front frame."""
        return (dx * cl + dz * sl) * hx + (-dx * sl + dz * cl) * hz

    contact = np.stack([x, y, np.zeros(shape)], axis=-1)
    rear_hub = contact + p.rR * lean[..., 2, :]
    base = rear_hub + (p.w + p.c) * bx - p.rR * bz
    front_hub = base + in_steer_frame(-p.c, p.rF)
    up = np.array([0.0, 0.0, 1.0])
    down = up - np.sum(up * hy, axis=-1)[..., None] * hy
    return BodyPoints(
        rear_contact=contact,
        rear_hub=rear_hub,
        rear_frame_centre=rear_hub + p.xB * bx + (-p.zB - p.rR) * bz,
        steer_axis_base=base,
        front_hub=front_hub,
        front_frame_centre=base + in_steer_frame(p.xH - p.w - p.c, -p.zH),
        front_contact=front_hub - p.rF * down / np.linalg.norm(down, axis=-1)[..., None],
        rear_frame=rear,
        front_frame=front,
    )
