"""The paper's zero-caster bicycle (Frosali and Ricci, section 9): public API.

The simplified model the paper derives its equations of motion for: caster
angle eps = 0, pitch mu = 0, fork offset d = 0, equal knife-edge wheels
(R = Rf), and the paper's constraints (11)::

    v_r = R chi',  v_perp = 0,  yaw' = v_r tan(steer) / l,  chi_a' = chi' / cos(steer),

where chi is ``rear_wheel_angle`` and chi_a ``front_wheel_angle``.  The
equations come from the paper's constrained Lagrangian and the nonholonomic
Lagrange equations (``derivation/seed.py``, generated into
``_seed_generated``), derived independently of the exact model in
:mod:`bicycle.model`.

The model is an approximation of the exact zero-caster Whipple bicycle: its
yaw constraint ignores the lean and mu = 0 ignores the pitch that a leaned,
steered front wheel needs, so it agrees with :mod:`bicycle.model` to first
order about upright, straight running (:func:`canonical_matrices` equals
:func:`bicycle.linear.canonical_matrices` of ``params.to_benchmark()``) and
departs from it at larger lean and steer (``docs/seed-vs-exact.md``).

Only numpy and the standard library are used.

Examples
--------
>>> from bicycle import FrosaliRicciParameters
>>> from bicycle.seed_model import SeedState, derivatives
>>> p = FrosaliRicciParameters(R=0.3, Rf=0.3, l=1.0, h=0.3, d=0.0, eps=0.0, m1=2.0,
...     m2=85.0, m3=3.0, m4=4.0, I1=0.06, I2=0.12, I3=9.2, I4=11.0, I5=0.06, I6=0.12,
...     I7=0.06, I8=0.007)
>>> s = SeedState(roll=0.1, rear_wheel_rate=5.0 / 0.3)
>>> d = derivatives(p, s)
>>> round(d.x, 12), d.yaw
(5.0, 0.0)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from types import ModuleType
from typing import Any

import numpy as np

from . import _seed_generated
from ._fields import NamedFields
from .eom import _inverse3
from .integrator import DormandPrince
from .linear import canonical_from_jacobians, complex_module
from .parameters import FrosaliRicciParameters

__all__ = [
    "SeedInputs",
    "SeedState",
    "SeedTrajectory",
    "accelerations",
    "canonical_matrices",
    "check_assumptions",
    "derivatives",
    "energy",
    "simulate",
]

STATE_NAMES = ("x", "y", "yaw", "roll", "steer", "rear_wheel_angle", "front_wheel_angle",
               "roll_rate", "steer_rate", "rear_wheel_rate")
INPUT_NAMES = ("steer_torque", "roll_torque", "drive_torque")

_H = 1e-30  # complex-step perturbation
_HALF_PI = 0.5 * math.pi


@dataclass(frozen=True)
class SeedState(NamedFields):
    """State of the zero-caster model (the conventions of ``docs/conventions.md``).

    There is no pitch (mu = 0).  The rear wheel angle is the paper's chi, the
    front wheel angle its chi_a; the forward speed of the rear contact is
    ``R * rear_wheel_rate``.  The derivative returned by :func:`derivatives`
    is a ``SeedState`` too, each field holding the time derivative of the
    field of the same name.

    Parameters
    ----------
    x, y : float
        Rear contact point [m].
    yaw, roll, steer : float
        theta, alpha, psi [rad].
    rear_wheel_angle, front_wheel_angle : float
        chi, chi_a [rad], relative to the rear and front frame.
    roll_rate, steer_rate, rear_wheel_rate : float
        alpha', psi', chi' [rad/s].
    """

    KIND = "state field"

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    roll: float = 0.0
    steer: float = 0.0
    rear_wheel_angle: float = 0.0
    front_wheel_angle: float = 0.0
    roll_rate: float = 0.0
    steer_rate: float = 0.0
    rear_wheel_rate: float = 0.0


@dataclass(frozen=True)
class SeedInputs(NamedFields):
    """Generalized inputs [N m]: steer torque (on psi), roll torque (on alpha), drive torque (on chi)."""

    steer_torque: float = 0.0
    roll_torque: float = 0.0
    drive_torque: float = 0.0

    @classmethod
    def from_any(cls, value: Any) -> SeedInputs:
        """Accept SeedInputs, None (all zero), a mapping, a sequence, or an object with the fields.

        A ``lateral_force`` (of :class:`bicycle.model.Inputs`) is accepted
        only when zero: this model has no such input.
        """
        if value is None or isinstance(value, (SeedInputs, Sequence, np.ndarray)):
            return super().from_any(value)
        values = (dict(value) if isinstance(value, Mapping) else
                  {n: getattr(value, n) for n in (*INPUT_NAMES, "lateral_force") if hasattr(value, n)})
        lateral = float(values.pop("lateral_force", 0.0))
        if lateral != 0.0:
            msg = f"lateral_force = {lateral!r}: the seed model has no lateral force input"
            raise ValueError(msg)
        return super().from_any(values)


def check_assumptions(params: FrosaliRicciParameters) -> None:
    """Raise ValueError unless ``params`` satisfy the paper's assumptions eps = 0, d = 0, R = Rf.

    Raises
    ------
    TypeError
        If ``params`` is not a :class:`FrosaliRicciParameters`.
    ValueError
        Naming the first field that violates an assumption, and its value.
    """
    if not isinstance(params, FrosaliRicciParameters):
        msg = f"expected FrosaliRicciParameters, got {type(params).__name__}"
        raise TypeError(msg)
    if params.eps != 0.0:
        msg = f"eps = {params.eps!r}: the seed model assumes zero caster angle (eps = 0)"
        raise ValueError(msg)
    if params.d != 0.0:
        msg = f"d = {params.d!r}: the seed model assumes no fork offset (d = 0)"
        raise ValueError(msg)
    if params.Rf != params.R:
        msg = f"Rf = {params.Rf!r}: the seed model assumes equal wheels (Rf = R = {params.R!r})"
        raise ValueError(msg)


class _Seed:
    """The generated equations for one parameter set (float or complex arithmetic)."""

    def __init__(self, params: FrosaliRicciParameters, generated: ModuleType = _seed_generated) -> None:
        check_assumptions(params)
        self.gen = generated
        self.k = generated.constants(tuple(float(getattr(params, f.name))
                                           for f in dataclasses.fields(params)))
        self.R = params.R
        self.l = params.l

    def base_accelerations(self, roll: Any, steer: Any, u_roll: Any, u_rear: Any, u_steer: Any,
                           inputs: tuple[Any, Any, Any] = (0.0, 0.0, 0.0)) -> tuple[Any, Any, Any]:
        """(roll, rear wheel, steer) accelerations: solve M r'' = F."""
        m00, m01, m02, m11, m12, m22, f0, f1, f2 = self.gen.dynamics(
            roll, steer, u_roll, u_rear, u_steer, *inputs, self.k)
        n00, n01, n02, n10, n11, n12, n20, n21, n22 = _inverse3(
            m00, m01, m02, m01, m11, m12, m02, m12, m22)
        return (n00 * f0 + n01 * f1 + n02 * f2, n10 * f0 + n11 * f1 + n12 * f2,
                n20 * f0 + n21 * f1 + n22 * f2)


@lru_cache(maxsize=64)
def _seed(params: FrosaliRicciParameters) -> _Seed:
    return _Seed(params)


def _check_state(state: SeedState) -> None:
    for name, value in state.to_dict().items():
        if not math.isfinite(value):
            msg = f"state {name} = {value!r}: must be finite"
            raise ValueError(msg)
    if not abs(state.steer) < _HALF_PI:
        msg = (f"state steer = {state.steer!r}: must lie in (-pi/2, pi/2) "
               "(the constraint yaw' = v tan(steer) / l is singular there)")
        raise ValueError(msg)


def accelerations(params: FrosaliRicciParameters, state: Any,
                  inputs: Any = None) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Speeds and accelerations, in the layout of :func:`bicycle.model.accelerations`.

    Parameters
    ----------
    params : FrosaliRicciParameters
        The bicycle; must satisfy eps = 0, d = 0, Rf = R.
    state : SeedState, mapping, sequence or object with the fields
        The state.
    inputs : SeedInputs, mapping, sequence or None
        None means no torques.

    Returns
    -------
    speeds, accelerations : tuple of 6 floats each
        (roll, steer, rear wheel, yaw, pitch, front wheel) rates and their
        time derivatives; pitch, its rate and acceleration are zero (mu = 0).
        The forward speed of the rear contact is ``R * speeds[2]``.
    """
    s = SeedState.from_any(state)
    _check_state(s)
    seed = _seed(params)
    a_roll, a_rear, a_steer = seed.base_accelerations(
        s.roll, s.steer, s.roll_rate, s.rear_wheel_rate, s.steer_rate,
        SeedInputs.from_any(inputs).as_tuple())
    tan_s, cos_s = math.tan(s.steer), math.cos(s.steer)
    sec2 = 1.0 / (cos_s * cos_s)
    u_rear, u_steer = s.rear_wheel_rate, s.steer_rate
    u_yaw = seed.R / seed.l * u_rear * tan_s
    u_front = u_rear / cos_s
    a_yaw = seed.R / seed.l * (a_rear * tan_s + u_rear * u_steer * sec2)
    a_front = a_rear / cos_s + u_rear * u_steer * tan_s / cos_s
    return ((s.roll_rate, u_steer, u_rear, u_yaw, 0.0, u_front),
            (a_roll, a_steer, a_rear, a_yaw, 0.0, a_front))


def derivatives(params: FrosaliRicciParameters, state: Any, inputs: Any = None) -> SeedState:
    """Time derivative of every state field.

    Parameters
    ----------
    params : FrosaliRicciParameters
        The bicycle; must satisfy eps = 0, d = 0, Rf = R.
    state : SeedState, mapping, sequence or object with the fields
        The state.
    inputs : SeedInputs, mapping, sequence or None
        None means no torques.

    Returns
    -------
    SeedState
        ``d.x`` is the X velocity of the rear contact, ``d.yaw`` the yaw
        rate, ``d.roll_rate`` the roll acceleration, and so on.
    """
    s = SeedState.from_any(state)
    (u_roll, u_steer, u_rear, u_yaw, _, u_front), (a_roll, a_steer, a_rear, *_) = accelerations(
        params, s, inputs)
    v = params.R * u_rear
    return SeedState(x=v * math.cos(s.yaw), y=v * math.sin(s.yaw), yaw=u_yaw, roll=u_roll,
                     steer=u_steer, rear_wheel_angle=u_rear, front_wheel_angle=u_front,
                     roll_rate=a_roll, steer_rate=a_steer, rear_wheel_rate=a_rear)


def energy(params: FrosaliRicciParameters, state: Any) -> tuple[float, float]:
    """Kinetic and potential energy [J] (potential zero with every mass centre on the ground)."""
    s = SeedState.from_any(state)
    _check_state(s)
    seed = _seed(params)
    kinetic, potential = seed.gen.energy(s.roll, s.steer, s.roll_rate, s.rear_wheel_rate,
                                         s.steer_rate, seed.k)
    return kinetic, potential


# -- linearization -----------------------------------------------------------------


def _lateral_jacobian(seed: _Seed, v: float) -> np.ndarray:
    """d(roll acc, steer acc)/d(roll, steer, roll rate, steer rate, roll torque, steer torque)."""
    u_rear = v / seed.R
    jac = np.zeros((2, 6))
    for j in range(6):
        z = [0.0] * 6
        z[j] = complex(0.0, _H)
        roll, steer, u_roll, u_steer, t_roll, t_steer = z
        a_roll, _, a_steer = seed.base_accelerations(roll, steer, u_roll, u_rear, u_steer,
                                                     (t_steer, t_roll, 0.0))
        jac[0, j] = a_roll.imag / _H
        jac[1, j] = a_steer.imag / _H
    return jac


def canonical_matrices(params: FrosaliRicciParameters) -> tuple[np.ndarray, np.ndarray,
                                                                np.ndarray, np.ndarray]:
    """Meijaard's (M, C1, K0, K2) of the seed model linearized about upright, straight running.

    ``M q'' + v C1 q' + (g K0 + v^2 K2) q = f`` with q = (roll, steer) and
    f = (roll torque, steer torque), v = R chi'.  Complex-step derivatives of
    the nonlinear accelerations at v = 0 and v = 1 with g = 1, as in
    :func:`bicycle.linear.canonical_matrices`.

    Parameters
    ----------
    params : FrosaliRicciParameters
        The bicycle; must satisfy eps = 0, d = 0, Rf = R.

    Returns
    -------
    M, C1, K0, K2 : ndarray, shape (2, 2)
    """
    seed = _Seed(dataclasses.replace(params, g=1.0), complex_module("_seed_generated"))
    return canonical_from_jacobians(_lateral_jacobian(seed, 0.0), _lateral_jacobian(seed, 1.0))


# -- simulation --------------------------------------------------------------------


@dataclass
class SeedTrajectory:
    """Result of :func:`simulate`: times and states (one row per time, ``STATE_NAMES`` order)."""

    t: np.ndarray
    states: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        """Time history of one state field."""
        return self.states[:, STATE_NAMES.index(name)]

    def state(self, index: int) -> SeedState:
        """The state at output ``index``."""
        return SeedState(*(float(v) for v in self.states[index]))


def _rhs(params: FrosaliRicciParameters, inputs: SeedInputs) -> Callable[[float, Sequence[float]],
                                                                           list[float]]:
    """Right-hand side ``f(t, y)`` in ``STATE_NAMES`` order, inputs held constant."""
    seed = _seed(params)
    r_over_l, radius = params.R / params.l, params.R
    torques = inputs.as_tuple()

    def rhs(_t: float, y: Sequence[float]) -> list[float]:
        yaw, roll, steer, u_roll, u_steer, u_rear = y[2], y[3], y[4], y[7], y[8], y[9]
        if not abs(steer) < _HALF_PI:
            # the constraints are singular: non-finite derivatives make the
            # integrator shorten the step, and fail if the solution gets there
            return [math.nan] * len(STATE_NAMES)
        a_roll, a_rear, a_steer = seed.base_accelerations(roll, steer, u_roll, u_rear, u_steer,
                                                          torques)
        v = radius * u_rear
        cos_s = math.cos(steer)
        return [v * math.cos(yaw), v * math.sin(yaw), r_over_l * u_rear * math.tan(steer),
                u_roll, u_steer, u_rear, u_rear / cos_s, a_roll, a_steer, a_rear]

    return rhs


def simulate(params: FrosaliRicciParameters, state0: Any, t_end: float, dt_output: float = 0.01,
             inputs: Any = None, rtol: float = 1e-8, atol: float = 1e-10) -> SeedTrajectory:
    """Integrate the seed model from ``state0`` to ``t_end`` with constant inputs.

    Parameters
    ----------
    params : FrosaliRicciParameters
        The bicycle; must satisfy eps = 0, d = 0, Rf = R.
    state0 : SeedState, mapping, sequence or object with the fields
        Initial state.
    t_end : float
        End time [s].
    dt_output : float
        Output interval [s]; the integrator's own steps are error controlled.
    inputs : SeedInputs, mapping, sequence or None
        Constant inputs; None means none.
    rtol, atol : float
        Error tolerances of the Dormand-Prince 5(4) integrator
        (:class:`bicycle.integrator.DormandPrince`).

    Returns
    -------
    SeedTrajectory

    Raises
    ------
    bicycle.integrator.IntegrationError
        If the steer angle reaches +-pi/2, where the constraints are singular.
    """
    s = SeedState.from_any(state0)
    _check_state(s)
    solver = DormandPrince(_rhs(params, SeedInputs.from_any(inputs)), 0.0, s.as_tuple(),
                           rtol=rtol, atol=atol)
    n = math.floor(t_end / dt_output + 1e-9)
    times = [k * dt_output for k in range(n + 1)]
    if times[-1] < t_end - 1e-12:
        times.append(t_end)
    rows = [s.as_tuple()]
    for t in times[1:]:
        solver.advance_to(t)
        rows.append(tuple(solver.y))
    return SeedTrajectory(np.array(times), np.array(rows))
