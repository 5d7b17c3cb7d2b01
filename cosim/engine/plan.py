"""A run's plan: the scenario checked against the system's FMUs in one pass, every problem listed.

:func:`prepare` reads the FMUs' model descriptions (or takes them read) and checks everything a run
will set before anything is instantiated: the components left out, the parameter values of the
scenario, of ``--parameters`` files and of ``--set`` (:func:`value_problem`: each one's type and
declared range), the inputs set over time (disturbances, an input file's columns: Real inputs no
connection drives), the start and stop times and the step (:func:`time_problems`) and the algorithm.
It raises one :class:`~cosim.errors.ScenarioError` listing every problem, one line each; or returns the
:class:`Plan` the master runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ScenarioError, shown
from cosim.fmi.fmu import read_model

from .clock import Clock, communication_points
from .input_file import InputTable, sampled
from .scenario import Disturbance, Scenario

__all__ = ["MAX_INPUT_POINTS", "MAX_STEPS", "Connection", "Plan", "prepare", "time_problems", "value_problem"]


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
    n_full, last = communication_points(start, stop, h)
    clock = Clock(start, h)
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
