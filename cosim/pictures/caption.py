"""What ran, in words: the captions of a run's pictures and the ``ran`` block of its summary.

A scenario's description says what it means to do ("... at 5 m/s"); a run
may do something else (``--set bicycle.speed_start=3``, ``--parameters
browser``).  :func:`caption` says what this run did: the start speed it
used, the bicycle's parameter set (by name where it is a known one, else the
file given) and every value it set that differs from the system's own (the
FMUs' start values under the system package's bindings), with where each
came from.  :meth:`Caption.wrapped` wraps it into lines of a picture's
width: never cut.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.system.parameters import bicycle_parameter_names, known_sets

__all__ = ["DESCRIPTION_LINES", "Caption", "caption", "wrap"]

@dataclass(frozen=True)
class Caption:
    """What a run did: its scenario, start speed, parameter set and the values it set."""

    scenario: str
    description: str
    speed: float | None  # the start speed the run used [m/s]; None: no component has one
    parameter_set: str  # how the bicycle's parameters are named
    overrides: tuple[str, ...] = ()  # "bicycle.speed_start = 3 (--set)", ...

    def facts(self) -> str:
        """The speed, parameter set and overrides in one sentence."""
        parts = [f"start speed {_number(self.speed)} m/s"] if self.speed is not None else []
        parts.append(self.parameter_set)
        if self.overrides:
            parts.append("set: " + ", ".join(self.overrides))
        return "; ".join(parts)

    def wrapped(self, width: int) -> str:
        """The scenario and its description, then :meth:`facts`, in lines of at most ``width`` characters.

        The facts are never cut; a description longer than :data:`DESCRIPTION_LINES` lines ends in "...".
        """
        head = f"{self.scenario}: {self.description}" if self.description else self.scenario
        return wrap(head, width, DESCRIPTION_LINES) + "\n" + wrap(self.facts(), width)

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``ran`` block."""
        return {"speed_start": self.speed, "parameter_set": self.parameter_set,
                "overrides": list(self.overrides), "facts": self.facts()}


DESCRIPTION_LINES = 4  # lines of a picture's title a scenario's description may take (the JSON has it whole)


def wrap(text: str, width: int, max_lines: int | None = None) -> str:
    """``text`` in lines of at most ``width`` characters (a longer word alone on its line).

    Nothing is cut, unless there would be more than ``max_lines`` lines: the last then ends in "...".
    """
    words = " ".join(text.split())
    if max_lines is not None and len(words) > width * max_lines * 2:  # a book: its beginning is enough
        words = words[:width * max_lines * 2]
    return "\n".join(textwrap.wrap(words, width, break_long_words=max_lines is not None,
                                   break_on_hyphens=False, max_lines=max_lines, placeholder=" \u2026"))


def _number(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _start_values(model: Any) -> dict[str, Any]:
    """A model description's parameters and inputs with their start values (numbers where they are)."""
    out: dict[str, Any] = {}
    for v in model.modelVariables:
        if v.causality in ("parameter", "input") and v.start is not None:
            text = str(v.start)
            if v.type == "Boolean":
                out[v.name] = text.lower() in ("true", "1")
            elif v.type in ("Integer", "Enumeration"):
                out[v.name] = int(text)
            elif v.type == "Real":
                out[v.name] = float(text)
            else:
                out[v.name] = text
    return out


def _same(a: Any, b: Any) -> bool:
    try:
        return float(a) == float(b)
    except (TypeError, ValueError):
        return a == b


def caption(scenario: Any, plan: Any, bindings: Mapping[str, Mapping[str, Any]],
            files: Sequence[tuple[str, Mapping[str, Any]]] = (),
            overrides: Mapping[str, Mapping[str, Any]] | None = None) -> Caption:
    """What the run of ``plan`` does (:class:`Caption`).

    Parameters
    ----------
    scenario : cosim.engine.scenario.Scenario
        The scenario run.
    plan : cosim.engine.plan.Plan
        Its plan: the values each component is set to, and the model descriptions.
    bindings : dict
        The system package's parameter values per component (the system's own values, with the
        FMUs' start values under them).
    files : sequence of (label, table)
        The parameter files given (``--parameters``), as
        :func:`cosim.system.parameters.parse_parameters` reads them.
    overrides : dict, optional
        The ``--set`` values, ``{component: {name: value}}``.
    """
    overrides = overrides or {}
    system = {name: _start_values(model) | dict(bindings.get(name, {}))
              for name, model in plan.models.items()}
    from_files = {(component, name) for _, table in files for component, values in table.items()
                  for name in values}
    listed = []
    for component, values in plan.parameters.items():
        for name, value in values.items():
            own = system.get(component, {}).get(name)
            if own is not None and _same(own, value):
                continue
            if name in overrides.get(component, {}):
                source = "--set"
            elif name in scenario.parameters.get(component, {}):
                source = "scenario"
            elif (component, name) in from_files or ("*", name) in from_files:
                continue  # named as the parameter set
            else:
                source = "system"
            listed.append(f"{component}.{name} = {_number(value)} ({source})")
    speed = None
    for component, values in system.items():
        if "speed_start" in values:
            speed = float(plan.parameters.get(component, {}).get("speed_start", values["speed_start"]))
            break
    return Caption(scenario=scenario.name, description=scenario.description, speed=speed,
                   parameter_set=_parameter_set(plan, system, files), overrides=tuple(listed))


def _parameter_set(plan: Any, system: Mapping[str, Mapping[str, Any]],
                   files: Sequence[tuple[str, Mapping[str, Any]]]) -> str:
    """The bicycle's parameters by name: the known set they equal (or did before the values set), files."""
    names = bicycle_parameter_names()
    given = ", ".join(Path(label).name for label, _ in files)
    bicycles = [c for c, values in system.items() if all(n in values for n in names)]
    if not bicycles:
        return f"parameters {given}" if given else "no bicycle parameters"
    bicycle = bicycles[0]
    ran = system[bicycle] | plan.parameters.get(bicycle, {})
    before = dict(system[bicycle])  # the system's values under the files' (the scenario's and --set's not)
    for _, table in files:
        for component, values in table.items():
            if component in ("*", bicycle):
                before |= {n: v for n, v in values.items() if n in names}

    def known(values: Mapping[str, Any]) -> str:
        return " = ".join(label for label, table in known_sets()
                          if all(n in table and _same(table[n], values[n]) for n in names))

    named = known(ran)
    if not named and known(before):
        named = f"{known(before)}, changed as set"
    if given and not all(Path(label).parent == Path() and not Path(label).suffix for label, _ in files):
        return f"{named} ({given})" if named else given  # a file of the user's: its name
    return named or "the system's bicycle parameters (none of the bundled sets)"
