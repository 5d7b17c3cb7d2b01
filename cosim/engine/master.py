"""The co-simulation master: fixed communication step, Gauss-Seidel or Jacobi.

It talks to the FMUs only through FMI (:mod:`cosim.fmi.fmu`).  One run:

1. instantiate every component, ``fmi2SetupExperiment``, enter
   initialization, set parameters (the system's bindings, then the
   scenario's overrides);
2. leave initialization component by component, in feedthrough order
   (components whose outputs do not depend on their inputs first), passing
   each one's outputs to the inputs of those still initializing, and finally
   over every connection, so that all inputs are consistent before the first
   step;
3. step from ``start_time`` to ``stop_time`` at ``t_k = start + k h``
   (computed, not accumulated; where the stop time is no multiple of the
   step, a last, shorter step ends the run exactly at it):

   * **Gauss-Seidel** (default): components in feedthrough order; each takes
     the newest outputs of its sources, steps, and publishes its outputs;
   * **Jacobi**: every input takes the outputs of the previous communication
     point, then all components step;

   time-table disturbances set their (unconnected) inputs at each ``t_k``;
   the steps are made by the C loop of :mod:`cosim.engine.native` where it is
   built (the same calls in the same order: the same rows, bit for bit),
   which returns to Python before a disturbance switches, after each 50 ms
   slice, at a Discard and at a failed call; else, and for disturbances on
   inputs that are not Reals, by the Python loop (:func:`_step`), the
   reference;
4. a step that returns Discard with terminated = true (the bicycle fell)
   ends the run cleanly: the outputs at that moment are recorded and the
   fall time is read from the FMU's message; any other failed FMI call
   raises :class:`~cosim.errors.FmuCallError` with the results so far
   attached;
5. a ``stop`` request (an interrupt) ends the run at the next
   communication point the loop asks at (each return of the C loop), or
   before it between the FMI calls that
   instantiate and initialize the FMUs, with status ``interrupted`` (an FMI
   call in progress is never interrupted: an FMU's own Python code may be
   running in it); the FMUs are terminated and freed in every case.
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.errors import CosimError, FmuCallError, ScenarioError, shown
from cosim.fmi.fmu import Exchange, Slave
from cosim.fmi.pool import Pool

from .columns import ColumnInfo, column_info
from .scenario import Disturbance, Scenario

if TYPE_CHECKING:
    from .input_file import InputTable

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
    models: dict[str, Any] = field(default_factory=dict)  # component -> its model description, read once


@dataclass
class RunResult:
    """Recorded time histories and how the run ended."""

    name: str
    algorithm: str
    step: float
    times: list[float] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)
    columns: list[str] = field(default_factory=list)  # "component.variable"
    status: str = "completed"  # completed | terminated | discarded | interrupted | error
    last_step: float | None = None  # a last, shorter step to end exactly at the stop time
    message: str = ""
    fell: bool = False
    fall_time: float | None = None
    wall_time: float = 0.0
    step_time: float = 0.0  # of wall_time, the stepping (after initialization)
    log: list[tuple[str, str, str]] = field(default_factory=list)  # (component, status, text)
    # time, then each column: its type, unit, display unit, description (cosim.engine.columns)
    info: list[ColumnInfo] = field(default_factory=list, repr=False, compare=False)
    # simulate(..., as_array=True): the rows as numpy arrays of rows, in order, instead of in `rows`
    blocks: list[np.ndarray] = field(default_factory=list, repr=False, compare=False)

    @property
    def n_rows(self) -> int:
        """How many rows were recorded (in ``rows`` or in ``blocks``)."""
        return len(self.rows) + sum(len(b) for b in self.blocks)

    @property
    def values(self) -> np.ndarray:
        """Every recorded row, as one array (rows x columns)."""
        if self.blocks:
            return np.concatenate(self.blocks) if len(self.blocks) > 1 else self.blocks[0]
        return np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.columns))

    def series(self, column: str) -> np.ndarray:
        """One recorded variable over time."""
        try:
            j = self.columns.index(column)
        except ValueError:
            msg = f"no recorded variable {column!r}"
            raise CosimError(msg) from None
        if self.blocks:
            return np.array(self.values[:, j], dtype=float)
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
            parameter_files: Sequence[tuple[str, dict[str, dict[str, Any]]]] = (),
            models: dict[str, Any] | None = None, input_table: InputTable | None = None) -> Plan:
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
    models : dict, optional
        Component -> model description, read already (e.g. by a
        :class:`cosim.fmi.pool.Pool`); the others are read from their files.
        The plan keeps them, so that the run does not read them again.
    input_table : cosim.engine.input_file.InputTable, optional
        An input file (``--input-file``): each of its columns, a Real input no connection drives,
        becomes a disturbance of its values at the communication points.
    """
    from cosim.fmi.fmu import read_model

    where = scenario.where
    problems: list[str] = []
    dropped = set(scenario.without) | set(without)
    problems.extend(f"{where}: without: no component {name!r} in the system "
                    f"(components: {', '.join(sorted(fmus))})" for name in sorted(dropped - set(fmus)))
    kept = {n: p for n, p in fmus.items() if n not in dropped}
    variables = {}
    read = dict(models or {})
    for name, path in kept.items():
        if name not in read:
            read[name] = read_model(Path(path), name)
        variables[name] = {v.name: v for v in read[name].modelVariables}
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
                    checked = value_problem(var, value)
                    if isinstance(checked, str):
                        problems.append(f"{label}.{variable} = {shown(value)}: {checked}")
                    else:
                        parameters[component][variable] = checked[0]
    if not kept:
        problems.append(f"{where}: no component left to simulate (all left out: "
                        f"{', '.join(sorted(fmus)) or 'the system has none'})")
    disturbances = []
    for i, d in enumerate(scenario.disturbances, start=1):
        label = f"{where}, disturbance {i}"
        if d.component in dropped:
            continue
        problem = _free_input_problem(d.component, d.variable, variables, kept_connections)
        if problem:
            problems.append(f"{label}: {problem}")
        else:
            disturbances.append(d)
    stop = scenario.stop_time if stop_time is None else stop_time
    h = scenario.step if step is None else step
    problems += time_problems(scenario.start_time, stop, h)
    if input_table is not None and not problems:
        taken = {(d.component, d.variable) for d in disturbances}
        for column in input_table.columns:
            component, _, variable = column.partition(".")
            label = f"{input_table.label}: column {column}"
            problem = (f"{component!r} is left out of this run" if component in dropped else
                       _free_input_problem(component, variable, variables, kept_connections))
            if problem:
                problems.append(f"{label}: {problem}")
            elif (component, variable) in taken:
                problems.append(f"{label}: {column} is set by the scenario's disturbances too")
        if not problems:
            disturbances += _input_disturbances(input_table, scenario.start_time, stop, h, problems)
    algo = algorithm or scenario.algorithm
    if algo not in ("gauss-seidel", "jacobi"):
        problems.append(f"algorithm = {algo!r}: must be gauss-seidel or jacobi")
    if problems:
        raise ScenarioError("\n".join(problems))
    return Plan(name=scenario.name, fmus=kept, parameters=parameters, connections=kept_connections,
                disturbances=disturbances, start_time=scenario.start_time, stop_time=stop, step=h,
                algorithm=algo, models={n: read[n] for n in kept})


def _free_input_problem(component: str, variable: str, variables: dict[str, dict[str, Any]],
                        connections: list[Connection]) -> str | None:
    """Why the master cannot set ``component.variable`` over time (a disturbance, an input file), or None.

    It must be a Real input of a component in the run that no connection drives.
    """
    var = variables.get(component, {}).get(variable)
    if component not in variables:
        return f"no component {component!r} (components: {', '.join(sorted(variables))})"
    if var is None:
        return f"no input {variable!r} on {component!r}"
    if var.causality != "input" or var.type != "Real":
        return f"{variable!r} on {component!r} is not a Real input (it is {var.causality}, {var.type})"
    driver = next((c for c in connections if (c.target, c.input) == (component, variable)), None)
    if driver is not None:
        return (f"input {variable!r} on {component!r} is connected: {component}.{variable} is driven by "
                f"{driver.source}.{driver.output} (leave {driver.source} out: --without {driver.source})")
    return None


MAX_STEPS = 100_000_000  # communication steps of one run
MAX_INPUT_POINTS = 10_000_000  # communication points an input file's rows may span


def _input_disturbances(table: InputTable, start: float, stop: float, h: float,
                        problems: list[str]) -> list[Disturbance]:
    """The input file's columns as disturbances: their values at the communication points (where changed)."""
    from .input_file import sampled

    n_full, last = communication_points(start, stop, h)
    clock = _Clock(start, h)
    first = max(0, math.floor((float(table.times[0]) - start) / h) - 1)
    end = min(n_full, math.ceil((float(table.times[-1]) - start) / h) + 1)
    if end - first > MAX_INPUT_POINTS:
        problems.append(f"{table.label}: its rows span {end - first} communication points, more than the "
                        f"{MAX_INPUT_POINTS} an input file may (a longer step, or a shorter file)")
        return []
    points = np.array([clock.t(k) for k in (0, *range(max(first, 1), end + 1))])
    if last is not None and end == n_full:
        points = np.append(points, stop)
    out = []
    for column, values in table.columns.items():
        component, _, variable = column.partition(".")
        at = sampled(table.times, values, points)
        keep = np.concatenate([[True], at[1:] != at[:-1]])  # where the value changes
        out.append(Disturbance(component, variable, tuple(points[keep].tolist()), tuple(at[keep].tolist())))
    return out


def time_problems(start: float, stop: float, h: float) -> list[str]:
    """What is wrong with a run's start time, stop time and step (one line each)."""
    problems = []
    if not math.isfinite(start):
        problems.append(f"start time = {start!r}: must be finite")
    if not (math.isfinite(h) and h > 0):
        problems.append(f"step = {h!r}: must be positive and finite")
    if not math.isfinite(stop):
        problems.append(f"stop time = {stop!r}: must be finite")
    if problems:
        return problems
    if not stop > start:
        return [f"stop time = {stop!r}: must be after the start time {start!r}"]
    if h > stop - start:
        return [f"step = {h!r}: larger than the run, from {start!r} to {stop!r} s"]
    if start + h == start:
        return [f"step = {h!r}: below the resolution of time at the start time {start!r} s"]
    if (stop - start) / h > MAX_STEPS:
        return [f"step = {h!r}: {(stop - start) / h:.3g} communication steps from {start!r} to {stop!r} s, "
                f"more than {MAX_STEPS:.0e}"]
    return []


def communication_points(start: float, stop: float, h: float) -> tuple[int, float | None]:
    """``(n, last)``: ``n`` full steps to ``start + n h``, then a shorter ``last`` one to ``stop``, or None.

    The points are ``start + k h``, computed, not accumulated; a stop time
    within 1e-9 steps of a point is that point.
    """
    ratio = (stop - start) / h
    n = round(ratio)
    if abs(ratio - n) <= 1e-9 * max(1.0, ratio):
        return n, None
    n = math.floor(ratio)
    return n, stop - float(Decimal(repr(start)) + n * Decimal(repr(h)))


class _Clock:
    """The communication points by their number ``k``.

    ``t_k`` is the decimal ``start + k h`` of the numbers as given (their
    shortest decimal forms), rounded once to the nearest double: with a step
    of 0.1, the points are 0.1, 0.2, 0.3, ..., never 0.30000000000000004.
    """

    def __init__(self, start: float, h: float) -> None:
        # start = s / scale and h = q / scale exactly (integers, scale a power of ten), so that t_k =
        # (s + k q) / scale: Python's integer division is correctly rounded, as float(Decimal) is
        d_start, d_h = Decimal(repr(start)), Decimal(repr(h))
        places = max(0, -int(d_start.as_tuple().exponent), -int(d_h.as_tuple().exponent))
        self.scale = 10**places
        self.s, self.q = int(d_start.scaleb(places)), int(d_h.scaleb(places))

    def t(self, k: int) -> float:
        """``t_k``, rounded once."""
        return (self.s + k * self.q) / self.scale

    def exact_in_doubles(self, n: int) -> bool:
        """Whether the integers of ``t_0 .. t_n`` are doubles exactly (so C rounds ``t_k`` as Python does)."""
        from .native import EXACT

        return self.scale < EXACT and max(abs(self.s), abs(self.s + n * self.q)) < EXACT

    def next_switch(self, k: int, n: int, disturbances: Sequence[Disturbance]) -> int | None:
        """The first ``j`` in ``(k, n]`` where a disturbance takes a new time of its table, or None.

        Until then every disturbance keeps its value at ``t_k`` (``Disturbance.value`` is piecewise
        constant: a time ``ti`` counts from the first ``t_j`` with ``ti <= t_j + 1e-9``).
        """
        t_k = self.t(k) + 1e-9
        first = None
        for d in disturbances:
            later = bisect.bisect_right(d.times, t_k)  # the first time of the table after t_k
            for ti in d.times[later:later + 1]:
                low, high = k + 1, n + 1  # bisect: the least j with ti <= t_j + 1e-9 (n + 1: none)
                while low < high:
                    mid = (low + high) // 2
                    if ti <= self.t(mid) + 1e-9:
                        high = mid
                    else:
                        low = mid + 1
                if low <= n and (first is None or low < first):
                    first = low
                break  # the later times of this table come later still
        return first


def _stepping(run: _Run, order: list[str], plan: Plan, result: RunResult, sink: Any,
              stop: Callable[[], str | None] | None, progress: Callable[[float], None] | None) -> None:
    """Every communication step, in C (:mod:`.native`) where it can, else in Python: the same rows."""
    start, h = plan.start_time, plan.step
    n_full, last = communication_points(start, plan.stop_time, h)
    n_steps = n_full + (last is not None)
    clock = _Clock(start, h)
    stepper = _stepper(run, order, plan, clock, n_full)
    k = 0
    while k <= n_full:
        if k == n_full and last is None:
            return
        t = clock.t(k)
        reason = stop() if stop is not None else None
        if reason:
            result.status, result.message = "interrupted", f"interrupted by {reason} at t = {t!r} s"
            return
        if k == n_full:  # a last, shorter step to end at the stop time
            if not _step(run, order, plan, t, last, result, sink):
                _record(result, run, plan, plan.stop_time, sink)
                if progress is not None:
                    progress(1.0)
            return
        if stepper is not None:
            k, ended = _native_steps(stepper, run, plan, result, sink, clock, k, n_full)
            if ended:
                return
        else:
            if _step(run, order, plan, t, h, result, sink):
                return
            k += 1
            _record(result, run, plan, clock.t(k), sink)
        if progress is not None:
            progress(k / n_steps)


def _stepper(run: _Run, order: list[str], plan: Plan, clock: _Clock, n_full: int) -> Any:
    """The C loop for this run, or None where the Python loop must step it."""
    from . import native

    if (run.fmi_log is not None or native.library() is None or any(run.set_apart.values())
            or not clock.exact_in_doubles(n_full + 1) or n_full == 0):
        return None
    return native.Stepper(run, order, plan.disturbances, plan.algorithm == "jacobi", clock.s, clock.q,
                          clock.scale, plan.step, n_full)


def _native_steps(stepper: Any, run: _Run, plan: Plan, result: RunResult, sink: Any, clock: _Clock, k: int,
                  n_full: int) -> tuple[int, bool]:
    """Steps from ``k`` in C until a disturbance switches, a slice of time is over, a fall or a failure.

    Returns the next step's number and whether the run ended (a fall; a failure raises as
    :func:`_step` does, after the rows recorded before it).
    """
    from . import native

    disturbances = plan.disturbances
    t = clock.t(k)
    now = [d.value(t, 0.0) for d in disturbances]
    switch = clock.next_switch(k, n_full, disturbances) if disturbances else None
    after = [d.value(clock.t(switch), 0.0) for d in disturbances] if switch is not None else now
    count = (n_full if switch is None else switch) - k
    as_array = getattr(result, "as_array", False)
    outcome, times, rows = stepper.steps(k, count, now, -1 if switch is None else switch, after, as_array)
    result.times += times
    if as_array:
        result.blocks.append(rows)
    else:
        result.rows += rows
    if sink is not None:
        for t_row, row in zip(times, rows):
            sink.row(t_row, row)
    k += len(times)
    for slave in run.slaves.values():  # as the Python loop leaves them: the end of the last step
        slave.time = clock.t(k - 1) + plan.step if k > 0 else slave.time
    if outcome in (native.DONE, native.SLICE):
        return k, False
    state = stepper.state
    name = stepper.names[state.which]
    slave, t = run.slaves[name], clock.t(k)
    function = native.FUNCTIONS[state.function]
    if outcome == native.DISCARD:
        _ended(run, name, slave.discarded(), t, plan, result, sink)
        return k, True
    if function == "fmi2DoStep":
        slave.time = t
    elif function != "fmi2SetReal":
        slave.time = t + plan.step
    run.exchanges[name]._check(function, state.status, state.since)  # noqa: SLF001 - raises
    msg = f"{name}: {function} returned {state.status} without an error"  # _check raises for status > 1
    raise CosimError(msg)


_INT32 = (-(2**31), 2**31 - 1)


def value_problem(var: Any, value: Any) -> tuple[Any] | str:
    """``(value,)`` converted to the FMU variable's type, or why it cannot be set.

    A Real takes numbers (not booleans), an Integer integers in 32-bit range,
    a Boolean only true or false, an Enumeration one of its items (by name
    or value), a String text; the declared min and max are checked too.
    """
    kind = var.type
    if kind == "Real":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"{var.name!r} is a Real: give a number"
        value = float(value)
        if not math.isfinite(value):
            return f"{var.name!r} is a Real: give a finite number"
    elif kind in ("Integer", "Enumeration"):
        items = {i.name: int(i.value) for i in getattr(var.declaredType, "items", None) or ()}
        if kind == "Enumeration" and isinstance(value, str) and value in items:
            value = items[value]
        if isinstance(value, bool) or not isinstance(value, int):
            return f"{var.name!r} is an {kind}: give an integer" + (
                f" or one of {', '.join(items)}" if items else "")
        if not _INT32[0] <= value <= _INT32[1]:
            return f"{var.name!r} is an {kind}: outside the 32-bit range"
        if items and value not in items.values():
            return f"{var.name!r} is an Enumeration: give one of {', '.join(items)}"
    elif kind == "Boolean":
        if not isinstance(value, bool):
            return f"{var.name!r} is a Boolean: give true or false"
    elif kind == "String":
        if not isinstance(value, str):
            return f"{var.name!r} is a String: give text"
    else:
        return f"{var.name!r} is a {kind}: it cannot be set"
    if kind in ("Real", "Integer"):
        low = None if var.min is None else float(var.min)
        high = None if var.max is None else float(var.max)
        if (low is not None and value < low) or (high is not None and value > high):
            bounds = " and ".join(f"{word} {bound}" for word, bound in (("min", var.min), ("max", var.max))
                                  if bound is not None)
            return f"outside the declared {bounds} of {var.name!r}"
    return (value,)


def _feedthrough_order(slaves: dict[str, Slave]) -> list[str]:
    """Components without direct feedthrough first (stable in the system's order)."""
    def feeds_through(slave: Slave) -> bool:
        return any(u.dependencies for u in slave.model.outputs)
    return sorted(slaves, key=lambda n: feeds_through(slaves[n]))


class _Interrupted(Exception):  # noqa: N818 - not an error: the run ends there
    """A stop request answered between the FMI calls of instantiation or initialization."""


class _Run:
    """State of one run: the slaves, what each exchanges every step, their latest outputs."""

    def __init__(self, plan: Plan, work_dir: Path | None = None,
                 stop: Callable[[], str | None] | None = None, pool: Pool | None = None,
                 fmi_log: Callable[[str], None] | None = None) -> None:
        self.plan = plan
        self.fmi_log = fmi_log
        self.work_dir = work_dir
        self.stop = stop
        self.pool = pool
        self.slaves: dict[str, Slave] = {}
        self.outputs: dict[str, list[str]] = {}
        self.exchanges: dict[str, Exchange] = {}
        self.values: dict[str, list[Any]] = {}  # latest outputs, in the order of self.outputs
        self.sources: dict[str, list[tuple[str, int]]] = {}  # per connected input: (source, output index)
        # per component: the disturbances on Real inputs that are not connected, written with the
        # connected inputs (after them), and the others, set on their own after those
        self.driven: dict[str, list[Disturbance]] = {}
        self.set_apart: dict[str, list[Disturbance]] = {}

    def checkpoint(self, doing: str) -> None:
        """Between two FMI calls: end the run here if a stop was asked for (raises :class:`_Interrupted`)."""
        reason = self.stop() if self.stop is not None else None
        if reason:
            msg = f"interrupted by {reason} while {doing}"
            raise _Interrupted(msg)

    def open(self) -> None:
        for name, path in self.plan.fmus.items():
            self.checkpoint("instantiating the FMUs")
            if self.pool is not None:
                slave = self.pool.take(path, name)
            else:
                slave = Slave(path, name, work_dir=self.work_dir, model=self.plan.models.get(name),
                              call_log=self.fmi_log)
            self.slaves[name] = slave
            self.outputs[name] = [v.name for v in slave.model.modelVariables
                                  if v.causality == "output"]
        self.checkpoint("instantiating the FMUs")
        for name, slave in self.slaves.items():
            incoming = [c for c in self.plan.connections if c.target == name]
            connected = {c.input for c in incoming}
            own = [d for d in self.plan.disturbances if d.component == name]
            real_inputs = {v.name for v in slave.model.modelVariables
                           if v.type == "Real" and v.causality == "input"}
            self.driven[name] = [d for d in own if d.variable in real_inputs - connected]
            self.set_apart[name] = [d for d in own if d not in self.driven[name]]
            inputs = [c.input for c in incoming] + [d.variable for d in self.driven[name]]
            self.exchanges[name] = slave.exchange(self.outputs[name], inputs)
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
                if self.pool is not None:
                    self.pool.give(slave)  # reset and kept for the next run, or freed
                else:
                    slave.free()

    def output(self, name: str, variable: str) -> Any:
        """The latest value of one output."""
        return self.values[name][self.outputs[name].index(variable)]

    def publish(self, name: str) -> None:
        self.values[name] = self.exchanges[name].read()

    def inputs(self, name: str, t: float, values: dict[str, list[Any]] | None = None) -> list[float]:
        """What the exchange writes at ``t``: connected inputs, then the disturbances written with them.

        The connected inputs come from ``values`` (default: the latest outputs).
        """
        source = self.values if values is None else values
        inputs = [source[s][i] for s, i in self.sources[name]]
        if self.driven[name]:
            inputs += [d.value(t, 0.0) for d in self.driven[name]]
        return inputs

    def feed(self, name: str, t: float, values: dict[str, list[Any]] | None = None) -> None:
        """Write the :meth:`inputs` at ``t``, then set the disturbances set apart."""
        self.exchanges[name].write(self.inputs(name, t, values))
        if self.set_apart[name]:
            self.slaves[name].set({d.variable: d.value(t, 0.0) for d in self.set_apart[name]})


def simulate(plan: Plan, progress: Callable[[float], None] | None = None, *,
             stop: Callable[[], str | None] | None = None, sink: Any = None,
             work_dir: Path | None = None, pool: Pool | None = None, as_array: bool = False,
             fmi_log: Callable[[str], None] | None = None) -> RunResult:
    """Run the plan; see the module docstring.

    Parameters
    ----------
    plan : Plan
        What to run (:func:`prepare`).
    progress : callable, optional
        Called with the fraction done after each step.
    stop : callable, optional
        Asked at every communication point, and between the FMI calls that
        instantiate and initialize the FMUs; a reason (e.g. ``"SIGINT"``)
        ends the run there with status ``interrupted``.
    sink : object, optional
        Receives the results as they are recorded: ``sink.header(columns)``
        once, then ``sink.row(t, values)`` at every communication point.
    work_dir : Path, optional
        Where the FMUs are extracted (None: the system's temporary folder).
    pool : cosim.fmi.pool.Pool, optional
        Where the FMUs are extracted once and the instances come from and
        go back to (reset) after the run, instead of being made and freed
        (``work_dir`` is then not used).
    as_array : bool
        Record the rows as numpy arrays (``RunResult.blocks``; read them with
        ``values`` and ``series``) instead of lists of floats in ``rows``:
        the same numbers, without a Python float for each (a sweep's cases).
    fmi_log : callable, optional
        Receives a line for every FMI call and every message of an FMU (``--fmi-logging``, see
        :class:`cosim.fmi.fmu.Slave`); the steps are then taken in Python (the C loop logs nothing).
        Not with ``pool``.

    Raises
    ------
    FmuCallError
        When an FMI call fails other than by a terminating Discard; the
        exception's ``result`` attribute holds the results recorded so far.
    CosimError
        Whatever ``sink`` raises (e.g. :class:`~cosim.errors.ResultsError`
        on a full disk), with ``result`` attached as for an FMI failure.
    """
    result = RunResult(name=plan.name, algorithm=plan.algorithm, step=plan.step)
    result.as_array = as_array  # type: ignore[attr-defined]
    run = _Run(plan, work_dir, stop, pool, fmi_log)
    wall = time.perf_counter()
    result.last_step = communication_points(plan.start_time, plan.stop_time, plan.step)[1]
    stepping = None
    try:
        run.open()
        order = _feedthrough_order(run.slaves)
        result.columns = [f"{n}.{v}" for n in run.slaves for v in run.outputs[n]]
        result.columns += [f"{d.component}.{d.variable}" for d in plan.disturbances]
        result.info = column_info(plan.models or {n: s.model for n, s in run.slaves.items()}, result.columns)
        if sink is not None:
            sink.header(result.columns, [c.type for c in result.info[1:]])
        _initialize(run, order, plan)
        _record(result, run, plan, plan.start_time, sink)
        stepping = time.perf_counter()
        _stepping(run, order, plan, result, sink, stop, progress)
        result.step_time = time.perf_counter() - stepping
    except _Interrupted as interrupted:  # before the first step
        result.status, result.message = "interrupted", str(interrupted)
    except CosimError as err:  # an FMI call failed, or the results could not be written
        result.status, result.message = "error", str(err)
        err.result = result  # type: ignore[attr-defined]
        if isinstance(err, FmuCallError):
            err.stepping = stepping is not None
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
        run.checkpoint("initializing the FMUs")
    for name in order:
        run.feed(name, plan.start_time)
        run.slaves[name].exit_initialization()
        run.publish(name)
        run.checkpoint("initializing the FMUs")
    for name in order:  # inputs from components initialized later
        run.feed(name, plan.start_time)
    for name in order:
        run.publish(name)


def _step(run: _Run, order: list[str], plan: Plan, t: float, h: float, result: RunResult, sink: Any) -> bool:
    """One communication step; True if the run ended (a component terminated)."""
    jacobi = plan.algorithm == "jacobi"
    if jacobi:  # every component's inputs from the outputs at t, then every step
        snapshot = dict(run.values)
        for name in order:
            run.feed(name, t, snapshot)
    values, exchanges, sources, driven, set_apart = run.values, run.exchanges, run.sources, run.driven, \
        run.set_apart
    stepped: dict[str, list[float]] = {}  # Jacobi: the outputs at t + h, taken once all have stepped
    for name in order:
        inputs: list[float] = []  # already written (Jacobi, disturbances set apart)
        if not jacobi:
            if set_apart[name]:
                run.feed(name, t)
            else:  # run.inputs, inlined: this is the master's inner loop
                inputs = [values[s][i] for s, i in sources[name]]
                if driven[name]:
                    inputs += [d.value(t, 0.0) for d in driven[name]]
        outcome, out = exchanges[name].cycle(inputs, t, h)
        if out is None:
            _ended(run, name, outcome, t, plan, result, sink)
            return True
        if jacobi:
            stepped[name] = out
        else:  # Gauss-Seidel: the next component takes these
            values[name] = out
    if jacobi:
        values.update(stepped)
    return False


def _ended(run: _Run, name: str, outcome: Any, t: float, plan: Plan, result: RunResult, sink: Any) -> None:
    """A step of ``name`` from ``t`` was discarded: its outputs then, how the run ended, the last row."""
    run.publish(name)
    result.status = "terminated" if outcome.terminated else "discarded"
    result.message = f"{name}: {outcome.message}"
    fallen = "fallen" in run.outputs[name] and run.output(name, "fallen")
    t_end = outcome.time if outcome.time is not None else t
    if fallen:
        result.fell, result.fall_time = True, t_end
    _record(result, run, plan, t_end, sink)


def _record(result: RunResult, run: _Run, plan: Plan, t: float, sink: Any = None) -> None:
    row: list[float] = []
    for values in run.values.values():  # floats already (cosim.fmi.fmu.Exchange.read), in the slaves' order
        row += values
    if plan.disturbances:
        row += [d.value(t, 0.0) for d in plan.disturbances]
    result.times.append(t)
    if getattr(result, "as_array", False):
        result.blocks.append(np.array([row], dtype=float).reshape(1, len(row)))
    else:
        result.rows.append(row)
    if sink is not None:
        sink.row(t, row)
