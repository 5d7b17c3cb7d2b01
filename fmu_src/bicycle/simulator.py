"""Time stepping of the nonlinear bicycle for a co-simulation slave (no FMI here).

A :class:`Simulator` holds one bicycle's state and advances it to the end of
each communication step with inputs held constant (zero-order hold):

* an error-controlled Dormand-Prince 5(4) integrator lands exactly on the step
  end;
* pitch is not integrated: it is solved from the holonomic constraint at every
  evaluation, so the front contact stays on the ground to machine precision;
* when |roll| reaches the roll limit the step stops at the crossing (located
  to about 1e-9 s): the bicycle has fallen and the simulation ends there;
* the same when |steer| reaches pi/2, the edge of the model's domain (the
  paper's psi in (-pi/2, pi/2)): the front wheel stands across the frame, as
  in a crash where the front wheel folds under, and the rolling constraints
  are close to their singularity (where the yaw rate they demand is
  unbounded);
* a failed step (the equations cannot be evaluated) leaves the state where it
  was at the start of the step.

Its complete state (integrator included) is a JSON-serializable dict, so a
restored simulator repeats a step bit for bit.  The steps run in the native
kernel (``backend="native"``, the default where it is built) or in Python:
the same algorithm, the same state format, results equal to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .eom import PitchError, Whipple
from .integrator import DormandPrince, IntegrationError, NativeDormandPrince
from .model import REDUCED_NAMES, State, initial_state, reduced_rhs, to_reduced
from .parameters import INPUT_BOUNDS, INPUT_TABLE, OUTPUT_TABLE, BenchmarkParameters

__all__ = ["FALL_EVENTS", "INPUT_NAMES", "OUTPUT_NAMES", "STATE_NAMES", "SimulationError", "Simulator",
           "StepResult", "input_problem", "state_outputs"]

OUTPUT_NAMES = tuple(name for name, _, _ in OUTPUT_TABLE)
_NATIVE_OUTPUTS = tuple(n for n in OUTPUT_NAMES if n != "fallen")  # bk_outputs' order
_ROLL = REDUCED_NAMES.index("roll")
_STEER = REDUCED_NAMES.index("steer")
INPUT_NAMES = tuple(name for name, _, _ in INPUT_TABLE)
_INPUT_LIMITS = tuple(INPUT_BOUNDS[name] for name in INPUT_NAMES)
STEER_LIMIT = 0.5 * math.pi
# The fall event of the rolling constraints: det A_d down to this fraction of its upright value
# (Whipple.singularity_measure; docs/falls.md shows why det A_d and why 2 %).
SINGULARITY_LIMIT = 0.02
# The three fall events (docs/falls.md), in the order of the kernel's event indicators (bk_equations):
# what each one's zero means
FALL_EVENTS = ("the bicycle fell: |roll| reached rollLimit",
               "the bicycle fell: the front wheel turned across the frame (|steer| reached pi/2)",
               "the bicycle fell: the rolling constraints became singular (the front wheel folded under; "
               f"det A_d down to {SINGULARITY_LIMIT!r} of its upright value)")
# The reduced state, as the integrators and native_equations order it
STATE_NAMES = REDUCED_NAMES
# The user's tolerance is the accuracy wanted of the solution; the integrator
# controls the local error per step, which accumulates over many steps, so it
# runs ten times tighter.  Absolute and relative tolerances are equal (the
# states are O(1) in SI units).
_LOCAL_PER_GLOBAL = 0.1


class SimulationError(ValueError):
    """Invalid settings or start values; the message names the variable and the value."""


def input_problem(inputs: Sequence[float], t: float, names: Sequence[str] = INPUT_NAMES) -> str:
    """Why the first input that is not within its physical bounds (``INPUT_BOUNDS``) is refused; "" if none.

    ``inputs`` in ``INPUT_TABLE`` order; ``names``: how the message names them.
    """
    for (low, high), value, name in zip(_INPUT_LIMITS, inputs, names):
        if not low <= value <= high:  # also NaN
            return (f"input {name} = {value!r} at t = {t!r} s: outside its physical bounds "
                    f"[{low:g}, {high:g}] (bicycle.parameters.INPUT_BOUNDS, the FMU's min and max); "
                    "the step is refused and the state kept")
    return ""


def state_outputs(wh: Whipple, y: Sequence[float], *, fallen: bool = False) -> dict[str, float | bool]:
    """Every quantity of ``OUTPUT_TABLE`` at the reduced state ``y`` (``REDUCED_NAMES`` order), in Python."""
    x, yy, yaw, roll, steer, chi_r, chi_f, u_roll, u_steer, u_rear = y
    pitch = wh.pitch(roll, steer)
    u_yaw, u_pitch, u_front = wh.dependent_speeds(roll, pitch, steer, u_roll, u_steer, u_rear)
    fx, fy = wh.front_contact(yaw, roll, pitch, steer)
    kinetic, potential = wh.energy(roll, pitch, steer,
                                   (u_roll, u_steer, u_rear, u_yaw, u_pitch, u_front))
    return {
        "x": x, "y": yy, "yaw": yaw, "roll": roll, "pitch": pitch, "steer": steer,
        "rear_wheel_angle": chi_r, "front_wheel_angle": chi_f,
        "yaw_rate": u_yaw, "roll_rate": u_roll, "pitch_rate": u_pitch, "steer_rate": u_steer,
        "rear_wheel_rate": u_rear, "speed": wh.rear_contact_speed(u_rear, u_pitch),
        "front_contact_x": x + fx, "front_contact_y": yy + fy,
        "kinetic_energy": kinetic, "potential_energy": potential,
        "fallen": fallen,
    }


@dataclass(frozen=True)
class StepResult:
    """Outcome of :meth:`Simulator.advance`.

    ``status`` is ``"ok"`` (end reached), ``"fallen"`` (stopped where |roll|
    reached the limit, at ``time``) or ``"failed"`` (nothing changed; see
    ``message``).
    """

    status: str
    time: float
    message: str = ""


class Simulator:
    """One bicycle in a co-simulation.

    Parameters
    ----------
    params : BenchmarkParameters
        The bicycle.
    start : State
        Initial state (its pitch is recomputed from the constraint).
    tolerance : float
        Accuracy wanted, relative (and absolute, per SI unit); the integrator
        keeps its local error ten times smaller.
    roll_limit : float
        |roll| [rad] at which the bicycle has fallen, in (0, pi/2].
    start_time : float
        Initial time [s].
    backend : {"native", "python", None}
        Where the steps run (None: see ``bicycle.native``); the same
        algorithm either way, and the same state format.
    """

    def __init__(self, params: BenchmarkParameters, start: State, *, tolerance: float = 1e-8,
                 roll_limit: float = 1.2, start_time: float = 0.0, backend: str | None = None) -> None:
        if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
            msg = f"tolerance = {tolerance!r}: must lie in (0, 1)"
            raise SimulationError(msg)
        if not (math.isfinite(roll_limit) and 0.0 < roll_limit <= 0.5 * math.pi):
            msg = f"rollLimit = {roll_limit!r}: must lie in (0, pi/2]"
            raise SimulationError(msg)
        if not abs(start.roll) < roll_limit:
            msg = f"roll_start = {start.roll!r}: must be smaller in magnitude than rollLimit = {roll_limit!r}"
            raise SimulationError(msg)
        self.params = params
        self.roll_limit = roll_limit
        self.wh = Whipple(params, backend=backend)
        self.backend = self.wh.backend
        if not math.isfinite(self.wh.det_upright) or self.wh.det_upright == 0.0:
            msg = (f"the front wheel cannot roll on the ground upright with these parameters "
                   f"(w = {params.w!r}, c = {params.c!r}, lam = {params.lam!r}, rR = {params.rR!r}, "
                   f"rF = {params.rF!r})")
            raise SimulationError(msg)
        try:
            measure = self.wh.singularity_measure(start.roll, start.steer)
        except PitchError:
            measure = math.nan  # said below, by the solver's start
        if measure <= SINGULARITY_LIMIT:
            msg = (f"roll_start = {start.roll!r}, steer_start = {start.steer!r}: the rolling constraints are "
                   f"(nearly) singular there (det A_d at {measure:.3g} of upright, the fall limit is "
                   f"{SINGULARITY_LIMIT!r}): the bicycle would have fallen already")
            raise SimulationError(msg)
        self._inputs = (0.0, 0.0, 0.0, 0.0)
        tol = tolerance * _LOCAL_PER_GLOBAL
        try:
            if self.backend == "native":
                self._solver: Any = NativeDormandPrince(params.as_tuple(), start_time, to_reduced(start),
                                                        rtol=tol, atol=tol, inputs=self._inputs,
                                                        roll_limit=roll_limit)
            else:
                self._solver = DormandPrince(reduced_rhs(self.wh, self._inputs), start_time,
                                             to_reduced(start), rtol=tol, atol=tol)
        except (PitchError, IntegrationError, ZeroDivisionError) as err:
            msg = f"the start values give no valid state: {err}"
            raise SimulationError(msg) from err
        self.fallen = False
        self._native_values: list[float] = []
        self._outputs: dict[str, float | bool] | None = self._compute_outputs()

    @classmethod
    def from_start_values(cls, params: BenchmarkParameters, *, x: float = 0.0, y: float = 0.0,
                          yaw: float = 0.0, roll: float = 0.0, steer: float = 0.0,
                          roll_rate: float = 0.0, steer_rate: float = 0.0, speed: float = 5.0,
                          **kwargs: Any) -> Simulator:
        """Build from start values; pitch and rear wheel rate follow from the constraints.

        Raises
        ------
        SimulationError
            If a start value is not finite or the bicycle cannot stand so.
        """
        values = {"x_start": x, "y_start": y, "yaw_start": yaw, "roll_start": roll,
                  "steer_start": steer, "rollRate_start": roll_rate,
                  "steerRate_start": steer_rate, "speed_start": speed}
        for name, value in values.items():
            if not math.isfinite(value):
                msg = f"{name} = {value!r}: must be finite"
                raise SimulationError(msg)
        if not abs(steer) < 0.5 * math.pi:
            msg = f"steer_start = {steer!r}: must lie in (-pi/2, pi/2)"
            raise SimulationError(msg)
        try:
            start = initial_state(params, speed=speed, x=x, y=y, yaw=yaw, roll=roll, steer=steer,
                                  roll_rate=roll_rate, steer_rate=steer_rate)
        except (PitchError, ZeroDivisionError) as err:
            msg = (f"roll_start = {roll!r}, steer_start = {steer!r}: the front wheel cannot "
                   f"touch the ground ({err})")
            raise SimulationError(msg) from err
        return cls(params, start, **kwargs)

    # -- stepping ---------------------------------------------------------------
    @property
    def time(self) -> float:
        """Current time [s]."""
        return self._solver.t

    def _margins(self, roll: float, steer: float) -> tuple[float, float, float]:
        """Roll and steer margins to their limits, and the singularity measure (NaN: no pitch)."""
        try:
            measure = self.wh.singularity_measure(roll, steer)
        except PitchError:
            measure = math.nan
        return self.roll_limit - abs(roll), STEER_LIMIT - abs(steer), measure

    def _event(self, _t: float, y: Sequence[float]) -> float:
        roll_margin, steer_margin, measure = self._margins(y[_ROLL], y[_STEER])
        g = min(roll_margin, steer_margin)
        return min(g, measure - SINGULARITY_LIMIT) if math.isfinite(measure) else g

    def _why_fallen(self) -> str:
        """Which of the fall events stopped the step (the margin nearest zero)."""
        roll, steer = self._solver.y[_ROLL], self._solver.y[_STEER]
        roll_margin, steer_margin, measure = self._margins(roll, steer)
        margins = {"roll": roll_margin, "steer": steer_margin}
        if math.isfinite(measure):
            margins["constraints"] = measure - SINGULARITY_LIMIT
        which = min(margins, key=lambda k: abs(margins[k]))
        if which == "roll":
            return f"|roll| = {abs(roll):.6g} rad reached rollLimit = {self.roll_limit!r} rad"
        if which == "steer":
            return (f"the front wheel turned across the frame: |steer| reached pi/2 "
                    f"with roll = {roll:.6g} rad")
        return (f"the rolling constraints became singular (the front wheel folded under): det A_d fell "
                f"to {measure:.3g} of its upright value at roll = {roll:.6g} rad, steer = {steer:.6g} rad")

    def _where(self) -> str:
        """The state, for a message."""
        y = self._solver.y
        return (f"roll = {y[_ROLL]:.6g} rad, steer = {y[_STEER]:.6g} rad, roll rate = {y[7]:.6g} rad/s, "
                f"steer rate = {y[8]:.6g} rad/s")

    def _set_inputs(self, inputs: tuple[float, float, float, float]) -> None:
        """Python path: new inputs, new right-hand side and derivative (the kernel does it in bk_step)."""
        if inputs != self._inputs:
            self._inputs = inputs
            self._solver.fun = reduced_rhs(self.wh, inputs)
            self._solver.f = self._solver.fun(self._solver.t, self._solver.y)

    def advance(self, t_end: float, inputs: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> StepResult:
        """Integrate to ``t_end`` with constant inputs (steer, roll, drive torque, lateral force)."""
        if self.fallen:
            return StepResult("failed", self.time,
                              f"the bicycle has fallen at t = {self.time!r} s; the simulation has ended")
        held = tuple(map(float, inputs))
        problem = input_problem(held, self.time)
        if problem:
            return StepResult("failed", self.time, problem)
        native = self.backend == "native"
        saved = None if native else self.get_state()
        try:
            if native:  # one call: inputs, the step with its events, the outputs; undone on an error
                fell, self._native_values = self._solver.step(t_end, held)
                self._inputs = held
                self._outputs = None  # made from _native_values when asked for
            else:
                self._set_inputs(held)
                fell = self._solver.advance_to(t_end, self._event)
                self._outputs = self._compute_outputs()
        except (PitchError, IntegrationError, ZeroDivisionError, OverflowError) as err:
            if saved is not None:
                self.set_state(saved)
            return StepResult("failed", self.time,
                              f"integration failed between t = {self.time!r} s and {t_end!r} s "
                              f"(from {self._where()}): {err}")
        if fell:
            self.fallen = True
            if self._outputs is not None:
                self._outputs["fallen"] = True
            return StepResult("fallen", self.time,
                              f"the bicycle fell ({self._why_fallen()}) at t = {self.time:.9f} s")
        return StepResult("ok", self.time)

    def native_entry(self) -> tuple[int, int, int] | None:
        """The one-step C function, its solver and the solver's size, for a caller in native code.

        ``bk_step(solver, t_end, inputs, outputs)`` (``native/kernel.h``) is
        :meth:`advance` in one C call, without the input bounds check
        (``INPUT_BOUNDS``) and without the fall's bookkeeping: it returns 0
        for a completed step, and for anything else (a fall, a failure) the
        caller must restore the solver's bytes it saved and call
        :meth:`advance` instead.  After completed steps, :meth:`resync`
        brings this object up to date.  None on the Python backend or once
        fallen.
        """
        if self.backend != "native" or self.fallen:
            return None
        return self._solver.entry()

    def native_equations(self) -> tuple[int, int] | None:
        """The equations in C for an integrator of the caller's (an FMU's Model Exchange); None in Python.

        ``bk_equations(solver, inputs, y, dy, z, out)`` (``native/kernel.h``)
        at any state ``y`` (``REDUCED_NAMES`` order) of this bicycle: the
        derivatives, the three fall events of :meth:`advance` one by one
        (``rollLimit - |roll|``, ``pi/2 - |steer|``, the singularity measure
        less ``SINGULARITY_LIMIT``; each zero at its fall) and the outputs
        but ``fallen``.  Returns its address and the solver's; this object
        must be kept while they are used.
        """
        if self.backend != "native":
            return None
        return self._solver.equations_entry()

    def derivatives(self, inputs: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> list[float]:
        """The time derivatives of the reduced state (``REDUCED_NAMES`` order) now, with ``inputs`` held."""
        held = tuple(map(float, inputs))
        return reduced_rhs(self.wh, held)(self.time, self._solver.y)

    def resync(self) -> None:
        """Take the inputs and outputs from the kernel after steps made through :meth:`native_entry`."""
        if self.backend == "native":
            self._inputs = self._solver.inputs()
            self._native_values = self._solver.outputs()
            self._outputs = None

    # -- outputs ------------------------------------------------------------------
    def _compute_outputs(self) -> dict[str, float | bool]:
        if self.backend == "native":
            out: dict[str, float | bool] = dict(zip(_NATIVE_OUTPUTS, self._solver.outputs()))
            out["fallen"] = self.fallen
            return out
        return state_outputs(self.wh, self._solver.y, fallen=self.fallen)

    def outputs(self) -> dict[str, float | bool]:
        """Every quantity of ``OUTPUT_TABLE`` at the current time."""
        return dict(self.outputs_view())

    def outputs_view(self) -> Mapping[str, float | bool]:
        """:meth:`outputs` without the copy: read it, do not keep it across steps."""
        if self._outputs is None:
            self._outputs = dict(zip(_NATIVE_OUTPUTS, self._native_values))
            self._outputs["fallen"] = self.fallen
        return self._outputs

    def output_values(self) -> tuple[float | bool, ...]:
        """The outputs' values in the order of ``OUTPUT_NAMES`` (the quickest way to read them all)."""
        if self._outputs is None:
            return (*self._native_values, self.fallen)
        out = self._outputs
        return tuple(out[n] for n in OUTPUT_NAMES)

    # -- state ---------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Everything that determines the future (JSON-serializable)."""
        t, y, f, h, n_steps, n_rejected = self._solver.get_state()
        return {"t": t, "y": list(y), "f": list(f), "h": h, "n_steps": n_steps,
                "n_rejected": n_rejected, "inputs": list(self._inputs), "fallen": self.fallen}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state`; an invalid one changes nothing.

        Raises
        ------
        SimulationError
            If ``state`` is not a state this bicycle can be in (see :meth:`check_state`).
        """
        inputs, fun, solver_state = self.check_state(state)
        self._inputs = inputs
        if self.backend == "native":
            self._solver.set_state(solver_state, inputs)
        else:
            self._solver.fun = fun
            self._solver.set_state(solver_state)
        self.fallen = bool(state["fallen"])
        self._outputs = self._compute_outputs()

    def check_state(self, state: Any) -> tuple[tuple[float, ...], Any, tuple]:
        """Validate a state from :meth:`get_state` (possibly deserialized from elsewhere).

        A valid state has the keys and lengths of :meth:`get_state`, finite
        numbers, |roll| within ``roll_limit`` (at it only if fallen), |steer|
        below pi/2, a configuration where the front wheel touches the ground,
        and a stored derivative equal to the equations' at that state.

        Returns
        -------
        inputs, right-hand side, integrator state
            What :meth:`set_state` installs.
        """
        keys = {"t", "y", "f", "h", "n_steps", "n_rejected", "inputs", "fallen"}
        if not isinstance(state, dict) or set(state) != keys:
            msg = "not a state of this bicycle: its fields differ"
            raise SimulationError(msg)
        try:
            t, h = float(state["t"]), float(state["h"])
            y = [float(v) for v in state["y"]]
            f = [float(v) for v in state["f"]]
            inputs = tuple(float(v) for v in state["inputs"])
            counters = int(state["n_steps"]), int(state["n_rejected"])
        except (TypeError, ValueError) as err:
            msg = f"not a state of this bicycle: {err}"
            raise SimulationError(msg) from err
        n = len(REDUCED_NAMES)
        if len(y) != n or len(f) != n or len(inputs) != len(self._inputs):
            msg = "not a state of this bicycle: its vectors have the wrong length"
            raise SimulationError(msg)
        named = {"time": t, "step size": h, **dict(zip(REDUCED_NAMES, y)),
                 **{f"derivative of {k}": v for k, v in zip(REDUCED_NAMES, f)},
                 **{f"input {i}": v for i, v in enumerate(inputs)}}
        for name, value in named.items():
            if not math.isfinite(value):
                msg = f"the state's {name} = {value!r} is not finite"
                raise SimulationError(msg)
        if h <= 0.0:
            msg = f"the state's step size = {h!r} must be positive"
            raise SimulationError(msg)
        roll, steer = y[_ROLL], y[_STEER]
        fallen = bool(state["fallen"])
        if abs(roll) > self.roll_limit * (1.0 + 1e-9) or (not fallen and abs(roll) >= self.roll_limit):
            msg = f"the state's roll = {roll!r} rad lies beyond rollLimit = {self.roll_limit!r} rad"
            raise SimulationError(msg)
        if abs(steer) > STEER_LIMIT * (1.0 + 1e-9):
            msg = f"the state's steer = {steer!r} rad lies beyond pi/2"
            raise SimulationError(msg)
        fun = reduced_rhs(self.wh, inputs)
        try:
            expected = fun(t, y)
        except (PitchError, IntegrationError, ZeroDivisionError, OverflowError) as err:
            msg = f"the state's configuration is not one of this bicycle ({err})"
            raise SimulationError(msg) from err
        scale = max(1.0, *(abs(v) for v in expected))
        if any(abs(a - b) > 1e-9 * scale for a, b in zip(f, expected)):
            msg = "the state's stored derivative does not match the equations at its configuration"
            raise SimulationError(msg)
        return inputs, fun, (t, y, f, h, *counters)
