"""The native twin of the rider's per-step control law, in C, loaded with ctypes.

``rider_kernel.c`` mirrors ``control.Rider`` (commands, references,
path_point, _speed_terms, derivatives, advance), the paths of
``manoeuvres`` and the interpolation of ``lqr.GainSchedule`` operation for
operation, so that :class:`NativeRider` and ``control.Rider`` agree bit for
bit on the same gain table.  The table itself is computed in C too
(``gain_schedule.c``, :func:`gain_schedule`: the LQR from the matrix sign
function, to about 1e-13 of ``lqr.GainSchedule``'s), once per set of values
that determine it in a process (a cache), so that the native rider needs no
numpy; :class:`NativeRider` also takes a ``GainSchedule`` to use instead.
The Rider FMU's front calls ``rk_step`` through a function pointer
(:attr:`NativeRider.step_function_address`) on the struct at
:attr:`NativeRider.context_address`, so that a communication step does not
enter Python.

The shared library ``_rider_kernel.so`` is built next to the sources with
the system C compiler (:func:`build`, or ``python -m rider.native``; a
wheel carries it there), else compiled once into the per-user cache on
first use (:mod:`native_kernels`, one line on stderr).  The package imports
its parent and the helper relatively only, so that it works under another
package name (inside the Rider FMU it is ``rider_fmu__<digest>.rider``).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import control  # noqa: TID252 - relative: the package works under any name
from ..manoeuvres import make_path  # noqa: TID252
from ..schedule import (  # noqa: TID252
    Matrices,
    NoStabilizingGainError,
    NoSteadyTurnError,
    ScheduleError,
    checked_canonical,
    coupling_problem,
    grid_problem,
)
from ._kernels import KERNELS, KernelError, Library

__all__ = ["KernelError", "NativeRider", "RiderStruct", "Schedule", "build", "gain_schedule", "library",
           "unavailable_reason"]

HERE = Path(__file__).resolve().parent
KERNEL = KERNELS["rider.native"].at(HERE)  # its library's name, sources and flags
LIBRARY = KERNEL.library
VERSION = 2
N_MEASUREMENTS = 8
N_OUTPUTS = 7
# The outputs of rk_commands and rk_step, in their order.
OUTPUT_NAMES = ("steer_torque", "drive_torque", "roll_reference", "heading_reference", "lateral_error",
                "path_x", "path_y")

# Status codes of rider_kernel.h.
OK, MEASUREMENT, STEP, OUTPUT, STATE, RIDER, SCHEDULE, NO_TURN, NO_LQR = range(9)

_MEASUREMENT_NAMES = ("x", "y", "yaw", "roll", "roll_rate", "steer", "steer_rate", "speed")


_D = ctypes.c_double
_P = ctypes.POINTER(ctypes.c_double)


class RiderStruct(ctypes.Structure):
    """``rk_rider`` of rider_kernel.h: the settings used per step, the path, the gain table, the state."""

    _fields_ = (
        *((name, _D) for name in (
            "target_speed", "max_steer_torque", "max_drive_torque", "speed_kp", "speed_ki",
            "speed_tracking_time", "gain_speed_min", "preview_time", "min_preview_distance",
            "heading_time", "curvature_preview_time", "max_roll_reference", "g",
            "start_x", "start_y", "start_yaw", "cos0", "sin0")),
        ("maneuver", ctypes.c_int),
        *((name, _D) for name in (
            "path_start", "lane_offset", "lane_change_length", "turn_radius", "slalom_amplitude",
            "slalom_wavelength")),
        ("n", ctypes.c_long),
        ("grid", _P), ("gains", _P), ("feedforward", _P),
        ("t", _D),
        ("drive_integral", _D),
    )


# build(out=None): compile the kernel into out, by default LIBRARY (make, python -m rider.native)
build = KERNEL.build


def _bind(lib: ctypes.CDLL) -> ctypes.CDLL:
    d, p, rider = ctypes.c_double, _P, ctypes.POINTER(RiderStruct)
    lib.rk_version.argtypes = []
    lib.rk_version.restype = ctypes.c_int
    lib.rk_sizeof_rider.argtypes = []
    lib.rk_sizeof_rider.restype = ctypes.c_size_t
    lib.rk_commands.argtypes = [rider, p, p]
    lib.rk_derivatives.argtypes = [rider, p, p]
    lib.rk_advance.argtypes = [rider, d, p]
    lib.rk_step.argtypes = [rider, d, p, p]
    lib.rk_gain_schedule.argtypes = [p, d, p, ctypes.c_long, p, d, p, p, p, ctypes.POINTER(ctypes.c_long)]
    for name in ("rk_commands", "rk_derivatives", "rk_advance", "rk_step", "rk_gain_schedule"):
        getattr(lib, name).restype = ctypes.c_int
    return lib


# the kernel in this process: LIBRARY, else the per-user cache's copy, compiled there on first use;
# library() is the loaded kernel or None, unavailable_reason() why it is None ('' if it is not)
_library = Library(KERNEL, _bind, {"rk_version": VERSION, "rk_sizeof_rider": ctypes.sizeof(RiderStruct)})
library = _library.load
unavailable_reason = _library.why_not


def _doubles(values: Sequence[float]) -> ctypes.Array:
    return (ctypes.c_double * max(1, len(values)))(*values)


class Schedule:
    """A gain table as plain floats: ``speeds``, ``gains`` (rows of 4), ``feedforward`` (rows of 2).

    What :func:`gain_schedule` returns; ``lqr.GainSchedule`` has the same three attributes.
    """

    def __init__(self, speeds: Sequence[float], gains: Sequence[Sequence[float]],
                 feedforward: Sequence[Sequence[float]]) -> None:
        self.speeds = tuple(float(v) for v in speeds)
        self.gains = tuple(tuple(float(x) for x in row) for row in gains)
        self.feedforward = tuple(tuple(float(x) for x in row) for row in feedforward)


# the tables made in this process, by what determines them (a sweep builds the same rider again and
# again), the least recently used dropped first: enough for a sweep whose fastest axis is a rider
# setting of a few hundred values (each table about 20 kB), which a smaller cache made anew every case
_SCHEDULES: dict[tuple, Schedule] = {}
_SCHEDULES_KEPT = 256


def gain_schedule(canonical: Sequence[Any], g: float, speeds: Sequence[float], *,
                  weights: Sequence[float] = (1.0, 1.0, 1.0, 1.0), r: float = 1.0,
                  hand: Sequence[float] | None = None) -> Schedule:
    """``lqr.GainSchedule``'s table, computed in C (no numpy); the same ones are made once per process.

    Parameters
    ----------
    canonical : (M, C1, K0, K2)
        The linearized bicycle.
    g : float
        Gravitational acceleration [m/s^2].
    speeds : sequence of float
        Increasing grid speeds [m/s].
    weights, r : as for ``lqr.lqr``
        Q = diag(weights), R = r.
    hand : 4 floats, or None
        Gains to use at every speed instead of the LQR (the hand-tuned law).

    Raises
    ------
    ValueError
        As ``lqr.GainSchedule``: no steady turn within the grid, no stabilizing
        Riccati solution, a grid that is not increasing.
    KernelError
        The kernel is not available.
    """
    mats = checked_canonical(canonical)
    grid = tuple(float(v) for v in speeds)
    key = (mats, float(g), grid, tuple(float(w) for w in weights), float(r),
           None if hand is None else tuple(float(x) for x in hand))
    cached = _SCHEDULES.pop(key, None)
    if cached is not None:
        _SCHEDULES[key] = cached  # the most recently used, last
        return cached
    problem = grid_problem(grid)
    if problem:
        raise ScheduleError(problem)
    problem = coupling_problem(mats, g, grid)
    if problem:
        raise NoSteadyTurnError(problem)
    lib = library()
    if lib is None:
        raise KernelError(unavailable_reason())
    n = len(grid)
    flat = [x for m in mats for row in m for x in row]
    gains, feedforward, at = (ctypes.c_double * (4 * n))(), (ctypes.c_double * (2 * n))(), ctypes.c_long(-1)
    status = lib.rk_gain_schedule(_doubles(flat), float(g), _doubles(grid), n, _doubles(key[3]), float(r),
                                  None if hand is None else _doubles(key[5]), gains, feedforward,
                                  ctypes.byref(at))
    if status != OK:
        v = grid[at.value] if 0 <= at.value < n else math.nan
        if status == NO_TURN:
            msg = f"v = {v!r}: the linear model has no steady turn at this speed"
            raise NoSteadyTurnError(msg)
        if status == NO_LQR:
            msg = f"v = {v!r}: the Riccati equation has no stabilizing solution at this speed"
            raise NoStabilizingGainError(msg)
        msg = "the speed grid must hold at least two increasing speeds"
        raise ScheduleError(msg)
    table = Schedule(grid, [gains[4 * i:4 * i + 4] for i in range(n)],
                     [feedforward[2 * i:2 * i + 2] for i in range(n)])
    if len(_SCHEDULES) >= _SCHEDULES_KEPT:
        _SCHEDULES.pop(next(iter(_SCHEDULES)))
    _SCHEDULES[key] = table
    return table


class NativeRider:
    """``control.Rider`` with the per-step arithmetic in C (the same results, bit for bit).

    Parameters
    ----------
    settings : control.RiderSettings
        Manoeuvre, saturations and tuning.
    canonical : (M, C1, K0, K2)
        Meijaard's canonical matrices of the bicycle.
    g : float
        Gravitational acceleration [m/s^2] (> 0).
    start : control.Measurements
        The bicycle's pose at initialization (the path is laid out from it).

    Raises
    ------
    KernelError
        The native kernel is not available.
    ValueError, TypeError
        As ``control.Rider`` (which is built to validate the arguments and
        compute the gain table).

    Notes
    -----
    The internal state is the speed loop's integral (:attr:`drive_integral`)
    and the time of the state (:attr:`t`, 0 at construction; set by
    :meth:`step` and :meth:`advance`).  Measurements are
    ``control.Measurements`` or, for :meth:`outputs` and :meth:`step`, also
    a sequence of the 8 values in its field order.  Non-finite measurements
    raise the ValueError of ``Measurements.check``; where the law itself
    would give a non-finite output (only for absurd measurements, such as
    positions near the largest float) a ValueError is raised too.
    """

    def __init__(self, settings: control.RiderSettings, canonical: Sequence[Any], g: float,
                 start: control.Measurements, schedule: Any = None) -> None:
        lib = library()
        if lib is None:
            raise KernelError(unavailable_reason())
        control.check_arguments(settings, g, start)
        mats: Matrices = checked_canonical(canonical)
        s = settings
        if schedule is None:
            try:
                if s.controller == 1:
                    weights, r = s.lqr_weights()
                    schedule = gain_schedule(mats, float(g), s.speed_grid(), weights=weights, r=r)
                else:
                    hand = (-s.hand_roll_gain, s.hand_steer_gain, -s.hand_roll_rate_gain,
                            s.hand_steer_rate_gain)
                    schedule = gain_schedule(mats, float(g), s.speed_grid(), hand=hand)
            except ScheduleError as err:
                raise ValueError(control.schedule_problem(s, err, mats, float(g))) from err
        self._lib = lib
        self.settings = s
        self.canonical = mats
        self.g = float(g)
        self.start = start
        self.schedule = schedule
        self.path = make_path(
            s.maneuver, s.target_speed * s.maneuver_start, lane_offset=s.lane_offset,
            lane_change_length=s.lane_change_length, turn_radius=s.turn_radius,
            slalom_amplitude=s.slalom_amplitude, slalom_wavelength=s.slalom_wavelength)
        speeds = [float(v) for v in schedule.speeds]
        # the table as plain floats; kept alive as long as the struct points to it
        self._grid = _doubles(speeds)
        self._gains = _doubles([float(x) for row in schedule.gains for x in row])
        self._feedforward = _doubles([float(x) for row in schedule.feedforward for x in row])
        self._struct = RiderStruct(
            target_speed=s.target_speed, max_steer_torque=s.max_steer_torque,
            max_drive_torque=s.max_drive_torque, speed_kp=s.speed_kp, speed_ki=s.speed_ki,
            speed_tracking_time=s.speed_tracking_time, gain_speed_min=s.gain_speed_min,
            preview_time=s.preview_time, min_preview_distance=s.min_preview_distance,
            heading_time=s.heading_time, curvature_preview_time=s.curvature_preview_time,
            max_roll_reference=s.max_roll_reference, g=self.g,
            start_x=float(start.x), start_y=float(start.y), start_yaw=float(start.yaw),
            cos0=math.cos(start.yaw), sin0=math.sin(start.yaw),  # as control.Rider computes them
            maneuver=s.maneuver, path_start=float(s.target_speed * s.maneuver_start),  # as make_path
            lane_offset=s.lane_offset, lane_change_length=s.lane_change_length, turn_radius=s.turn_radius,
            slalom_amplitude=s.slalom_amplitude, slalom_wavelength=s.slalom_wavelength,
            n=len(speeds), grid=ctypes.cast(self._grid, _P), gains=ctypes.cast(self._gains, _P),
            feedforward=ctypes.cast(self._feedforward, _P), t=0.0, drive_integral=0.0)
        self._ref = ctypes.byref(self._struct)
        self._m = (ctypes.c_double * N_MEASUREMENTS)()
        self._out = (ctypes.c_double * N_OUTPUTS)()
        self._dx = (ctypes.c_double * 1)()

    # -- the state ---------------------------------------------------------------------------------
    @property
    def drive_integral(self) -> float:
        """The speed loop's integral term [N m] (the rider's internal state)."""
        return self._struct.drive_integral

    @drive_integral.setter
    def drive_integral(self, value: float) -> None:
        self._struct.drive_integral = float(value)

    @property
    def t(self) -> float:
        """Time of the state [s]: where :meth:`step` advances from."""
        return self._struct.t

    @t.setter
    def t(self, value: float) -> None:
        value = float(value)
        if not math.isfinite(value):
            msg = f"t = {value!r}: must be finite"
            raise ValueError(msg)
        self._struct.t = value

    def state_vector(self) -> list[float]:
        """The internal state as a list (the order of :meth:`derivatives`)."""
        return [self.drive_integral]

    def set_state_vector(self, values: Sequence[float]) -> None:
        """Set the internal state from a list in the order of :meth:`derivatives`."""
        (self.drive_integral,) = (float(v) for v in values)

    def get_state(self) -> dict[str, Any]:
        """The complete internal state, as ``control.Rider.get_state`` (either restores it)."""
        return {"version": control.STATE_VERSION, "drive_integral": self.drive_integral}

    def set_state(self, d: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` (of this class or of ``control.Rider``)."""
        self.drive_integral = control.checked_state(d)

    # -- the law -------------------------------------------------------------------------------------
    def _load(self, m: control.Measurements | Sequence[float]) -> ctypes.Array:
        """The measurements in the C array (ValueError if one is not a finite number)."""
        if isinstance(m, control.Measurements):
            m.check()
            self._m[:] = (m.x, m.y, m.yaw, m.roll, m.roll_rate, m.steer, m.steer_rate, m.speed)
            return self._m
        values = tuple(m)
        if len(values) != N_MEASUREMENTS:
            names = ", ".join(_MEASUREMENT_NAMES)
            msg = f"measurements = {values!r}: must be {N_MEASUREMENTS} values ({names})"
            raise ValueError(msg)
        try:
            self._m[:] = values
        except TypeError:
            control.Measurements(*values).check()  # names the culprit
            raise
        return self._m

    def _fail(self, status: int, what: str, m: object, h: float | None = None) -> None:
        if status == MEASUREMENT:
            values = m if isinstance(m, control.Measurements) else control.Measurements(*m)  # type: ignore[misc]
            values.check()
        if status == STEP:
            msg = f"h = {h!r}: must be a non-negative finite step"
            raise ValueError(msg)
        if status == STATE:
            msg = f"{what}: the speed loop's integral would not be finite at {m!r}"
            raise ValueError(msg)
        if status == RIDER:
            msg = "the native rider's struct is not valid"
            raise KernelError(msg)
        msg = f"{what}: the rider's outputs are not finite at {m!r}"
        raise ValueError(msg)

    def outputs(self, m: control.Measurements | Sequence[float]) -> list[float]:
        """The 7 outputs at ``m`` in one C call (the order of :data:`OUTPUT_NAMES`).

        Steer and drive torque [N m], roll and heading reference [rad],
        lateral error [m], path point X and Y [m].
        """
        status = self._lib.rk_commands(self._ref, self._load(m), self._out)
        if status:
            self._fail(status, "outputs", m)
        return self._out[:]

    def commands(self, t: float, m: control.Measurements) -> control.Commands:  # noqa: ARG002
        """Steer and drive torques (saturated) and the references, at the measurements ``m``."""
        out = self.outputs(m)
        return control.Commands(steer_torque=out[0], drive_torque=out[1], roll_reference=out[2],
                                heading_reference=out[3], lateral_error=out[4])

    def references(self, m: control.Measurements) -> tuple[float, float, float]:
        """Outer loop: (roll reference, heading reference, lateral error)."""
        out = self.outputs(m)
        return out[2], out[3], out[4]

    def path_point(self, m: control.Measurements) -> tuple[float, float]:
        """Inertial (X, Y) [m] of the path point closest to the rear contact."""
        out = self.outputs(m)
        return out[5], out[6]

    def derivatives(self, t: float, m: control.Measurements) -> list[float]:  # noqa: ARG002
        """Time derivative of the internal state [drive_integral] at the measurements ``m``."""
        status = self._lib.rk_derivatives(self._ref, self._load(m), self._dx)
        if status:
            self._fail(status, "derivatives", m)
        return [self._dx[0]]

    def advance(self, t: float, h: float, m: control.Measurements) -> None:
        """Advance the internal state over [t, t + h] with ``m`` held (exact solution); :attr:`t` = t + h."""
        if not (math.isfinite(h) and h >= 0.0):
            msg = f"h = {h!r}: must be a non-negative finite step"
            raise ValueError(msg)
        status = self._lib.rk_advance(self._ref, h, self._load(m))
        if status:
            self._fail(status, "advance", m, h)
        t_end = t + h
        if math.isfinite(t_end):
            self._struct.t = t_end

    def step(self, t_end: float, m: control.Measurements | Sequence[float]) -> list[float]:
        """One ``rk_step``: advance from :attr:`t` to ``t_end`` with ``m`` held, then the outputs at ``m``.

        Returns the 7 outputs of :meth:`outputs`; on a ValueError (bad
        measurement, ``t_end`` before :attr:`t`, a non-finite result) the
        state is unchanged.
        """
        status = self._lib.rk_step(self._ref, t_end, self._load(m), self._out)
        if status:
            self._fail(status, "step", m, t_end - self._struct.t)
        return self._out[:]

    # -- for the FMU's front ---------------------------------------------------------------------------
    @property
    def step_function_address(self) -> int:
        """Address of ``int rk_step(rk_rider *, double t_end, const double *m, double *out)``."""
        return ctypes.cast(self._lib.rk_step, ctypes.c_void_p).value

    @property
    def context_address(self) -> int:
        """Address of this rider's ``rk_rider`` struct (valid as long as this object lives)."""
        return ctypes.addressof(self._struct)

    @property
    def context_size(self) -> int:
        """``sizeof(rk_rider)``: what a memcpy saves and restores the complete state with."""
        return ctypes.sizeof(self._struct)


def main() -> int:
    """``python -m rider.native``: build the kernel next to its sources."""
    print(build())  # noqa: T201 - a command
    return 0
