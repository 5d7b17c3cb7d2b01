"""Reference paths of the manoeuvres, laid out in the ground plane from the bicycle's start pose.

Only the standard library: this module runs inside the Rider FMU.

Every path is described in the *path frame*: origin at the rear contact point
of the start pose, axis xi along the start heading, axis eta to its left
(project conventions: Z up, angles counter-clockwise).  The manoeuvre begins
at ``xi = start`` (the settings give it as a time: the distance the bicycle
covers in that time at the target speed); before that every path is the
straight line eta = 0.

A path answers one question, :meth:`Path.project`: for a point of the plane,
the closest point of the path, its heading and curvature there, the signed
lateral error of the point (positive when the point lies to the LEFT of the
path, seen in the direction of travel), and the heading of the path a given
distance further on (for the curvature preview of the rider).

Paths
-----
``Straight``
    eta = 0.
``LaneChange``
    eta = offset * S((xi - start) / length), S the quintic smoothstep
    10 u^3 - 15 u^4 + 6 u^5 (S, S' and S'' continuous: heading and curvature
    are continuous, the curvature starts and ends at zero).
``Turn``
    the straight up to xi = start, then the circle of signed radius R
    (positive: left turn) tangent to it there; the lap repeats for ever.
``Slalom``
    eta = A W((xi - start) / wavelength) sin(2 pi (xi - start) / wavelength),
    W the same smoothstep, so that the amplitude grows from 0 to A over the
    first wavelength (heading and curvature continuous at the start).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["LaneChange", "Path", "PathPoint", "Slalom", "Straight", "Turn", "make_path", "wrap"]

TWO_PI = 2.0 * math.pi
_PREVIEW_STEPS = 8


def wrap(angle: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle + math.pi) % TWO_PI - math.pi


@dataclass(frozen=True)
class PathPoint:
    """The closest point of a path to a given point, in the path frame.

    Attributes
    ----------
    xi, eta : float
        The closest point [m].
    heading : float
        Direction of travel of the path there [rad], from the xi axis, counter-clockwise.
    curvature : float
        Signed curvature there [1/m], positive turning left.
    lateral_error : float
        Signed distance from the path to the given point [m], positive to the left.
    heading_ahead : float
        Heading of the path the preview distance further along it [rad]
        (unwrapped relative to ``heading``: their difference is the heading
        change over that distance).
    """

    xi: float
    eta: float
    heading: float
    curvature: float
    lateral_error: float
    heading_ahead: float


def _smoothstep(u: float) -> tuple[float, float, float]:
    """S(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] (0 before, 1 after) and its first two derivatives."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    u2 = u * u
    return (u2 * u * (10.0 + u * (-15.0 + 6.0 * u)),
            30.0 * u2 * (1.0 - u) * (1.0 - u),
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def _one(_: float) -> float:
    """dxi/ds where the path is straight."""
    return 1.0


class Path:
    """Base class: a path in the path frame."""

    _last: tuple[tuple[float, float, float, float], PathPoint] | None = None

    def project(self, xi: float, eta: float, ahead: float, turned: float = 0.0) -> PathPoint:
        """Closest point of the path to (xi, eta) and the heading ``ahead`` metres further on.

        ``turned`` [rad] is how far the rider has turned since the start
        (measured yaw minus start yaw, unwrapped); only the turn uses it, to
        tell its lead-in from the end of a lap.  The last projection is kept:
        the control law and the path point ask for the same one.
        """
        key = (xi, eta, ahead, turned)
        if self._last is None or self._last[0] != key:
            self._last = (key, self._project(xi, eta, ahead, turned))
        return self._last[1]

    def _project(self, xi: float, eta: float, ahead: float, turned: float) -> PathPoint:
        raise NotImplementedError


class Straight(Path):
    """The straight line eta = 0 along the start heading."""

    def _project(self, xi: float, eta: float, ahead: float, turned: float) -> PathPoint:  # noqa: ARG002
        """Closest point (xi, 0)."""
        return PathPoint(xi, 0.0, 0.0, 0.0, eta, 0.0)


class _Graph(Path):
    """A path eta = f(xi) (f = 0 before the manoeuvre), projected by Newton's method."""

    def f(self, xi: float) -> tuple[float, float, float]:
        """f, f', f'' at xi."""
        raise NotImplementedError

    def flat(self, a: float, b: float) -> bool:  # noqa: ARG002 - subclasses use them
        """True if f' = 0 on all of [a, b] (default: not known)."""
        return False

    def slope(self, xi: float) -> float:
        """The slope f'(xi), the second value of :meth:`f`."""
        return self.f(xi)[1]

    def _dxi_ds(self, xi: float) -> float:
        slope = self.slope(xi)
        return 1.0 / math.sqrt(1.0 + slope * slope)

    @staticmethod
    def _preview(dxi_ds: Callable[[float], float], u: float, ds: float) -> float:
        """Xi after _PREVIEW_STEPS classical Runge-Kutta steps of ds in arc length from xi = u."""
        u_a = u
        for _ in range(_PREVIEW_STEPS):
            k1 = dxi_ds(u_a)
            k2 = dxi_ds(u_a + 0.5 * ds * k1)
            k3 = dxi_ds(u_a + 0.5 * ds * k2)
            k4 = dxi_ds(u_a + ds * k3)
            u_a += ds * (k1 + 2.0 * (k2 + k3) + k4) / 6.0
        return u_a

    def _project(self, xi: float, eta: float, ahead: float, turned: float) -> PathPoint:  # noqa: ARG002
        """Closest point: the root u of (u - xi) + (f(u) - eta) f'(u) = 0 near u = xi."""
        u = xi
        for _ in range(30):
            f0, f1, f2 = self.f(u)
            res = (u - xi) + (f0 - eta) * f1
            slope = 1.0 + f1 * f1 + (f0 - eta) * f2
            # far from a smooth path the distance may have several minima:
            # keep the step a descent step and bounded
            slope = max(slope, 0.25)
            step = res / slope
            step = max(-2.0, min(2.0, step))
            u -= step
            if abs(step) <= 1e-13 * max(1.0, abs(u)):
                break
        f0, f1, f2 = self.f(u)
        heading = math.atan(f1)
        sec = math.sqrt(1.0 + f1 * f1)
        curvature = f2 / (sec * sec * sec)
        # unit normal to the left n = (-f', 1) / sec
        lateral = (-(xi - u) * f1 + (eta - f0)) / sec
        # the preview point, ``ahead`` metres of arc length further on:
        # d xi / d s = 1 / sqrt(1 + f'^2), classical Runge-Kutta in a fixed
        # number of steps (so that the result is smooth in ``ahead``)
        # where the path is straight over the whole preview (dxi/ds <= 1 keeps it within
        # [u, u + ahead]) every slope is 0 and every stage exactly 1
        dxi_ds = _one if self.flat(min(u, u + ahead), max(u, u + ahead)) else self._dxi_ds
        u_a = self._preview(dxi_ds, u, ahead / _PREVIEW_STEPS)
        heading_ahead = math.atan(self.slope(u_a))
        return PathPoint(u, f0, heading, curvature, lateral, heading_ahead)


class LaneChange(_Graph):
    """Lane change by ``offset`` (positive: to the left) over ``length`` along xi from ``start``."""

    def __init__(self, start: float, offset: float, length: float) -> None:
        self.start, self.offset, self.length = float(start), float(offset), float(length)

    def flat(self, a: float, b: float) -> bool:
        """Straight before the start and after the end of the lane change."""
        return b <= self.start or a >= self.start + self.length

    def slope(self, xi: float) -> float:
        """The slope f'(xi), computed as :meth:`f` computes it (without f and f'')."""
        u = (xi - self.start) / self.length
        if u <= 0.0 or u >= 1.0:
            return self.offset * 0.0 / self.length
        return self.offset * (30.0 * (u * u) * (1.0 - u) * (1.0 - u)) / self.length

    def _dxi_ds(self, xi: float) -> float:
        """1 / sqrt(1 + f'^2) with :meth:`slope` inlined."""
        u = (xi - self.start) / self.length
        if u <= 0.0 or u >= 1.0:
            slope = self.offset * 0.0 / self.length
        else:
            slope = self.offset * (30.0 * (u * u) * (1.0 - u) * (1.0 - u)) / self.length
        return 1.0 / math.sqrt(1.0 + slope * slope)

    def _preview(self, dxi_ds: Callable[[float], float], u: float, ds: float) -> float:
        """:meth:`_Graph._preview` with the stages inlined (the rider's inner loop).

        The arithmetic is the base class's, operation for operation.
        """
        if dxi_ds is _one:
            return super()._preview(dxi_ds, u, ds)
        start, length, offset = self.start, self.length, self.offset
        sqrt = math.sqrt
        u_a = u
        for _ in range(_PREVIEW_STEPS):
            stages = []
            x = u_a
            for j in range(4):
                w = (x - start) / length
                sl = offset * 0.0 / length if w <= 0.0 or w >= 1.0 else \
                    offset * (30.0 * (w * w) * (1.0 - w) * (1.0 - w)) / length
                k = 1.0 / sqrt(1.0 + sl * sl)
                stages.append(k)
                x = u_a + 0.5 * ds * k if j < 2 else u_a + ds * k
            k1, k2, k3, k4 = stages
            u_a += ds * (k1 + 2.0 * (k2 + k3) + k4) / 6.0
        return u_a

    def f(self, xi: float) -> tuple[float, float, float]:
        """Lateral position and its derivatives."""
        s0, s1, s2 = _smoothstep((xi - self.start) / self.length)
        return (self.offset * s0, self.offset * s1 / self.length,
                self.offset * s2 / (self.length * self.length))


class Slalom(_Graph):
    """Sinusoid of ``amplitude`` and ``wavelength`` from ``start``.

    The amplitude ramps in over the first wavelength.
    """

    def __init__(self, start: float, amplitude: float, wavelength: float) -> None:
        self.start, self.amplitude, self.wavelength = float(start), float(amplitude), float(wavelength)

    def flat(self, a: float, b: float) -> bool:  # noqa: ARG002
        """Straight before the start."""
        return b <= self.start

    def f(self, xi: float) -> tuple[float, float, float]:
        """Lateral position and its derivatives."""
        lam = self.wavelength
        d = xi - self.start
        if d <= 0.0:
            return 0.0, 0.0, 0.0
        k = TWO_PI / lam
        w0, w1, w2 = _smoothstep(d / lam)
        w1, w2 = w1 / lam, w2 / (lam * lam)
        s, c = math.sin(k * d), math.cos(k * d)
        a = self.amplitude
        return (a * w0 * s,
                a * (w1 * s + w0 * k * c),
                a * (w2 * s + 2.0 * w1 * k * c - w0 * k * k * s))


class Turn(Path):
    """The straight up to xi = ``start``, then the circle of signed ``radius`` (positive: left) tangent there.

    The circle (centre (start, radius)) passes through the entry point again
    at the end of every lap, tangent to the lead-in: near the entry a point
    may belong to either.  The rider's turning tells them apart: until it has
    turned by a quarter of a lap (|turned| < pi/2 in the turn's direction)
    the path is the lead-in for xi <= start and the circle beyond; after
    that, the circle alone.  Both rules give the circle at the quarter lap
    (xi = start + |radius| there), and lead-in and circle agree at xi =
    start (same point, heading, lateral error and preview heading), so the
    projection is continuous.
    """

    def __init__(self, start: float, radius: float) -> None:
        self.start, self.radius = float(start), float(radius)

    def _circle(self, xi: float, eta: float) -> tuple[float, float, float]:
        """Distance to the circle, polar angle about the centre, signed lateral error."""
        r = self.radius
        dx, dy = xi - self.start, eta - r
        rho = math.sqrt(dx * dx + dy * dy)  # as rider/native computes it (math.hypot is not libm's)
        beta = math.atan2(dy, dx)
        # left turn: travel counter-clockwise, the left is towards the centre
        lateral = (abs(r) - rho) if r > 0.0 else (rho - abs(r))
        return abs(rho - abs(r)), beta, lateral

    def _circle_heading(self, beta: float) -> float:
        """Heading of travel at polar angle beta, unwrapped so that the entry point has heading 0."""
        if self.radius > 0.0:
            return wrap(beta + 0.5 * math.pi)
        return wrap(beta - 0.5 * math.pi)

    def _project(self, xi: float, eta: float, ahead: float, turned: float) -> PathPoint:
        """Closest point on the lead-in or on the circle."""
        r = self.radius
        _, beta, lat_c = self._circle(xi, eta)
        on_line = xi <= self.start and turned * math.copysign(1.0, r) < 0.5 * math.pi
        kappa = 1.0 / r
        if on_line:
            # heading change over the preview: the part of it beyond the entry is on the circle
            beyond = max(0.0, xi + ahead - self.start)
            return PathPoint(xi, 0.0, 0.0, 0.0, eta, beyond * kappa)
        heading = self._circle_heading(beta)
        px = self.start + abs(r) * math.cos(beta)
        py = r + abs(r) * math.sin(beta)
        return PathPoint(px, py, heading, kappa, lat_c, heading + ahead * kappa)


def make_path(maneuver: int, start: float, *, lane_offset: float, lane_change_length: float,
              turn_radius: float, slalom_amplitude: float, slalom_wavelength: float) -> Path:
    """The path of manoeuvre 0 (straight), 1 (lane change), 2 (steady turn) or 3 (slalom)."""
    if maneuver == 0:
        return Straight()
    if maneuver == 1:
        return LaneChange(start, lane_offset, lane_change_length)
    if maneuver == 2:
        return Turn(start, turn_radius)
    if maneuver == 3:
        return Slalom(start, slalom_amplitude, slalom_wavelength)
    msg = f"maneuver = {maneuver!r}: must be 0, 1, 2 or 3"
    raise ValueError(msg)
