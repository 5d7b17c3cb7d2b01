"""The co-simulation master: fixed communication step, Gauss-Seidel or Jacobi.

It talks to the FMUs only through FMI (:mod:`cosim.fmu`).  One run:

1. instantiate every component, ``fmi2SetupExperiment``, enter
   initialization, set parameters (the system's bindings, then the
   scenario's overrides);
2. leave initialization component by component, in feedthrough order
   (components whose outputs do not depend on their inputs first), passing
   each one's outputs to the inputs of those still initializing, and finally
   over every connection, so that all inputs are consistent before the first
   step;
3. step from ``start_time`` to ``stop_time`` at ``t_k = start + k h``:

   * **Gauss-Seidel** (default): components in feedthrough order; each takes
     the newest outputs of its sources, steps, and publishes its outputs;
   * **Jacobi**: every input takes the outputs of the previous communication
     point, then all components step;

   time-table disturbances set their (unconnected) inputs at each ``t_k``;
4. a step that returns Discard with terminated = true (the bicycle fell)
   ends the run cleanly: the outputs at that moment are recorded and the
   fall time is read from the FMU's message; any other failed FMI call
   raises :class:`~cosim.errors.FmuCallError` with the results so far
   attached.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CosimError, FmuCallError, ScenarioError
from .fmu import Exchange, Slave
from .scenario import Disturbance, Scenario

__all__ = ["Connection", "Plan", "RunResult", "prepare", "simulate"]



@dataclass(frozen=True)
class Connection:
    """An output of one component driving an input of another."""

    source: str
    output: str
    target: str
    input: str


@dataclass
class Plan:
    """Everything a run needs, checked against the FMUs (see :func:`prepare`)."""

    name: str
    fmus: dict[str, Path]  # component -> .fmu file
    parameters: dict[str, dict[str, Any]]
    connections: list[Connection]
    disturbances: list[Disturbance]
    start_time: float
    stop_time: float
    step: float
    algorithm: str


@dataclass
class RunResult:
    """Recorded time histories and how the run ended."""

    name: str
    algorithm: str
    step: float
    times: list[float] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)
    columns: list[str] = field(default_factory=list)  # "component.variable"
    status: str = "completed"  # completed | terminated | error
    message: str = ""
    fell: bool = False
    fall_time: float | None = None
    wall_time: float = 0.0
    step_time: float = 0.0  # of wall_time, the stepping (after initialization)
    log: list[tuple[str, str, str]] = field(default_factory=list)  # (component, status, text)

    def series(self, column: str) -> np.ndarray:
        """One recorded variable over time."""
        try:
            j = self.columns.index(column)
        except ValueError:
            msg = f"no recorded variable {column!r}"
            raise CosimError(msg) from None
        return np.array([row[j] for row in self.rows], dtype=float)

    @property
    def t(self) -> np.ndarray:
        """Recorded times."""
        return np.array(self.times, dtype=float)


def prepare(scenario: Scenario, fmus: dict[str, Path], connections: list[Connection],
            bindings: dict[str, dict[str, Any]], *, stop_time: float | None = None,
            step: float | None = None, algorithm: str | None = None,
            overrides: dict[str, dict[str, Any]] | None = None,
            without: tuple[str, ...] = (),
            parameter_files: Sequence[tuple[str, dict[str, dict[str, Any]]]] = ()) -> Plan:
    """Check a scenario against the system's FMUs; list every problem at once.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    fmus : dict
        Component name -> FMU file, from the system.
    connections : list of Connection
        The system's connections.
    bindings : dict
        Parameter values the system binds, per component.
    stop_time, step, algorithm : optional
        Overrides of the scenario's values (None: the scenario's).
    overrides : dict, optional
        ``{component: {parameter: value}}`` applied last (``--set``).
    parameter_files : sequence of (label, dict), optional
        Parameter sets read from files (``--parameters``), each
        ``{component: {parameter: value}}`` (component ``*``: every
        component that declares all the file's parameters), applied in order
        after the scenario's values and before ``overrides``.
    without : tuple of str
        Components to leave out (their connections go too), besides the
        scenario's own ``without``.
    """
    from fmpy import read_model_description

    where = scenario.where
    problems: list[str] = []
    dropped = set(scenario.without) | set(without)
    problems.extend(f"{where}: without: no component {name!r} in the system "
                    f"(components: {', '.join(sorted(fmus))})" for name in sorted(dropped - set(fmus)))
    kept = {n: p for n, p in fmus.items() if n not in dropped}
    variables = {}
    for name, path in kept.items():
        variables[name] = {v.name: v for v in read_model_description(str(path)).modelVariables}
    kept_connections = [c for c in connections if c.source in kept and c.target in kept]
    connected = {(c.target, c.input) for c in kept_connections}

    parameters: dict[str, dict[str, Any]] = {n: dict(bindings.get(n, {})) for n in kept}
    files = []
    for name, table in parameter_files:
        if "*" in table:  # every component that declares every parameter of the file
            wanted = set(table["*"])
            bound = [n for n in kept if wanted <= set(variables[n])]
            if not bound:
                problems.append(f"--parameters {name}: no component declares all its parameters "
                                f"({', '.join(sorted(wanted))})")
            table = dict.fromkeys(bound, table["*"])  # noqa: PLW2901 - the expanded table
        files.append((f"--parameters {name}: ", table))
    layers = [(f"{where}: parameters.", scenario.parameters), *files, ("--set ", overrides or {})]
    for source, table in layers:
        for component, values in table.items():
            label = f"{source}{component}"
            if component in dropped:
                continue
            if component not in kept:
                problems.append(f"{label}: no component {component!r} in the system "
                                f"(components: {', '.join(sorted(kept))})")
                continue
            for variable, value in values.items():
                var = variables[component].get(variable)
                if var is None:
                    problems.append(f"{label}.{variable}: no variable {variable!r} on {component!r}")
                elif var.causality not in ("parameter", "input"):
                    problems.append(f"{label}.{variable}: {variable!r} on {component!r} is an "
                                    f"{var.causality}, not a parameter")
                elif (component, variable) in connected:
                    problems.append(f"{label}.{variable}: {variable!r} on {component!r} is "
                                    "connected; it cannot be set")
                else:
                    parameters[component][variable] = value
    disturbances = []
    for i, d in enumerate(scenario.disturbances, start=1):
        label = f"{where}, disturbance {i}"
        if d.component in dropped:
            continue
        var = variables.get(d.component, {}).get(d.variable)
        if d.component not in kept:
            problems.append(f"{label}: no component {d.component!r}")
        elif var is None:
            problems.append(f"{label}: no input {d.variable!r} on {d.component!r}")
        elif var.causality != "input" or var.type != "Real":
            problems.append(f"{label}: {d.variable!r} on {d.component!r} is not a Real input")
        elif (d.component, d.variable) in connected:
            problems.append(f"{label}: input {d.variable!r} on {d.component!r} is connected")
        else:
            disturbances.append(d)
    stop = scenario.stop_time if stop_time is None else stop_time
    h = scenario.step if step is None else step
    if not (math.isfinite(h) and h > 0):
        problems.append(f"step = {h!r}: must be positive and finite")
    if not (math.isfinite(stop) and stop > scenario.start_time):
        problems.append(f"stop time = {stop!r}: must be after the start time {scenario.start_time!r}")
    algo = algorithm or scenario.algorithm
    if algo not in ("gauss-seidel", "jacobi"):
        problems.append(f"algorithm = {algo!r}: must be gauss-seidel or jacobi")
    if problems:
        raise ScenarioError("\n".join(problems))
    return Plan(name=scenario.name, fmus=kept, parameters=parameters, connections=kept_connections,
                disturbances=disturbances, start_time=scenario.start_time, stop_time=stop, step=h,
                algorithm=algo)


def _feedthrough_order(slaves: dict[str, Slave]) -> list[str]:
    """Components without direct feedthrough first (stable in the system's order)."""
    def feeds_through(slave: Slave) -> bool:
        return any(u.dependencies for u in slave.model.outputs)
    return sorted(slaves, key=lambda n: feeds_through(slaves[n]))


class _Run:
    """State of one run: the slaves, what each exchanges every step, their latest outputs."""

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self.slaves: dict[str, Slave] = {}
        self.outputs: dict[str, list[str]] = {}
        self.exchanges: dict[str, Exchange] = {}
        self.values: dict[str, list[Any]] = {}  # latest outputs, in the order of self.outputs
        self.sources: dict[str, list[tuple[str, int]]] = {}  # per connected input: (source, output index)
        self.disturbed: set[str] = {d.component for d in plan.disturbances}

    def open(self) -> None:
        for name, path in self.plan.fmus.items():
            slave = Slave(path, name)
            self.slaves[name] = slave
            self.outputs[name] = [v.name for v in slave.model.modelVariables
                                  if v.causality == "output"]
        for name, slave in self.slaves.items():
            incoming = [c for c in self.plan.connections if c.target == name]
            self.exchanges[name] = Exchange(slave, self.outputs[name], [c.input for c in incoming])
            self.sources[name] = [(c.source, self.outputs[c.source].index(c.output)) for c in incoming]
            self.values[name] = [0.0] * len(self.outputs[name])

    def close(self) -> None:
        for slave in self.slaves.values():
            try:
                if not slave.fatal:
                    slave.terminate()
            except CosimError:
                pass
            finally:
                slave.free()

    def output(self, name: str, variable: str) -> Any:
        """The latest value of one output."""
        return self.values[name][self.outputs[name].index(variable)]

    def publish(self, name: str) -> None:
        self.values[name] = self.exchanges[name].read()

    def feed(self, name: str, values: dict[str, list[Any]] | None = None) -> None:
        source = self.values if values is None else values
        self.exchanges[name].write([source[s][i] for s, i in self.sources[name]])

    def disturb(self, name: str, t: float) -> None:
        if name in self.disturbed:
            self.slaves[name].set({d.variable: d.value(t, 0.0) for d in self.plan.disturbances
                                   if d.component == name})


def simulate(plan: Plan, progress: Callable[[float], None] | None = None) -> RunResult:
    """Run the plan; see the module docstring.

    Raises
    ------
    FmuCallError
        When an FMI call fails other than by a terminating Discard; the
        exception's ``result`` attribute holds the results recorded so far.
    """
    result = RunResult(name=plan.name, algorithm=plan.algorithm, step=plan.step)
    run = _Run(plan)
    wall = time.perf_counter()
    try:
        run.open()
        order = _feedthrough_order(run.slaves)
        result.columns = [f"{n}.{v}" for n in run.slaves for v in run.outputs[n]]
        result.columns += [f"{d.component}.{d.variable}" for d in plan.disturbances]
        _initialize(run, order, plan)
        _record(result, run, plan, plan.start_time)
        stepping = time.perf_counter()
        n_steps = round((plan.stop_time - plan.start_time) / plan.step)
        for k in range(n_steps):
            t = plan.start_time + k * plan.step
            ended = _step(run, order, plan, t, result)
            if ended:
                break
            _record(result, run, plan, plan.start_time + (k + 1) * plan.step)
            if progress is not None:
                progress((k + 1) / n_steps)
        result.step_time = time.perf_counter() - stepping
    except FmuCallError as err:
        result.status, result.message = "error", str(err)
        err.result = result  # type: ignore[attr-defined]
        raise
    finally:
        for name, slave in run.slaves.items():
            result.log.extend((name, m.status, m.text) for m in slave.messages)
        run.close()
        result.wall_time = time.perf_counter() - wall
    return result


def _initialize(run: _Run, order: list[str], plan: Plan) -> None:
    for name, slave in run.slaves.items():
        slave.setup(plan.start_time, stop_time=plan.stop_time)
        values = dict(plan.parameters.get(name, {}))
        values.update({d.variable: d.value(plan.start_time, 0.0)
                       for d in plan.disturbances if d.component == name})
        if values:
            slave.set(values)
    for name in order:
        run.feed(name)
        run.slaves[name].exit_initialization()
        run.publish(name)
    for name in order:  # inputs from components initialized later
        run.feed(name)
    for name in order:
        run.publish(name)


def _step(run: _Run, order: list[str], plan: Plan, t: float, result: RunResult) -> bool:
    """One communication step; True if the run ended (a component terminated)."""
    snapshot = dict(run.values) if plan.algorithm == "jacobi" else None
    if snapshot is not None:
        for name in order:
            run.feed(name, snapshot)
            run.disturb(name, t)
    for name in order:
        if snapshot is None:
            run.feed(name)
            run.disturb(name, t)
        outcome = run.exchanges[name].step(t, plan.step)
        if outcome.status != "ok":
            run.publish(name)
            result.status = "terminated" if outcome.terminated else "discarded"
            result.message = f"{name}: {outcome.message}"
            fallen = "fallen" in run.outputs[name] and run.output(name, "fallen")
            t_end = outcome.time if outcome.time is not None else t
            if fallen:
                result.fell, result.fall_time = True, t_end
            _record(result, run, plan, t_end)
            return True
        if snapshot is None:
            run.publish(name)
    if snapshot is not None:
        for name in order:
            run.publish(name)
    return False


def _record(result: RunResult, run: _Run, plan: Plan, t: float) -> None:
    row = [float(v) for n in run.slaves for v in run.values[n]]
    row += [d.value(t, 0.0) for d in plan.disturbances]
    result.times.append(t)
    result.rows.append(row)
