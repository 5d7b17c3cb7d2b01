"""The nonlinear Carvallo-Whipple bicycle with trail: public API.

Four rigid bodies (rear wheel, rear frame with rider, front frame, front
wheel), knife-edge wheels rolling without slip on flat ground, general inertia
tensors of the frames, steer-axis tilt and trail; Meijaard et al. (2007)
parameters, Frosali-Ricci coordinates and sign conventions
(``docs/conventions.md``).  The equations come from Kane's method
(``derivation/whipple.py``); see :mod:`bicycle.eom` for how the constraints
are imposed.

Examples
--------
>>> from bicycle import BenchmarkParameters
>>> from bicycle.model import initial_state, derivatives
>>> p = BenchmarkParameters.benchmark()
>>> s = initial_state(p, speed=5.0, roll=0.1)
>>> d = derivatives(p, s)
>>> round(d.roll, 12) == round(s.roll_rate, 12)
True
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any, ClassVar

from . import native
from ._fields import NamedFields
from .eom import PitchError, Whipple
from .integrator import DormandPrince, NativeDormandPrince
from .native import resolve_backend
from .parameters import INPUT_TABLE, STATE_TABLE, BenchmarkParameters

if TYPE_CHECKING:  # numpy is imported where arrays are made: an FMU's steps need none
    import numpy as np

__all__ = [
    "Inputs",
    "State",
    "Trajectory",
    "accelerations",
    "derivatives",
    "energy",
    "front_contact",
    "initial_state",
    "simulate",
    "speed",
    "whipple",
]

STATE_NAMES = tuple(name for name, _, _ in STATE_TABLE)
INPUT_NAMES = tuple(name for name, _, _ in INPUT_TABLE)


@dataclass(frozen=True)
class State(NamedFields):
    """State of the bicycle, in ``STATE_TABLE`` order (``docs/conventions.md``).

    ``pitch`` is a dependent coordinate: build consistent states with
    :func:`initial_state`.  The derivative returned by :func:`derivatives`
    is a ``State`` as well, each field holding the time derivative of the
    field of the same name.  ``State.from_any`` accepts a State, a mapping by
    name, a sequence in table order or an object with the fields.
    """

    KIND: ClassVar[str] = "state field"

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    steer: float = 0.0
    rear_wheel_angle: float = 0.0
    front_wheel_angle: float = 0.0
    roll_rate: float = 0.0
    steer_rate: float = 0.0
    rear_wheel_rate: float = 0.0


@dataclass(frozen=True)
class Inputs(NamedFields):
    """Generalized inputs (``docs/conventions.md``): torques [N m] and a lateral force [N]."""

    KIND: ClassVar[str] = "input"

    steer_torque: float = 0.0
    roll_torque: float = 0.0
    drive_torque: float = 0.0
    lateral_force: float = 0.0


def whipple(params: BenchmarkParameters, backend: str | None = None) -> Whipple:
    """The (cached) numerical equations for one parameter set.

    ``backend``: ``"native"``, ``"python"`` or None (the default of
    ``bicycle.native.resolve_backend``).
    """
    return _whipple(params, resolve_backend(backend))


@lru_cache(maxsize=64)
def _whipple(params: BenchmarkParameters, backend: str) -> Whipple:
    return Whipple(params, backend=backend)


def _check_finite(kind: str, fields: NamedFields) -> None:
    for name, value in fields.to_dict().items():
        if not math.isfinite(value):
            msg = f"{kind} {name} = {value!r}: must be finite"
            raise ValueError(msg)


def accelerations(params: BenchmarkParameters, state: Any,
                  inputs: Any = None) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """All six generalized speeds and their derivatives at ``state``.

    Returns
    -------
    speeds, accelerations : tuple of 6 floats each
        (roll, steer, rear wheel, yaw, pitch, front wheel) rates and their
        time derivatives.  ``state.pitch`` is used as given.
    """
    s = State.from_any(state)
    i = Inputs.from_any(inputs)
    _check_finite("state", s)
    _check_finite("input", i)
    return whipple(params).accelerations(s.roll, s.pitch, s.steer, s.roll_rate, s.steer_rate,
                                         s.rear_wheel_rate, i.as_tuple())


def derivatives(params: BenchmarkParameters, state: Any, inputs: Any = None) -> State:
    """Time derivative of every state field.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    state : State, mapping or sequence
        The state; ``pitch`` is used as given (it should satisfy the
        holonomic constraint, see :func:`initial_state`).
    inputs : Inputs, mapping, sequence or None
        None means no torques and no force.

    Returns
    -------
    State
        ``d.yaw`` is the yaw rate, ``d.pitch`` the pitch rate,
        ``d.front_wheel_angle`` the front wheel rate, ``d.roll_rate`` the roll
        acceleration, and so on.
    """
    s = State.from_any(state)
    (u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front), du = accelerations(params, s, inputs)
    v = params.rR * (u_rear + u_pitch)
    return State(x=v * math.cos(s.yaw), y=v * math.sin(s.yaw), yaw=u_yaw, roll=u_roll,
                 pitch=u_pitch, steer=u_steer, rear_wheel_angle=u_rear,
                 front_wheel_angle=u_front, roll_rate=du[0], steer_rate=du[1],
                 rear_wheel_rate=du[2])


def energy(params: BenchmarkParameters, state: Any) -> tuple[float, float]:
    """Kinetic and potential energy [J] (potential zero with every mass centre on the ground)."""
    s = State.from_any(state)
    wh = whipple(params)
    u = (s.roll_rate, s.steer_rate, s.rear_wheel_rate,
         *wh.dependent_speeds(s.roll, s.pitch, s.steer, s.roll_rate, s.steer_rate,
                              s.rear_wheel_rate))
    return wh.energy(s.roll, s.pitch, s.steer, u)


def speed(params: BenchmarkParameters, state: Any) -> float:
    """Forward speed of the rear contact point [m/s]."""
    s = State.from_any(state)
    wh = whipple(params)
    _, u_pitch, _ = wh.dependent_speeds(s.roll, s.pitch, s.steer, s.roll_rate, s.steer_rate,
                                        s.rear_wheel_rate)
    return wh.rear_contact_speed(s.rear_wheel_rate, u_pitch)


def front_contact(params: BenchmarkParameters, state: Any) -> tuple[float, float]:
    """Front contact point (X, Y) in the inertial frame [m]."""
    s = State.from_any(state)
    dx, dy = whipple(params).front_contact(s.yaw, s.roll, s.pitch, s.steer)
    return s.x + dx, s.y + dy


def initial_state(params: BenchmarkParameters, *, speed: float = 0.0, x: float = 0.0,
                  y: float = 0.0, yaw: float = 0.0, roll: float = 0.0, steer: float = 0.0,
                  roll_rate: float = 0.0, steer_rate: float = 0.0,
                  rear_wheel_angle: float = 0.0, front_wheel_angle: float = 0.0) -> State:
    """A consistent state: pitch from the holonomic constraint, rear wheel rate from ``speed``.

    ``speed`` is the forward speed of the rear contact point [m/s]; the rear
    wheel rate is ``speed / rR - pitch_rate``.
    """
    wh = whipple(params)
    pitch = wh.pitch(roll, steer)
    k_roll, k_steer, k_rear = wh.pitch_rate_coefficients(roll, pitch, steer)
    # speed = rR (u_rear + u_pitch), u_pitch = k_roll u_roll + k_steer u_steer + k_rear u_rear
    # (k_rear = 0: pitch depends on roll and steer only)
    u_rear = (speed / params.rR - k_roll * roll_rate - k_steer * steer_rate) / (1.0 + k_rear)
    return State(x=x, y=y, yaw=yaw, roll=roll, pitch=pitch, steer=steer,
                 rear_wheel_angle=rear_wheel_angle, front_wheel_angle=front_wheel_angle,
                 roll_rate=roll_rate, steer_rate=steer_rate, rear_wheel_rate=u_rear)


# -- integration ---------------------------------------------------------------
# The integrated state leaves pitch out: pitch is solved from the holonomic
# constraint at every evaluation, so the constraint holds to machine precision
# instead of drifting.
REDUCED_NAMES = ("x", "y", "yaw", "roll", "steer", "rear_wheel_angle", "front_wheel_angle",
                 "roll_rate", "steer_rate", "rear_wheel_rate")


def reduced_rhs(wh: Whipple, inputs: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
                backend: str | None = None) -> Callable[[float, list[float]], list[float]]:
    """Right-hand side ``f(t, y)`` of the ODE in ``REDUCED_NAMES`` order, inputs held constant.

    ``backend``: ``"native"``, ``"python"``, or None for ``wh``'s own.
    """
    if (backend or wh.backend) == "native":
        return _native_rhs(wh if wh.backend == "native" else Whipple(wh.params, backend="native"), inputs)
    r_r = wh.rR

    def rhs(_t: float, y: Sequence[float]) -> list[float]:
        yaw, roll, steer = y[2], y[3], y[4]
        pitch = wh.pitch(roll, steer)
        (u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front), du = wh.accelerations(
            roll, pitch, steer, y[7], y[8], y[9], inputs)
        v = r_r * (u_rear + u_pitch)
        return [v * math.cos(yaw), v * math.sin(yaw), u_yaw, u_roll, u_steer, u_rear, u_front,
                du[0], du[1], du[2]]

    return rhs


def _native_rhs(wh: Whipple, inputs: tuple[float, ...]) -> Callable[[float, list[float]], list[float]]:
    lib, model = native.raw_library(), native.Model()  # called with ctypes objects only
    ctypes.pointer(model)[0] = wh.model
    model.inputs[:] = [float(v) for v in inputs]
    y_in, dy = (ctypes.c_double * native.N)(), (ctypes.c_double * native.N)()
    ref = ctypes.byref(model)

    def rhs(_t: float, y: Sequence[float]) -> list[float]:
        y_in[:] = y
        status = lib.bk_rhs(ref, y_in, dy)
        if status == native.OK:
            return dy[:]
        if status == native.PITCH:
            msg = f"no pitch puts the front wheel on the ground at roll = {y[3]!r}, steer = {y[4]!r}"
            raise PitchError(msg)
        msg = "singular 3 x 3 matrix"
        raise ZeroDivisionError(msg)

    return rhs


def to_reduced(state: State) -> list[float]:
    """The integrated part of a state (pitch left out)."""
    return [getattr(state, n) for n in REDUCED_NAMES]


def from_reduced(wh: Whipple, y: Sequence[float]) -> State:
    """Full state from the integrated part (pitch solved from the constraint)."""
    values = dict(zip(REDUCED_NAMES, (float(v) for v in y)))
    return State(pitch=wh.pitch(values["roll"], values["steer"]), **values)


@dataclass
class Trajectory:
    """Result of :func:`simulate`: times and states (one row per time, ``STATE_TABLE`` order)."""

    t: np.ndarray
    states: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        """Time history of one state field."""
        return self.states[:, STATE_NAMES.index(name)]


def simulate(params: BenchmarkParameters, state: Any, t_end: float, *,
             dt_output: float = 0.01, inputs: Any = None, rtol: float = 1e-8,
             atol: float = 1e-10, backend: str | None = None) -> Trajectory:
    """Integrate the nonlinear model from ``state`` to ``t_end`` with constant inputs.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    state : State or mapping
        Initial state; its pitch is recomputed from the constraint.
    t_end : float
        End time [s].
    dt_output : float
        Output interval [s]; the integrator's own steps are error controlled.
    inputs : Inputs, mapping or None
        Constant inputs.
    rtol, atol : float
        Error tolerances of the Dormand-Prince 5(4) integrator.
    backend : {"native", "python", None}
        Where it runs (None: see ``bicycle.native``); the same algorithm either way.
    """
    wh = whipple(params, backend)
    s = State.from_any(state)
    i = Inputs.from_any(inputs)
    _check_finite("state", s)
    _check_finite("input", i)
    if wh.backend == "native":
        solver = NativeDormandPrince(params.as_tuple(), 0.0, to_reduced(s), rtol=rtol, atol=atol,
                                     inputs=i.as_tuple())
    else:
        solver = DormandPrince(reduced_rhs(wh, i.as_tuple()), 0.0, to_reduced(s), rtol=rtol, atol=atol)
    n = math.floor(t_end / dt_output + 1e-9)
    times = [k * dt_output for k in range(n + 1)]
    if times[-1] < t_end - 1e-12:
        times.append(t_end)
    rows = [from_reduced(wh, solver.y).as_tuple()]
    for t in times[1:]:
        solver.advance_to(t)
        rows.append(from_reduced(wh, solver.y).as_tuple())
    import numpy as np

    return Trajectory(np.array(times), np.array(rows))
