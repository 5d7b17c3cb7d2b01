"""Rider.fmu: the rider's control law as an FMI 2.0 co-simulation slave (pythonfmu).

The slave class lives here; ``rider_fmu.py``, the script pythonfmu loads, only
imports it (see ``bicycle_fmu.py`` for why).  FMI only: the control law is
the ``rider`` package, the linearized bicycle it needs comes from the
``bicycle`` package's ``linear`` module; both are bundled and imported under
private names.

The outputs are direct feedthrough: ``steerTorque`` etc. follow from the
inputs set at the current communication point and the rider's internal state
(the speed loop's integral), which advances in ``fmi2DoStep`` with the inputs
held.  The outputs' ``dependencies`` list the inputs each one depends on.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import re
from pathlib import Path
from typing import Any

from pythonfmu.enums import Fmi2Status

from ..slave import (
        FmiSlave,
        NativeStep,
        benchmark_parameters,
        camel,
        fmi_message,
        load_package,
        parameter_name,
    )

__all__ = ["Rider"]

# the packages' names while the builder writes the model description (inside the FMU: the build's own)
PHYSICS = "rider_fmu__bicycle"
CONTROL = "rider_fmu__rider"

# Where the FMU's default differs from RiderSettings': the FMU rides the README's lane change unless
# told otherwise, also in a tool that applies no parameters of a system package (fmpy.ssp applies none).
FMU_DEFAULTS = {"maneuver": (1, " (default: the lane change)")}

# References to the globals of every execution of rider_fmu.py (see bicycle_fmu.py).
SCRIPT_GLOBALS: list[dict[str, Any]] = []

# The bicycle outputs the rider senses (FMI name, the bicycle's output it connects to), in the
# order of the fields of control.Measurements.
INPUTS = (("x", "x"), ("y", "y"), ("yaw", "yaw"), ("roll", "roll"), ("rollRate", "roll_rate"),
          ("steer", "steer"), ("steerRate", "steer_rate"), ("speed", "speed"))
_INPUT_NAMES = tuple(f for f, _ in INPUTS)
OUTPUTS = (
    ("steerTorque", "N.m", "Steer torque the rider applies, positive turning the front frame left "
     "(saturated at maxSteerTorque)"),
    ("driveTorque", "N.m", "Drive torque on the rear wheel, positive forward (saturated at maxDriveTorque)"),
    ("rollReference", "rad", "Roll angle the balance loop tracks, positive leaning left"),
    ("headingReference", "rad", "Heading the path-following loop asks for (comparable with yaw)"),
    ("lateralError", "m", "Distance of the rear contact from the reference path, positive to the left"),
    ("pathX", "m", "Closest point of the reference path to the rear contact, inertial X"),
    ("pathY", "m", "Closest point of the reference path to the rear contact, inertial Y"),
)


def _fmi_descriptions(table: tuple) -> tuple[str, ...]:
    """The settings' descriptions with every setting named by its FMI name (made once per process)."""
    return _renamed(tuple((name, text) for name, _, text, _ in table))


@functools.lru_cache(maxsize=4)
def _renamed(texts: tuple[tuple[str, str], ...]) -> tuple[str, ...]:
    names = {name for name, _ in texts}
    return tuple(re.sub(r"\w+", lambda m: camel(m[0]) if m[0] in names else m[0], text) for _, text in texts)


class Rider(FmiSlave):
    """Rider of the bicycle: balance (LQR or hand-tuned), path following, speed control."""

    description = ("Rider controller for Bicycle.fmu: speed-scheduled LQR (or hand-tuned) balance "
                   "through steer torque, preview path following (straight, lane change, steady "
                   "turn, slalom), PI speed control through drive torque; X forward, Y left, Z up")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        here = Path(__file__).parents[2]
        self.physics = load_package(self.resources, "bicycle", PHYSICS, here, ("parameters", "native"))
        self.control = load_package(self.resources, "rider", CONTROL, here, ("control", "native"))
        fields = tuple(f.name for f in dataclasses.fields(self.control.control.Measurements))
        if fields != tuple(p for _, p in INPUTS):  # _measurements builds them positionally
            msg = f"Measurements' fields {fields} are not in the order of INPUTS"
            raise RuntimeError(msg)
        self._time = 0.0
        self._last_measurements: tuple[tuple[float, ...], Any] | None = None
        self._rider: Any = None
        self._cache: tuple[Any, Any] | None = None
        units = {name: unit for name, unit, _ in self.physics.parameters.OUTPUT_TABLE}
        texts = {name: text for name, _, text in self.physics.parameters.OUTPUT_TABLE}

        benchmark = self.physics.parameters.BenchmarkParameters.benchmark()
        for name, unit, text in self.physics.parameters.PARAMETER_TABLE:
            fmi_name = parameter_name(name)
            self.parameter(fmi_name, unit, f"Bicycle parameter for the rider's linear model: {text} "
                           "(Meijaard 2007)", getattr(benchmark, name))
        defaults = self.control.control.RiderSettings()
        table = self.control.control.SETTINGS_TABLE
        for (name, unit, _, ranges), text in zip(table, _fmi_descriptions(table)):
            kind = int if name in ("controller", "maneuver") else float
            start, note = FMU_DEFAULTS.get(name, (getattr(defaults, name), ""))
            self.parameter(camel(name), unit, text + note, start, ranges, kind=kind)
        for fmi_name, physics_name in INPUTS:
            self.input(fmi_name, units[physics_name], f"Measured {texts[physics_name][0].lower()}"
                       f"{texts[physics_name][1:]} (connect to the bicycle's {fmi_name})")
        for name, unit, text in OUTPUTS:
            self.output(name, unit, text)

    # -- model structure -------------------------------------------------------------
    def output_dependencies(self) -> dict[str, set[str]]:
        """Inputs each output depends on directly, as the control law declares them."""
        declared = self.control.control.COMMAND_DEPENDENCIES
        physics_to_fmi = {p: f for f, p in INPUTS}
        law = {"steerTorque": "steer_torque", "driveTorque": "drive_torque",
               "rollReference": "roll_reference", "headingReference": "heading_reference",
               "lateralError": "lateral_error", "pathX": "path_point", "pathY": "path_point"}
        return {name: {physics_to_fmi[m] for m in declared[law[name]]} for name, _, _ in OUTPUTS}

    def initial_dependencies(self) -> dict[str, set[str]]:
        """At initialization: those inputs and, conservatively, every parameter.

        Which settings matter depends on the manoeuvre and the balance law
        chosen, so every parameter is listed (FMI allows listing knowns an
        unknown may depend on; it forbids leaving one out).
        """
        parameters = {v.name for v in self.vars.values() if v.causality.name == "parameter"}
        return {name: deps | parameters for name, deps in self.output_dependencies().items()}

    # -- control law ---------------------------------------------------------------------
    def _evaluate(self, values: dict[str, float]) -> dict[str, float]:
        """Outputs of a rider built from ``values`` (start pose = the inputs)."""
        return self._commands(self._make_rider(values, values), 0.0, values)

    def _measurements(self, values: dict[str, float]) -> Any:
        """The measurements the inputs in ``values`` make (the last one kept: asked for twice a step)."""
        key = tuple(map(values.__getitem__, _INPUT_NAMES))
        last = self._last_measurements
        if last is None or last[0] != key:
            last = self._last_measurements = (key, self.control.control.Measurements(*key))
        return last[1]

    def _native(self) -> bool:
        """Whether the law runs in C: where its kernel loads, unless $BICYCLE_BACKEND is python.

        Where it does not load, the log says so once.
        """
        native = self.control.native
        if os.environ.get("BICYCLE_BACKEND") == "python":
            return False
        if native.library() is None:
            if not getattr(self, "_fallback_said", False):
                self._fallback_said = True
                self.log(f"the control law runs in Python ({native.unavailable_reason()})", Fmi2Status.ok)
            return False
        return True

    def _make_rider(self, values: dict[str, float], start: dict[str, float]) -> Any:
        """The rider's law: native (no numpy), or in Python.

        The native law's gain table is computed in C from the closed-form
        canonical matrices; the Python law's by ``lqr`` from the matrices of
        the linearized model (numpy).
        """
        phys, ctrl = self.physics, self.control.control
        params = benchmark_parameters(phys.parameters.BenchmarkParameters, values)
        settings = ctrl.RiderSettings(**{name: values[camel(name)] for name, *_ in ctrl.SETTINGS_TABLE})
        if self._native() and phys.native.library() is not None:
            canonical = phys.native.canonical_matrices(params)
            return self.control.native.NativeRider(settings, canonical, params.g, self._measurements(start))
        import importlib

        linear = importlib.import_module(f"{phys.__name__}.linear")
        return ctrl.Rider(settings, linear.canonical_matrices(params), params.g, self._measurements(start))

    def _commands(self, rider: Any, t: float, values: dict[str, float]) -> dict[str, float]:
        m = self._measurements(values)
        c = rider.commands(t, m)
        px, py = rider.path_point(m)
        return {"steerTorque": c.steer_torque, "driveTorque": c.drive_torque,
                "rollReference": c.roll_reference, "headingReference": c.heading_reference,
                "lateralError": c.lateral_error, "pathX": px, "pathY": py}

    def _refresh(self) -> None:
        """Outputs from the inputs as they are now (direct feedthrough), cached.

        Before fmi2ExitInitializationMode the outputs are those a rider built
        from the current values would give (FMI 2.0 lets a master read them
        in Initialization Mode); invalid values give zeros here and their
        error at fmi2ExitInitializationMode.
        """
        if self._rider is None:
            key = tuple(sorted(self.values.items()))
            if self._cache is not None and self._cache[0] == key:
                return
            try:
                self.outputs = self._evaluate(self.values)
            except ValueError:
                self.outputs = {}
            self._cache = (key, self.outputs)
            return
        key = (self._time, tuple(map(self.values.__getitem__, _INPUT_NAMES)), self._rider.drive_integral)
        if self._cache is not None and self._cache[0] == key:
            return
        try:
            self.outputs = self._commands(self._rider, self._time, self.values)
        except (ValueError, ArithmeticError) as err:  # keep the last outputs, and refuse them (each time)
            self.refuse(f"outputs cannot be computed at t = {self._time!r} s: {err}")
            return
        self._cache = (key, self.outputs)

    def refresh_outputs(self) -> None:
        """Outputs are computed on demand from the current inputs."""
        self._refresh()

    def ready_to_publish(self) -> bool:
        """Once the control law is built, its outputs are published after each call."""
        return self._rider is not None

    # -- life cycle ----------------------------------------------------------------------
    def setup(self, start_time: float, stop_time: float | None,  # noqa: ARG002 - FMI's
              tolerance: float | None) -> None:  # noqa: ARG002
        """Remember the start time (the control law has no tolerance to set)."""
        self._time = float(start_time)

    def start(self) -> None:
        """Build the control law from the parameters; the path starts at the inputs' pose."""
        try:
            rider = self._make_rider(self.values, self.values)
        except (ValueError, ArithmeticError) as err:
            text = fmi_message(str(err), (name for name, *_ in self.control.control.SETTINGS_TABLE))
            self.refuse(f"fmi2ExitInitializationMode: invalid parameter or input: {text}")
            return
        if self._is_native(rider):
            rider.t = self._time
        self._rider = rider
        self._cache = None
        names = [name for name, *_ in self.control.control.SETTINGS_TABLE]
        for note in rider.settings.outside_the_gain_table(float(self.values["speed"])):
            self.log(f"fmi2ExitInitializationMode: {fmi_message(note, names)}", Fmi2Status.warning)
        self._refresh()

    def _is_native(self, rider: Any) -> bool:
        return isinstance(rider, self.control.native.NativeRider)

    def native_step(self) -> NativeStep | None:
        """``rk_step`` of the native control law, once built."""
        rider = self._rider
        if rider is None or not self._is_native(rider):
            return None
        return NativeStep(rider.step_function_address, rider.context_address, rider.context_size,
                          inputs=_INPUT_NAMES, bounds=((-math.inf, math.inf),) * len(_INPUT_NAMES),
                          outputs=tuple(name for name, _, _ in OUTPUTS))

    def native_steps_taken(self) -> None:
        """The time is the law's; the outputs are made again when read."""
        self._time = self._rider.t
        self._cache = None

    def current_time(self) -> float:
        """The time of the rider's state."""
        return self._time

    def step(self, current_time: float, step_size: float) -> bool:
        """Advance the internal state over the step with the inputs held."""
        if self._rider is None:
            self.refuse("fmi2DoStep called before initialization")
            return False
        if not (math.isfinite(step_size) and step_size > 0.0):
            self.refuse(f"communicationStepSize = {step_size!r}: must be positive and finite")
            return False
        if not math.isfinite(sum(map(self.values.__getitem__, _INPUT_NAMES))):  # one test for all
            name = next(n for n in _INPUT_NAMES if not math.isfinite(self.values[n]))
            self.refuse(f"input {name} = {self.values[name]!r} at t = {current_time!r} s: must be finite")
            return False
        late = abs(current_time - self._time) > 1e-9 * max(1.0, abs(self._time))
        if not math.isfinite(current_time) or late:
            self.refuse(f"currentCommunicationPoint = {current_time!r} s, but the FMU is at "
                        f"t = {self._time!r} s")
            return False
        m = self._measurements(self.values)
        try:
            if self._is_native(self._rider):  # as the front's native step makes it
                self._rider.step(current_time + step_size, m)
            else:
                self._rider.advance(current_time, step_size, m)
        except (ValueError, ArithmeticError) as err:  # nothing has changed
            self.refuse(f"fmi2DoStep at t = {current_time!r} s: {err}")
            return False
        self._time = current_time + step_size
        return True

    # -- FMU state -------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Values, time, start pose and the control law's state."""
        return {"values": dict(self.values), "time": self._time,
                "start": None if self._rider is None else
                {f: getattr(self._rider.start, p) for f, p in INPUTS},
                "rider": None if self._rider is None else self._rider.get_state()}

    def state_time(self, state: Any) -> float | None:
        """The time of the rider's state."""
        time = state.get("time") if isinstance(state, dict) else None
        return float(time) if isinstance(time, (int, float)) else None

    def set_state(self, state: Any) -> None:
        """Restore a state; everything is checked before anything changes."""
        try:
            values = self.checked_values(state, {"values", "time", "start", "rider"})
            time = float(state["time"])
            if not math.isfinite(time):
                msg = f"its time = {time!r} is not finite"
                raise ValueError(msg)  # noqa: TRY301
            rider = None
            if state["rider"] is not None:
                rider = self._make_rider(values, {**values, **state["start"]})
                rider.set_state(state["rider"])
                if self._is_native(rider):
                    rider.t = time
        except (KeyError, TypeError, ValueError, AttributeError, ArithmeticError) as err:
            self.refuse(f"fmi2SetFMUstate: not a valid state of this FMU ({err})")
            return
        self.values, self._time, self._rider = values, time, rider
        self._cache = None
        self._refresh()
