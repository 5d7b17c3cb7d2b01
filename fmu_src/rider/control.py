"""The rider: balance, path following and speed control of the bicycle (no FMI here).

Only numpy and the standard library (numpy only where :class:`Rider` is built:
the Rider FMU's native law, ``native.NativeRider``, uses the settings and
measurements of this module without it): this module runs inside the Rider
FMU, where the bicycle's physics is loaded under another name; the rider
receives the linearized bicycle as Meijaard's canonical matrices (M, C1, K0,
K2) and g.

Structure (``docs/rider.md`` gives the derivation and the references):

* **outer loop** (path following): the closest point of the manoeuvre's path,
  the signed lateral error e (positive: the bicycle is LEFT of the path) and
  the path heading theta_p there give the heading reference
  ``theta_ref = theta_p - atan(e / L)`` (L the preview distance); the wanted
  yaw rate is ``r = v kappa_ff + wrap(theta_ref - yaw) / heading_time``, kappa_ff the
  mean path curvature over the curvature preview, and the roll reference is
  the lean of a steady turn at that yaw rate, ``tan(roll_ref) = v r / g``
  (leaning left for a left turn), limited to ``max_roll_reference``;
* **inner loop** (balance): steer torque ``u = T_ss roll_ref - K(v) (x - x_ref)``,
  x = (roll, steer, roll rate, steer rate), x_ref = (roll_ref, s_ss roll_ref,
  0, 0), where s_ss and T_ss are the steer angle and steer torque per unit
  roll of the steady turn of the linear model at speed v, and K(v) is the
  LQR gain of the linearized bicycle at that speed (``controller = 1``,
  interpolated in a table precomputed at construction) or a fixed hand-tuned
  "steer into the fall" gain (``controller = 0``); saturated at
  ``max_steer_torque``;
* **speed loop**: PI on the drive torque, saturated at ``max_drive_torque``,
  with back-calculation anti-windup; its integral term is the rider's only
  internal state.

``commands`` is a function of the measurements and of that state only
(direct feedthrough; the path is laid out in space, so time does not enter).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .manoeuvres import Path, make_path, wrap
from .schedule import (
    NoStabilizingGainError,
    NoSteadyTurnError,
    ScheduleError,
    checked_canonical,
    no_turn_speed,
)

__all__ = ["SETTINGS_TABLE", "Commands", "Measurements", "Rider", "RiderSettings"]

STATE_VERSION = 1


@dataclass(frozen=True)
class RiderSettings:
    """Everything that defines the rider (validated on construction: ValueError naming field and value).

    Every field, its unit and meaning are listed in :data:`SETTINGS_TABLE`
    (which the Rider FMU turns into its parameters).  The LQR weights are
    given in Bryson's form, as the size of each state error (and of the
    steer torque) that costs one unit: Q = diag(1 / scale^2), R = 1 /
    lqr_torque_scale^2.
    """

    controller: int = 1                 # 1: LQR, 0: hand-tuned
    maneuver: int = 0                   # 0 straight, 1 lane change, 2 turn, 3 slalom
    target_speed: float = 5.0           # m/s
    lane_offset: float = 3.5            # m, positive: to the left
    maneuver_start: float = 1.0         # s (at target speed from the start pose)
    turn_radius: float = 10.0           # m, positive: left turn
    slalom_amplitude: float = 1.0       # m
    slalom_wavelength: float = 20.0     # m
    max_steer_torque: float = 30.0      # N m
    max_drive_torque: float = 40.0      # N m
    lane_change_length: float = 20.0    # m
    preview_time: float = 3.0           # s
    min_preview_distance: float = 1.0   # m
    heading_time: float = 1.25          # s
    curvature_preview_time: float = 1.0  # s
    max_roll_reference: float = 0.3     # rad
    lqr_roll_scale: float = 0.1         # rad
    lqr_steer_scale: float = 0.1        # rad
    lqr_roll_rate_scale: float = 0.3    # rad/s
    lqr_steer_rate_scale: float = 3.0   # rad/s
    lqr_torque_scale: float = 3.0       # N m
    gain_speed_min: float = 1.0         # m/s
    gain_speed_max: float = 12.0        # m/s
    gain_speed_step: float = 0.25       # m/s
    hand_roll_gain: float = 60.0        # N m/rad
    hand_roll_rate_gain: float = 20.0   # N m s/rad
    hand_steer_gain: float = 10.0       # N m/rad
    hand_steer_rate_gain: float = 1.0   # N m s/rad
    speed_kp: float = 30.0              # N m/(m/s)
    speed_ki: float = 10.0              # N m/m
    speed_tracking_time: float = 1.0    # s

    def __post_init__(self) -> None:
        """Validate every field; raise ValueError naming the first offender and its value."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type in ("int", int):
                if isinstance(value, bool) or not isinstance(value, (numbers.Integral, float)) \
                        or (isinstance(value, float) and not value.is_integer()):
                    msg = f"{f.name} = {value!r}: must be an integer"
                    raise ValueError(msg)
                object.__setattr__(self, f.name, int(value))
            else:
                if isinstance(value, bool) or not isinstance(value, numbers.Real):
                    msg = f"{f.name} = {value!r}: must be a real number"
                    raise ValueError(msg)
                if not math.isfinite(value):
                    msg = f"{f.name} = {value!r}: must be finite"
                    raise ValueError(msg)
                object.__setattr__(self, f.name, float(value))
        self._check("controller", self.controller in (0, 1), "must be 0 (hand-tuned) or 1 (LQR)")
        self._check("maneuver", self.maneuver in (0, 1, 2, 3),
                    "must be 0 (straight), 1 (lane change), 2 (steady turn) or 3 (slalom)")
        for name in ("target_speed", "max_steer_torque", "max_drive_torque", "lane_change_length",
                     "slalom_wavelength", "preview_time", "min_preview_distance", "heading_time",
                     "lqr_roll_scale", "lqr_steer_scale", "lqr_roll_rate_scale", "lqr_steer_rate_scale",
                     "lqr_torque_scale", "gain_speed_min", "gain_speed_step", "speed_tracking_time"):
            self._check(name, getattr(self, name) > 0.0, "must be positive")
        for name in ("maneuver_start", "slalom_amplitude", "curvature_preview_time",
                     "hand_roll_gain", "hand_roll_rate_gain", "hand_steer_gain", "hand_steer_rate_gain",
                     "speed_kp", "speed_ki"):
            self._check(name, getattr(self, name) >= 0.0, "must not be negative")
        for name in ("lqr_roll_scale", "lqr_steer_scale", "lqr_roll_rate_scale", "lqr_steer_rate_scale",
                     "lqr_torque_scale"):
            self._check(name, LQR_SCALE_RANGE[0] <= getattr(self, name) <= LQR_SCALE_RANGE[1],
                        f"must lie in [{LQR_SCALE_RANGE[0]:g}, {LQR_SCALE_RANGE[1]:g}] (its LQR weight "
                        "1/scale^2 must stay a well-conditioned number)")
        self._check("turn_radius", abs(self.turn_radius) >= 1.0,
                    "|turn_radius| must be at least 1 m (positive: left turn)")
        self._check("max_roll_reference", 0.0 < self.max_roll_reference <= 1.2, "must lie in (0, 1.2] rad")
        self._check("gain_speed_max", self.gain_speed_max > self.gain_speed_min,
                    f"must exceed gain_speed_min = {self.gain_speed_min!r}")
        n = (self.gain_speed_max - self.gain_speed_min) / self.gain_speed_step
        self._check("gain_speed_step", n <= 10000.0, "gives more than 10000 grid speeds")

    def _check(self, name: str, ok: bool, what: str) -> None:
        if not ok:
            msg = f"{name} = {getattr(self, name)!r}: {what}"
            raise ValueError(msg)

    def lqr_weights(self) -> tuple[tuple[float, float, float, float], float]:
        """(diagonal of Q, R) of the LQR from the Bryson scales."""
        q = tuple(1.0 / (x * x) for x in (self.lqr_roll_scale, self.lqr_steer_scale,
                                          self.lqr_roll_rate_scale, self.lqr_steer_rate_scale))
        return q, 1.0 / (self.lqr_torque_scale * self.lqr_torque_scale)  # type: ignore[return-value]

    def outside_the_gain_table(self, start_speed: float) -> list[str]:
        """What lies outside the speeds the law is made for: one sentence per speed (none: an empty list).

        The gain table covers gain_speed_min to gain_speed_max; beyond it the gains of its nearest end
        are used (held), which the balance law was not designed for.  A negative speed is riding
        backwards.  ``start_speed``: the bicycle's speed at the start (the input ``speed``); 0, at
        rest, is also the input's start value, the speed of a host that sets no input (a compliance
        checker): not told.
        """
        table = (f"the gain table's speeds, gain_speed_min = {self.gain_speed_min:g} to gain_speed_max = "
                 f"{self.gain_speed_max:g} m/s")
        notes = []
        speeds = (("the start speed (input speed)", start_speed), ("target_speed", self.target_speed))
        for what, speed in speeds:
            if not self.gain_speed_min <= speed <= self.gain_speed_max and speed != 0.0:
                where = ("negative: riding backwards, which the law is not made for" if speed < 0.0 else
                         f"the gains of {self.gain_speed_min:g} m/s held below" if speed < self.gain_speed_min
                         else f"the gains of {self.gain_speed_max:g} m/s held above")
                notes.append(f"{what} = {speed:g} m/s lies outside {table} ({where})")
        return notes

    def speed_grid(self) -> list[float]:
        """Speeds of the gain table [m/s]: min, min + step, ..., max (max always included)."""
        n = math.floor((self.gain_speed_max - self.gain_speed_min) / self.gain_speed_step + 1e-9)
        grid = [self.gain_speed_min + k * self.gain_speed_step for k in range(n + 1)]
        if grid[-1] < self.gain_speed_max - 1e-9 * self.gain_speed_step:
            grid.append(self.gain_speed_max)
        return grid


# FMI's min and max are inclusive: a setting that must be positive has the smallest positive double as its min
_POS = {"min": repr(sys.float_info.min)}
_NON_NEGATIVE = {"min": "0"}
# Bryson scales of the LQR weights: beyond these the Riccati equation is ill-conditioned.
LQR_SCALE_RANGE = (1e-6, 1e6)
_LQR = {"min": f"{LQR_SCALE_RANGE[0]:g}", "max": f"{LQR_SCALE_RANGE[1]:g}"}
# (field, unit, description, FMI range or None), in the order of the fields of RiderSettings.
# Units are FMI unit names (N.m, m/s, ...); "1" for the integer switches.
SETTINGS_TABLE: tuple[tuple[str, str, str, dict[str, str] | None], ...] = (
    ("controller", "1", "Balance law: 1 LQR on the linearized bicycle at the current speed, "
     "0 hand-tuned 'steer into the fall'", {"min": "0", "max": "1"}),
    ("maneuver", "1", "Manoeuvre: 0 straight ahead, 1 lane change, 2 steady turn, 3 slalom",
     {"min": "0", "max": "3"}),
    ("target_speed", "m/s", "Speed the speed loop holds (> 0)", _POS),
    ("lane_offset", "m", "Lateral displacement of the lane change, positive to the left", None),
    ("maneuver_start", "s", "The manoeuvre begins where the bicycle would be at this time riding "
     "straight at target speed from its start pose (target_speed * maneuver_start along the start "
     "heading)", _NON_NEGATIVE),
    ("turn_radius", "m", "Radius of the steady turn, positive turning left (|radius| >= 1 m)", None),
    ("slalom_amplitude", "m", "Peak lateral displacement of the slalom", _NON_NEGATIVE),
    ("slalom_wavelength", "m", "Length of one slalom period along the start heading (> 0)", _POS),
    ("max_steer_torque", "N.m", "Saturation of the steer torque (> 0)", _POS),
    ("max_drive_torque", "N.m", "Saturation of the drive torque (> 0)", _POS),
    ("lane_change_length", "m", "Distance along the start heading over which the lane change is "
     "made (> 0)", _POS),
    ("preview_time", "s", "Preview distance = max(min_preview_distance, speed * preview_time): the "
     "heading reference aims at the path that far ahead (> 0)", _POS),
    ("min_preview_distance", "m", "Lower bound of the preview distance (> 0)", _POS),
    ("heading_time", "s", "Heading time constant: the yaw rate asked for is the heading error "
     "divided by it, plus the path's (> 0)", _POS),
    ("curvature_preview_time", "s", "The curvature feedforward is the mean path curvature over the "
     "next speed * curvature_preview_time metres (0: at the closest point)", _NON_NEGATIVE),
    ("max_roll_reference", "rad", "Limit of the magnitude of the roll reference (above 0, at most 1.2)",
     {**_POS, "max": "1.2"}),
    ("lqr_roll_scale", "rad", "LQR weight (Bryson): roll error that costs one unit, "
     "Q_roll = 1/scale^2 (> 0)", _LQR),
    ("lqr_steer_scale", "rad", "LQR weight (Bryson): steer error that costs one unit (> 0)", _LQR),
    ("lqr_roll_rate_scale", "rad/s", "LQR weight (Bryson): roll rate that costs one unit (> 0)", _LQR),
    ("lqr_steer_rate_scale", "rad/s", "LQR weight (Bryson): steer rate that costs one unit (> 0)",
     _LQR),
    ("lqr_torque_scale", "N.m", "LQR weight (Bryson): steer torque that costs one unit, "
     "R = 1/scale^2 (> 0)", _LQR),
    ("gain_speed_min", "m/s", "Lowest speed of the gain table (gains held below it); must exceed "
     "the speed where the linear model has no steady turn (about 0.58 m/s for the benchmark)", _POS),
    ("gain_speed_max", "m/s", "Highest speed of the gain table (gains held above it); must exceed "
     "gain_speed_min", _POS),
    ("gain_speed_step", "m/s", "Speed step of the gain table (> 0), giving at most 10000 grid speeds "
     "from gain_speed_min to gain_speed_max", _POS),
    ("hand_roll_gain", "N.m/rad", "Hand-tuned law: steer torque per roll error", _NON_NEGATIVE),
    ("hand_roll_rate_gain", "N.m.s/rad", "Hand-tuned law: steer torque per roll rate", _NON_NEGATIVE),
    ("hand_steer_gain", "N.m/rad", "Hand-tuned law: restoring steer torque per steer error", _NON_NEGATIVE),
    ("hand_steer_rate_gain", "N.m.s/rad", "Hand-tuned law: steer damping", _NON_NEGATIVE),
    ("speed_kp", "N.m.s/m", "Speed loop: drive torque per speed error", _NON_NEGATIVE),
    ("speed_ki", "N.m/m", "Speed loop: drive torque per integrated speed error", _NON_NEGATIVE),
    ("speed_tracking_time", "s", "Speed loop: anti-windup (back-calculation) time constant (> 0)",
     _POS),
)

_MEASUREMENTS = ("x", "y", "yaw", "roll", "roll_rate", "steer", "steer_rate", "speed")

# What each output of the law depends on (direct feedthrough), by its structure:
# the balance loop uses roll, steer and their rates, scheduled with speed; the
# path loop uses the pose (yaw also tells a turn's lead-in from a lap's end)
# and the speed; the speed loop uses the speed.  ``path_point`` is the
# closest point of the path.  tests/test_rider_fmu.py probes the law to
# check that nothing outside these sets changes an output.
COMMAND_DEPENDENCIES: dict[str, tuple[str, ...]] = {
    "steer_torque": _MEASUREMENTS,
    "drive_torque": ("speed",),
    "roll_reference": ("x", "y", "yaw", "speed"),
    "heading_reference": ("x", "y", "yaw", "speed"),
    "lateral_error": ("x", "y", "yaw"),
    "path_point": ("x", "y", "yaw"),
}


@dataclass(frozen=True)
class Measurements:
    """What the rider senses: outputs of the bicycle (SI units, project conventions).

    x, y [m] rear contact; yaw [rad] counter-clockwise; roll [rad] positive
    leaning left; roll_rate [rad/s]; steer [rad] positive turning left;
    steer_rate [rad/s]; speed [m/s] forward speed of the rear contact.
    """

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    roll: float = 0.0
    roll_rate: float = 0.0
    steer: float = 0.0
    steer_rate: float = 0.0
    speed: float = 0.0

    def check(self) -> None:
        """Raise ValueError naming the first value that is not a finite number."""
        for name in _MEASUREMENTS:
            value = getattr(self, name)
            if type(value) is float and math.isfinite(value):  # the usual case, without the ABC check
                continue
            if not (isinstance(value, numbers.Real) and math.isfinite(value)):
                msg = f"measurement {name} = {value!r}: must be a finite number"
                raise ValueError(msg)


@dataclass(frozen=True)
class Commands:
    """What the rider does, and the references behind it.

    steer_torque [N m] (positive turns the front frame left) and
    drive_torque [N m] (positive drives forward), both saturated;
    roll_reference [rad] (positive leaning left); heading_reference [rad]
    (within pi of the measured yaw, so directly comparable with it);
    lateral_error [m] distance from the path, positive when the bicycle's
    rear contact is to the LEFT of the path.
    """

    steer_torque: float
    drive_torque: float
    roll_reference: float
    heading_reference: float
    lateral_error: float


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


def check_arguments(settings: RiderSettings, g: float, start: Measurements) -> None:
    """The checks of a rider's settings, g and start pose (TypeError, ValueError naming the culprit)."""
    if not isinstance(settings, RiderSettings):
        msg = f"settings = {settings!r}: must be a RiderSettings"
        raise TypeError(msg)
    if not (isinstance(g, numbers.Real) and math.isfinite(g) and g > 0.0):
        msg = f"g = {g!r}: must be positive"
        raise ValueError(msg)
    start.check()


def checked_state(d: Any) -> float:
    """The speed loop's integral of a rider state of :meth:`Rider.get_state` (ValueError if it is none)."""
    if not isinstance(d, dict) or d.get("version") != STATE_VERSION:
        msg = f"not a rider state of version {STATE_VERSION}: {d!r}"
        raise ValueError(msg)
    value = d.get("drive_integral")
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        msg = f"drive_integral = {value!r}: must be a finite number"
        raise ValueError(msg)
    return float(value)


def schedule_problem(settings: RiderSettings, err: ValueError, canonical: Sequence[Any], g: float) -> str:
    """The message for a gain table that cannot be made: what is wrong, and what can be changed."""
    s = settings
    speeds = (f"the gain table's speeds gain_speed_min = {s.gain_speed_min!r} to gain_speed_max = "
              f"{s.gain_speed_max!r} m/s")
    if isinstance(err, NoSteadyTurnError):
        v0 = no_turn_speed(canonical, g)
        at = f"about {v0:.4g} m/s" if math.isfinite(v0) else "a speed"
        return (f"the bicycle's parameters give a linearized bicycle with no steady turn at {at} (steer does "
                f"not hold a lean there), within {speeds}: raise gain_speed_min above it, or change the "
                f"bicycle's parameters (the benchmark bicycle has none above 0.58 m/s) [{err}]")
    if isinstance(err, NoStabilizingGainError):
        names = ("lqr_roll_scale", "lqr_steer_scale", "lqr_roll_rate_scale", "lqr_steer_rate_scale",
                 "lqr_torque_scale")
        weights = ", ".join(f"{name} = {getattr(s, name)!r}" for name in names)
        return f"the LQR weights {weights} give this bicycle no stabilizing gain within {speeds} [{err}]"
    return f"no gain table over {speeds} [{err}]"


class Rider:
    """The rider of one bicycle.

    Parameters
    ----------
    settings : RiderSettings
        Manoeuvre, saturations and tuning.
    canonical : (M, C1, K0, K2)
        Meijaard's canonical matrices of the bicycle (2 x 2 each; q = (roll,
        steer), f = (roll torque, steer torque), project signs).
    g : float
        Gravitational acceleration [m/s^2] (> 0).
    start : Measurements
        The bicycle's pose at initialization; the path is laid out from its
        x, y and yaw.

    Raises
    ------
    ValueError
        Bad matrices, g or start pose, or a gain table that cannot be built
        (naming the setting).
    """

    def __init__(self, settings: RiderSettings, canonical: Sequence[Any], g: float,
                 start: Measurements) -> None:
        import numpy as np

        from .lqr import GainSchedule

        check_arguments(settings, g, start)
        mats = tuple(np.array(m, dtype=float) for m in checked_canonical(canonical))
        self.settings = settings
        self.canonical = mats
        self.g = float(g)
        self.start = start
        s = settings
        grid = s.speed_grid()
        try:
            if s.controller == 1:
                weights, r = s.lqr_weights()
                self.schedule = GainSchedule(mats, self.g, grid, weights=weights, r=r)
            else:
                hand = np.array([-s.hand_roll_gain, s.hand_steer_gain,
                                 -s.hand_roll_rate_gain, s.hand_steer_rate_gain])
                self.schedule = GainSchedule(mats, self.g, grid, gains=lambda _v: hand)
        except ScheduleError as err:
            raise ValueError(schedule_problem(s, err, mats, self.g)) from err
        self.path: Path = make_path(
            s.maneuver, s.target_speed * s.maneuver_start, lane_offset=s.lane_offset,
            lane_change_length=s.lane_change_length, turn_radius=s.turn_radius,
            slalom_amplitude=s.slalom_amplitude, slalom_wavelength=s.slalom_wavelength)
        self._cos0 = math.cos(start.yaw)
        self._sin0 = math.sin(start.yaw)
        self.drive_integral = 0.0  # the speed loop's integral term [N m]

    # -- control law -----------------------------------------------------------------
    def _speed_terms(self, m: Measurements) -> tuple[float, float, float]:
        """(speed error [m/s], unsaturated drive torque, saturated drive torque)."""
        s = self.settings
        err = s.target_speed - m.speed
        raw = s.speed_kp * err + self.drive_integral
        return err, raw, _clip(raw, s.max_drive_torque)

    def references(self, m: Measurements) -> tuple[float, float, float]:
        """Outer loop: (roll reference, heading reference, lateral error)."""
        s = self.settings
        v = max(m.speed, s.gain_speed_min)
        dx, dy = m.x - self.start.x, m.y - self.start.y
        xi = self._cos0 * dx + self._sin0 * dy
        eta = -self._sin0 * dx + self._cos0 * dy
        ahead = v * s.curvature_preview_time
        pp = self.path.project(xi, eta, ahead, m.yaw - self.start.yaw)
        kappa = (pp.heading_ahead - pp.heading) / ahead if ahead > 0.0 else pp.curvature
        preview = max(s.min_preview_distance, v * s.preview_time)
        heading_error = wrap(self.start.yaw + pp.heading - math.atan(pp.lateral_error / preview) - m.yaw)
        yaw_rate = v * kappa + heading_error / s.heading_time
        roll_ref = _clip(math.atan(v * yaw_rate / self.g), s.max_roll_reference)
        return roll_ref, m.yaw + heading_error, pp.lateral_error

    def path_point(self, m: Measurements) -> tuple[float, float]:
        """Inertial (X, Y) [m] of the path point closest to the rear contact (the lateral error's foot)."""
        s = self.settings
        v = max(m.speed, s.gain_speed_min)
        dx, dy = m.x - self.start.x, m.y - self.start.y
        xi = self._cos0 * dx + self._sin0 * dy
        eta = -self._sin0 * dx + self._cos0 * dy
        pp = self.path.project(xi, eta, v * s.curvature_preview_time, m.yaw - self.start.yaw)
        return (self.start.x + self._cos0 * pp.xi - self._sin0 * pp.eta,
                self.start.y + self._sin0 * pp.xi + self._cos0 * pp.eta)

    def commands(self, t: float, m: Measurements) -> Commands:  # noqa: ARG002 - time-invariant law
        """Steer and drive torques (saturated) and the references, at the measurements ``m``."""
        m.check()
        s = self.settings
        roll_ref, heading_ref, lateral = self.references(m)
        k = self.schedule.gain(m.speed)
        steer_per_roll, torque_per_roll = self.schedule.steady(m.speed)
        u = torque_per_roll * roll_ref - (
            k[0] * (m.roll - roll_ref) + k[1] * (m.steer - steer_per_roll * roll_ref)
            + k[2] * m.roll_rate + k[3] * m.steer_rate)
        _, _, drive = self._speed_terms(m)
        return Commands(steer_torque=_clip(float(u), s.max_steer_torque), drive_torque=drive,
                        roll_reference=roll_ref, heading_reference=heading_ref, lateral_error=lateral)

    # -- internal state ----------------------------------------------------------------
    def derivatives(self, t: float, m: Measurements) -> list[float]:  # noqa: ARG002
        """Time derivative of the internal state [drive_integral] at the measurements ``m``."""
        s = self.settings
        err, raw, sat = self._speed_terms(m)
        return [s.speed_ki * err + (sat - raw) / s.speed_tracking_time]

    def advance(self, t: float, h: float, m: Measurements) -> None:  # noqa: ARG002
        """Advance the internal state over [t, t + h] with ``m`` held constant (exact solution).

        With the speed error e constant, the integral term I obeys
        I' = a = Ki e where the PI output c + I (c = Kp e) is within the
        saturation, and I' = (I* - I) / Tt beyond it (I* = +-Tmax - c + a Tt):
        piecewise linear or exponential in time.  The pieces are joined
        where c + I crosses a saturation limit.
        """
        if not (math.isfinite(h) and h >= 0.0):
            msg = f"h = {h!r}: must be a non-negative finite step"
            raise ValueError(msg)
        m.check()
        s = self.settings
        e = s.target_speed - m.speed
        c = s.speed_kp * e
        a = s.speed_ki * e
        tmax, tt = s.max_drive_torque, s.speed_tracking_time
        i_term = self.drive_integral
        remaining = h
        for _ in range(6):
            if remaining <= 0.0:
                break
            u = c + i_term
            if u > tmax or (u == tmax and a > 0.0):  # upper saturation
                target = tmax - c + a * tt
                edge = tmax - c
                if target < edge and i_term > edge:  # leaves the saturation
                    t_exit = tt * math.log((i_term - target) / (edge - target))
                    if t_exit < remaining:
                        i_term, remaining = edge, remaining - t_exit
                        continue
                i_term = target + (i_term - target) * math.exp(-remaining / tt)
                break
            if u < -tmax or (u == -tmax and a < 0.0):  # lower saturation
                target = -tmax - c + a * tt
                edge = -tmax - c
                if target > edge and i_term < edge:
                    t_exit = tt * math.log((target - i_term) / (target - edge))
                    if t_exit < remaining:
                        i_term, remaining = edge, remaining - t_exit
                        continue
                i_term = target + (i_term - target) * math.exp(-remaining / tt)
                break
            # linear range: I grows at the constant rate a until c + I reaches a limit
            if a == 0.0:
                break
            edge = (tmax if a > 0.0 else -tmax) - c
            t_hit = (edge - i_term) / a
            if t_hit >= remaining:
                i_term += a * remaining
                break
            i_term, remaining = edge, remaining - t_hit
        self.drive_integral = float(i_term)

    def state_vector(self) -> list[float]:
        """The internal state as a list (the order of :meth:`derivatives`)."""
        return [self.drive_integral]

    def set_state_vector(self, values: Sequence[float]) -> None:
        """Set the internal state from a list in the order of :meth:`derivatives`."""
        (self.drive_integral,) = (float(v) for v in values)

    def get_state(self) -> dict[str, Any]:
        """The complete internal state (JSON-serializable; floats survive JSON exactly)."""
        return {"version": STATE_VERSION, "drive_integral": self.drive_integral}

    def set_state(self, d: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state`."""
        self.drive_integral = checked_state(d)
