"""Bicycle.fmu: the nonlinear bicycle as an FMI 2.0 co-simulation slave (pythonfmu).

The slave class lives here; ``bicycle_fmu.py``, the script pythonfmu loads,
only imports it (see there why).  This adapter only speaks FMI: it registers
the variables (names, units and descriptions come from the tables of
``bicycle.parameters``) and forwards each FMI call to
``bicycle.simulator.Simulator``.  The physics package is bundled into the
FMU's resources and imported under a private module name.

Error handling (see ``slave``: the slave logs at the status the call
returns; the project's FMI front has already refused illegal calls, unknown
value references, wrong types and non-finite values):

* values outside their declared ranges, invalid parameters or start values:
  fmi2Error from ``fmi2ExitInitializationMode``, with a message naming the
  variable and the value; the instance stays in Initialization Mode;
* a tolerance given to ``fmi2SetupExperiment`` outside the range of the
  ``tolerance`` parameter: fmi2Error from it;
* a step the integrator cannot complete: fmi2Discard, terminated, the outputs
  hold the last valid state and fmi2LastSuccessfulTime its time;
* a fall (|roll| reaches ``rollLimit``, or the front wheel turns across the
  frame): the step stops there, the outputs hold the state at the fall,
  ``fallen`` is true, the log gives the time, and the step returns
  fmi2Discard/terminated with fmi2LastSuccessfulTime the fall time;
* an FMU state that is not one of this bicycle (fields, non-finite numbers,
  roll beyond ``rollLimit``, a configuration the wheels cannot have): fmi2Error
  from ``fmi2SetFMUstate``, and the instance goes on from its own state.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pythonfmu.enums import Fmi2Status

from ..slave import (
    BELOW_HALF_PI,
    HALF_PI,
    SMALLEST_POSITIVE,
    FmiSlave,
    NativeStep,
    benchmark_parameters,
    camel,
    fmi_message,
    load_package,
    parameter_name,
)

__all__ = ["Bicycle"]

PHYSICS = "bicycle_fmu__bicycle"  # the physics' name while the builder writes the model description

# References to the globals of every execution of bicycle_fmu.py (see there).
SCRIPT_GLOBALS: list[dict[str, Any]] = []

# Ranges where physics bounds a parameter (the validation of BenchmarkParameters: bicycle.parameters.BOUNDS
# where it has them); FMI's min is inclusive, so that of a quantity that must be positive is the
# smallest positive double.
PARAMETER_RANGES: dict[str, dict[str, str]] = {
    "g": {"min": "0"},
    "lambda": {"min": f"-{BELOW_HALF_PI}", "max": BELOW_HALF_PI},
}
POSITIVE = ("w", "rR", "rF", "mR", "mB", "mH", "mF", "IRxx", "IRyy", "IBxx", "IByy", "IBzz", "IHxx", "IHyy",
            "IHzz", "IFxx", "IFyy")
_START_POSE = ("; with the other start values, a configuration the wheels can have: the front wheel on the "
               "ground, the rolling constraints not singular (docs/falls.md)")

START_VALUES: tuple[tuple[str, str, str, float, dict[str, str]], ...] = (
    ("x_start", "m", "Initial rear contact X", 0.0, {}),
    ("y_start", "m", "Initial rear contact Y", 0.0, {}),
    ("yaw_start", "rad", "Initial yaw angle", 0.0, {}),
    ("roll_start", "rad", "Initial roll angle, positive leaning left (pitch follows from the constraint)"
     + _START_POSE, 0.0, {"min": f"-{BELOW_HALF_PI}", "max": BELOW_HALF_PI}),
    ("steer_start", "rad", "Initial steer angle, positive turning left" + _START_POSE, 0.0,
     {"min": f"-{BELOW_HALF_PI}", "max": BELOW_HALF_PI}),
    ("rollRate_start", "rad/s", "Initial roll rate", 0.0, {"min": "-1000.0", "max": "1000.0"}),
    ("steerRate_start", "rad/s", "Initial steer rate", 0.0, {"min": "-1000.0", "max": "1000.0"}),
    ("speed_start", "m/s", "Initial forward speed of the rear contact (rear wheel rate follows)", 5.0,
     {"min": "-1000.0", "max": "1000.0"}),
    ("rollLimit", "rad", "Roll magnitude at which the bicycle has fallen and the simulation ends", 1.2,
     {"min": SMALLEST_POSITIVE, "max": HALF_PI}),
    ("tolerance", "1", "Accuracy of the internal integrator (relative, and absolute per SI unit); "
     "a tolerance given to fmi2SetupExperiment takes precedence", 1e-8, {"min": "1e-14", "max": "0.01"}),
)
TOLERANCE_RANGE = START_VALUES[-1][-1]

OUTPUT_RANGES: dict[str, dict[str, str]] = {
    "roll": {"min": f"-{HALF_PI}", "max": HALF_PI},
    "kineticEnergy": {"min": "0"},
}


class Bicycle(FmiSlave):
    """Nonlinear Carvallo-Whipple bicycle (Frosali-Ricci model with trail)."""

    description = ("Nonlinear Carvallo-Whipple bicycle (Frosali-Ricci model with trail): four rigid "
                   "bodies, knife-edge wheels rolling without slip, Meijaard (2007) parameters; "
                   "X forward, Y left, Z up, roll and steer positive to the left")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.physics = load_package(self.resources, "bicycle", PHYSICS, Path(__file__).parents[2],
                                    ("parameters", "simulator", "native"))
        tables = self.physics.parameters
        self._output_names: dict[str, str] = {}  # FMI name -> simulator output
        self._inputs = [camel(n) for n, _, _ in tables.INPUT_TABLE]
        self._tolerance_override: float | None = None
        self._start_time = 0.0
        self._sim: Any = None
        self._stale = False

        benchmark = tables.BenchmarkParameters.benchmark()
        for name, unit, text in tables.PARAMETER_TABLE:
            fmi_name = parameter_name(name)
            ranges = dict(PARAMETER_RANGES.get(fmi_name, {}))
            if name in tables.BOUNDS:  # the physical bounds (bicycle.parameters.BOUNDS)
                low, high = tables.BOUNDS[name]
                ranges["min"], ranges["max"] = repr(low), repr(high)
            if name in POSITIVE and float(ranges.get("min", "0")) <= 0.0:
                ranges["min"] = SMALLEST_POSITIVE
            condition = tables.PARAMETER_CONDITIONS.get(name)
            described = f"{text} (Meijaard 2007)" + (f"; {condition}" if condition else "")
            self.parameter(fmi_name, unit, described, getattr(benchmark, name), ranges)
        for fmi_name, unit, text, start, ranges in START_VALUES:
            self.parameter(fmi_name, unit, text, start, ranges)
        for name, unit, text in tables.INPUT_TABLE:
            low, high = tables.INPUT_BOUNDS[name]
            self.input(camel(name), unit, text, ranges={"min": repr(low), "max": repr(high)})
        for name, unit, text in tables.OUTPUT_TABLE:
            self._output_names[camel(name)] = name
            self.output(camel(name), unit, text, boolean=name == "fallen",
                        ranges=OUTPUT_RANGES.get(camel(name)))

    # -- model structure -------------------------------------------------------------
    def initial_dependencies(self) -> dict[str, set[str]]:
        """Which parameters each output depends on at initialization (numerical probing).

        Every parameter is perturbed in turn at a generic start state; an
        output depends on it if its initial value changes.
        """
        generic = dict(self.values, x_start=1.0, y_start=-2.0, yaw_start=0.3, roll_start=0.1,
                       steer_start=0.05, rollRate_start=0.2, steerRate_start=-0.3, speed_start=4.0)
        base = self._initial_outputs(generic)
        deps: dict[str, set[str]] = {name: set() for name in self._output_names}
        for name, value in generic.items():
            if name in ("rollLimit", "tolerance") or name in self._inputs:
                continue
            out = None
            for sign in (1.0, -1.0):  # some parameters sit at a bound on one side
                perturbed = dict(generic)
                perturbed[name] = value * (1.0 + sign * 1e-3) + sign * 1e-3
                try:
                    with warnings.catch_warnings():  # a perturbed wheel misses the triangle inequality
                        warnings.simplefilter("ignore", self.physics.parameters.InertiaWarning)
                        out = self._initial_outputs(perturbed)
                    break
                except ValueError:
                    continue
            if out is None:
                msg = f"cannot perturb {name} to probe dependencies"
                raise RuntimeError(msg)
            for fmi_name, a in base.items():
                if a != out[fmi_name] and abs(a - out[fmi_name]) > 1e-12 * max(1.0, abs(a)):
                    deps[fmi_name].add(name)
        return deps

    def _initial_outputs(self, values: dict[str, float]) -> dict[str, float]:
        out = self._make_simulator(values, values["tolerance"]).outputs()
        return {fmi: float(out[name]) for fmi, name in self._output_names.items()}

    # -- life cycle ------------------------------------------------------------------
    def _backend(self) -> str:
        """Where the steps run: $BICYCLE_BACKEND, else native if its kernel loads (said once in the log)."""
        native = self.physics.native
        backend = native.resolve_backend(None)
        if backend == "python" and not getattr(self, "_fallback_said", False):
            self._fallback_said = True
            reason = native.unavailable_reason()
            self.log(f"the steps run in Python ({reason or 'BICYCLE_BACKEND=python'})",
                     Fmi2Status.ok)
        return backend

    def _make_simulator(self, values: dict[str, float], tolerance: float) -> Any:
        phys = self.physics
        params = benchmark_parameters(phys.parameters.BenchmarkParameters, values)
        return phys.simulator.Simulator.from_start_values(
            params, x=values["x_start"], y=values["y_start"], yaw=values["yaw_start"],
            roll=values["roll_start"], steer=values["steer_start"],
            roll_rate=values["rollRate_start"], steer_rate=values["steerRate_start"],
            speed=values["speed_start"], tolerance=tolerance, roll_limit=values["rollLimit"],
            start_time=self._start_time, backend=self._backend())

    def _tolerance(self) -> float:
        if self._tolerance_override is not None:
            return self._tolerance_override
        return self.values["tolerance"]

    def _update_outputs(self) -> None:
        out = self._sim.outputs_view()
        self.outputs = dict(zip(self._output_names, map(out.__getitem__, self._output_names.values())))
        self._stale = False

    def _provisional_outputs(self) -> None:
        """Before fmi2ExitInitializationMode: the outputs the current values would give.

        FMI 2.0 lets a master read the InitialUnknowns in Initialization Mode
        (OSP libcosim does, to pass them on to other FMUs); invalid values
        give zeros here and their error at fmi2ExitInitializationMode.
        """
        key = tuple(sorted(self.values.items()))
        if getattr(self, "_provisional_key", None) == key:
            return
        self._provisional_key = key
        try:
            out = self._make_simulator(self.values, self._tolerance()).outputs()
        except ValueError:
            self.outputs = {}
            return
        self.outputs = {fmi: out[name] for fmi, name in self._output_names.items()}

    def refresh_outputs(self) -> None:
        """Outputs are available in Initialization Mode too; after a step they are made when asked for."""
        if self._sim is None:
            self._provisional_outputs()
        elif self._stale:
            self._update_outputs()

    def ready_to_publish(self) -> bool:
        """Once initialized, the outputs are published after each call."""
        return self._sim is not None

    def quick_publisher(self, reals: list[str], others: list[str]) -> Callable[[], tuple[list, list]] | None:
        """The inputs, then the outputs in the simulator's order: read straight from it."""
        outputs = list(self._output_names)  # FMI names, in the simulator's order
        if reals != self._inputs + outputs[:-1] or others != outputs[-1:]:
            return None
        inputs = self._inputs

        def publish() -> tuple[list, list]:
            out = self._sim.output_values()
            return [*map(self.values.__getitem__, inputs), *out[:-1]], [out[-1]]
        return publish

    def native_step(self) -> NativeStep | None:
        """The kernel's step (``bk_step``), once initialized, on the native backend, until a fall."""
        entry = None if self._sim is None else self._sim.native_entry()
        if entry is None:
            return None
        bounds, sim = self.physics.parameters.INPUT_BOUNDS, self.physics.simulator
        fmi_names = {name: fmi for fmi, name in self._output_names.items()}
        return NativeStep(*entry, inputs=tuple(self._inputs),
                          bounds=tuple(bounds[n] for n in sim.INPUT_NAMES),
                          outputs=tuple(fmi_names[n] for n in sim.OUTPUT_NAMES if n != "fallen"))

    def native_steps_taken(self) -> None:
        """The simulator takes its inputs and outputs from the kernel."""
        self._sim.resync()
        self._stale = True

    def setup(self, start_time: float, stop_time: float | None,  # noqa: ARG002 - FMI's
              tolerance: float | None) -> None:
        """Remember the start time and a tolerance that overrides the parameter."""
        if tolerance is not None:
            low, high = (float(v) for v in (TOLERANCE_RANGE["min"], TOLERANCE_RANGE["max"]))
            if not low <= tolerance <= high:
                self.refuse(f"fmi2SetupExperiment: tolerance = {tolerance!r} lies outside the range of "
                            f"the tolerance parameter, [{low!r}, {high!r}]")
                return
        self._start_time = float(start_time)
        self._tolerance_override = tolerance

    def start(self) -> None:
        """Validate parameters and start values; compute consistent outputs."""
        try:
            sim = self._make_simulator(self.values, self._tolerance())
        except ValueError as err:
            self.refuse(f"fmi2ExitInitializationMode: invalid parameter: {fmi_message(str(err))}")
            return
        self._sim = sim
        self._update_outputs()

    def current_time(self) -> float:
        """The time of the state the outputs hold."""
        return self._start_time if self._sim is None else self._sim.time

    def step(self, current_time: float, step_size: float) -> bool:
        """Advance to ``current_time + step_size`` with the inputs held constant."""
        problem = self._check_step(current_time, step_size)
        if problem:
            self.refuse(problem)
            return False
        result = self._sim.advance(current_time + step_size, [self.values[n] for n in self._inputs])
        self._stale = True  # self.outputs is made from the simulator's when it is read
        if result.status == "ok":
            return True
        self.log(result.message, Fmi2Status.discard)
        return False

    def _check_step(self, current_time: float, step_size: float) -> str:
        """What the FMI front checks already, checked again where no front runs (win64)."""
        if not (math.isfinite(step_size) and step_size > 0.0):
            return f"communicationStepSize = {step_size!r}: must be positive and finite"
        problem = self.physics.simulator.input_problem([self.values[n] for n in self._inputs], current_time,
                                                       self._inputs)
        if problem:
            return problem
        now = self._sim.time
        if not math.isfinite(current_time) or abs(current_time - now) > 1e-9 * max(1.0, abs(now)):
            return f"currentCommunicationPoint = {current_time!r} s, but the FMU is at t = {now!r} s"
        return ""

    # -- FMU state ---------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Values, experiment settings and the simulator's state."""
        return {"values": dict(self.values), "tolerance_override": self._tolerance_override,
                "start_time": self._start_time,
                "simulator": None if self._sim is None else self._sim.get_state()}

    def state_time(self, state: Any) -> float | None:
        """The simulator's time, or the start time before initialization."""
        if not isinstance(state, dict):
            return None
        simulator = state.get("simulator")
        time = simulator.get("t") if isinstance(simulator, dict) else state.get("start_time")
        return float(time) if isinstance(time, (int, float)) else None

    def set_state(self, state: Any) -> None:
        """Restore a state; everything is checked before anything changes."""
        try:
            values = self.checked_values(state, {"values", "tolerance_override", "start_time", "simulator"})
            override = state["tolerance_override"]
            override = None if override is None else float(override)
            start_time = float(state["start_time"])
            if not math.isfinite(start_time):
                msg = f"its start time = {start_time!r} is not finite"
                raise ValueError(msg)  # noqa: TRY301
            sim = None
            if state["simulator"] is not None:
                tolerance = override if override is not None else values["tolerance"]
                sim = self._make_simulator(values, tolerance)
                sim.set_state(state["simulator"])
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            self.refuse(f"fmi2SetFMUstate: not a valid state of this FMU ({fmi_message(str(err))})")
            return
        self.values, self._tolerance_override, self._start_time = values, override, start_time
        self._sim = sim
        if sim is None:
            self.outputs = {}
            self._provisional_key = None
        else:
            self._update_outputs()
