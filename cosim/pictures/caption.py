"""What ran, in words: the captions of a run's pictures and the ``ran`` block of its summary.

A scenario's description says what it means to do ("... at {rider.targetSpeed} m/s"); a run may do
something else (``--set rider.targetSpeed=3``, ``--parameters browser``).  :func:`caption` says what
this run did: the description with each ``{component.variable}`` the value the run used
(:func:`fill_description`), the start speed it used, the bicycle's parameter set (by name where it is a
known one, else the file given) and every value it set that differs from the system's own (the FMUs'
start values under the system package's bindings), with where each came from (and the scenario's own
value where ``--set`` replaced it).  :meth:`Caption.wrapped` wraps it into lines of a picture's width,
between tokens only (:func:`wrap`: a name and its value, a number and its unit stay on one line), never
cut.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.errors import ScenarioError
from cosim.system.parameters import bicycle_parameter_names, known_sets

__all__ = ["DESCRIPTION_LINES", "Caption", "caption", "fill_description", "wrap"]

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

    def _fact_tokens(self) -> str:
        """:meth:`facts` with each item's own spaces unbreakable: lines break between items only."""
        parts = [_glued(f"start speed {_number(self.speed)} m/s")] if self.speed is not None else []
        parts.append(_glued(self.parameter_set))
        if self.overrides:
            parts.append("set: " + ", ".join(_glued(o) for o in self.overrides))
        return "; ".join(parts)

    def wrapped(self, width: int) -> str:
        """The scenario and its description, then :meth:`facts`, in lines of at most ``width`` characters.

        The facts are never cut; a description longer than :data:`DESCRIPTION_LINES` lines ends in "...".
        """
        head = f"{self.scenario}: {self.description}" if self.description else self.scenario
        return wrap(head, width, DESCRIPTION_LINES) + "\n" + _unglued(textwrap.fill(
            self._fact_tokens(), width, break_long_words=False, break_on_hyphens=False))

    def as_dict(self) -> dict[str, Any]:
        """The summary's ``ran`` block."""
        return {"speed_start": self.speed, "parameter_set": self.parameter_set,
                "overrides": list(self.overrides), "facts": self.facts()}


DESCRIPTION_LINES = 4  # lines of a picture's title a scenario's description may take (the JSON has it whole)


_NBSP = "\u00a0"  # a space textwrap does not break at (it breaks at ASCII white space only)
# units a number is kept with ("0.05 rad", "3.5 m", "t = 1 s"), and "name = value" pairs
_UNIT = re.compile(r"(?<=\d) (?=(?:m/s|rad/s|rad|deg|N m|N\.m|Nm|kg|m|s|N|Hz|%|\u00b0)(?![\w/]))")
_PAIR = re.compile(r"(?<=\S) (=) (?=\S)")


def _glued(text: str) -> str:
    """``text`` with every space made unbreakable (a token of a line: one name and value, one item)."""
    return " ".join(text.split()).replace(" ", _NBSP)


def _unglued(text: str) -> str:
    return text.replace(_NBSP, " ")


def wrap(text: str, width: int, max_lines: int | None = None) -> str:
    """``text`` in lines of at most ``width`` characters, broken between tokens only.

    A number and its unit (``0.05 rad``) and a name with its value (``bicycle.speed_start = 3``) are
    one token; a token longer than a line is alone on its line.  Nothing is cut, unless there would
    be more than ``max_lines`` lines: the last then ends in "...".
    """
    words = " ".join(text.split())
    if max_lines is not None and len(words) > width * max_lines * 2:  # a book: its beginning is enough
        words = words[:width * max_lines * 2]
    words = _UNIT.sub(_NBSP, _PAIR.sub(f"{_NBSP}\\1{_NBSP}", words))
    lines = textwrap.wrap(words, width, break_long_words=False, break_on_hyphens=False, max_lines=max_lines,
                          placeholder=" \u2026")
    return _unglued("\n".join(lines))


_PLACEHOLDER = re.compile(r"\{([A-Za-z_]\w*)\.([^{}\s]+)\}")


def fill_description(text: str, values: Mapping[str, Mapping[str, Any]], *, where: str = "",
                     known: Sequence[str] | None = None) -> str:
    """A description with each ``{component.variable}`` the value the run used (``{{``, ``}}``: braces).

    ``values``: per component, the values the run used.  A placeholder of a component of ``known``
    (the run's components) that ``values`` does not know is refused
    (:class:`~cosim.errors.ScenarioError`, naming ``where``); any other unknown one is kept as written
    (a component left out; ``cosim list``, which knows only the scenario's own values: ``known`` empty).
    """
    unknown = []

    def value(match: re.Match[str]) -> str:
        component, name = match[1], match[2]
        table = values.get(component, {})
        if name not in table:
            if known is None or component in known:
                unknown.append(match[0])
            return match[0]
        return _number(table[name])

    filled = _PLACEHOLDER.sub(value, text.replace("{{", "\0").replace("}}", "\1"))
    if unknown:
        names = ", ".join(dict.fromkeys(unknown))
        msg = (f"{where + ': ' if where else ''}description: {names}: no parameter or input of that name "
               "in the system (a placeholder is {component.variable})")
        raise ScenarioError(msg)
    return filled.replace("\0", "{").replace("\1", "}")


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
                given = scenario.parameters.get(component, {}).get(name)
                if given is not None and not _same(given, value):
                    source = f"--set, over the scenario's {_number(given)}"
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
    used = {component: dict(values) for component, values in scenario.parameters.items()}  # and left out
    used |= {component: values | dict(plan.parameters.get(component, {}))
             for component, values in system.items()}
    description = fill_description(scenario.description, used, where=scenario.where, known=list(system))
    return Caption(scenario=scenario.name, description=description, speed=speed,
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
