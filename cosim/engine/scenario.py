"""Scenarios: user-editable TOML files describing one co-simulation run.

A scenario names the system (an SSP package), the stop time and
communication step, the ordering (Gauss-Seidel or Jacobi), parameter
overrides per component, components to leave out, and time-table
disturbances on unconnected inputs::

    description = "50 N lateral push for 0.1 s at 1 s, riding at {rider.targetSpeed} m/s"
    system = "BicycleRider.ssp"
    stop_time = 10.0
    step = 0.01
    algorithm = "gauss-seidel"          # or "jacobi"
    without = []                        # e.g. ["rider"]

    [parameters.bicycle]
    speed_start = 5.0

    [[disturbances]]
    component = "bicycle"
    variable = "lateralForce"
    times = [1.0, 1.1]                  # s, increasing
    values = [50.0, 0.0]                # held from each time to the next

``description`` may name values the run uses, ``{component.variable}``: the
titles, the page and the summary show them as the run used them
(:func:`cosim.pictures.caption.fill_description`; ``{{`` and ``}}`` are braces).

``system`` is where the system package comes from: a file name alone
(``"BicycleRider.ssp"``, ``"MyBike.ssp"``) is looked for next to the
scenario's file first, then among the built packages (``dist/``, the
cache: :func:`cosim.system.dist.find_system`); a path with a folder in it
(``"systems/MyBike.ssp"``) or an absolute one names a file, relative to the
scenario's file, which must exist.  :attr:`Scenario.system` then holds the
absolute path of a file found that way, else the name.

Problems are collected in one pass and reported together
(:class:`~cosim.errors.ScenarioError`, one per line, each naming the file
and the entry).  Checks against the FMUs (do the components and variables
exist?) happen in :func:`cosim.engine.plan.prepare`.
"""

from __future__ import annotations

import bisect
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.errors import ScenarioError, shown

__all__ = ["SCENARIO_DIR", "Disturbance", "Scenario", "list_scenarios", "load_scenario"]

SCENARIO_DIR = Path(__file__).parents[1] / "scenarios"  # cosim/scenarios
ALGORITHMS = ("gauss-seidel", "jacobi")
_KEYS = {"description", "system", "stop_time", "step", "algorithm", "without", "parameters",
         "disturbances", "start_time"}


@dataclass(frozen=True)
class Disturbance:
    """A piecewise-constant time table on one input: ``values[i]`` from ``times[i]`` on."""

    component: str
    variable: str
    times: tuple[float, ...]
    values: tuple[float, ...]

    def value(self, t: float, before: float) -> float:
        """The value at time ``t`` (``before`` until the first time)."""
        i = bisect.bisect_right(self.times, t + 1e-9)  # the times at or before t: a table may be long
        return self.values[i - 1] if i else before


@dataclass(frozen=True)
class Scenario:
    """One run, as read from a TOML file (see the module docstring)."""

    name: str
    path: Path | None
    description: str
    system: str
    stop_time: float
    step: float
    algorithm: str = "gauss-seidel"
    start_time: float = 0.0
    without: tuple[str, ...] = ()
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    disturbances: tuple[Disturbance, ...] = ()
    label: str = ""  # how messages name the scenario's file

    @property
    def where(self) -> str:
        """The name messages use for this scenario's file."""
        return self.label or (self.path.name if self.path else self.name)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def parse_scenario(data: dict[str, Any], name: str, where: str, path: Path | None = None) -> Scenario:
    """Build a Scenario from TOML data, listing every problem at once."""
    problems = [f"{where}: unknown key {key!r}" for key in sorted(set(data) - _KEYS)]
    system = data.get("system", "BicycleRider.ssp")
    if not isinstance(system, str) or not system:
        problems.append(f"{where}: system = {shown(system)}: must be the name of an .ssp file")
    else:
        system, problem = _system_file(system, path)
        if problem:
            problems.append(f"{where}: {problem}")
    values = {}
    for key, default in (("stop_time", None), ("step", None), ("start_time", 0.0)):
        value = data.get(key, default)
        if value is None:
            problems.append(f"{where}: {key} is missing")
        elif not _number(value):
            problems.append(f"{where}: {key} = {shown(value)}: must be a finite number")
        values[key] = float(value) if _number(value) else math.nan
    if _number(data.get("step")) and not data["step"] > 0:
        problems.append(f"{where}: step = {data['step']!r}: must be positive")
    if (_number(data.get("stop_time")) and math.isfinite(values["start_time"])
            and not data["stop_time"] > values["start_time"]):
        problems.append(f"{where}: stop_time = {data['stop_time']!r}: must be after start_time "
                        f"= {values['start_time']!r}")
    algorithm = data.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        problems.append(f"{where}: algorithm = {algorithm!r}: must be one of {', '.join(ALGORITHMS)}")
    without = data.get("without", [])
    if not isinstance(without, list) or not all(isinstance(w, str) for w in without):
        problems.append(f"{where}: without = {shown(without)}: must be a list of component names")
        without = []
    parameters = data.get("parameters", {})
    if not isinstance(parameters, dict) or not all(isinstance(v, dict) for v in parameters.values()):
        problems.append(f"{where}: [parameters] must hold one table per component")
        parameters = {}
    for component, table in parameters.items():
        for variable, value in table.items():
            if not (_number(value) or isinstance(value, (bool, str))):
                problems.append(f"{where}: parameters.{component}.{variable} = {shown(value)}: "
                                "must be a finite number, a boolean or a string")
    disturbances = []
    raw = data.get("disturbances", [])
    if not isinstance(raw, list):
        problems.append(f"{where}: disturbances must be an array of tables ([[disturbances]])")
        raw = []
    for i, entry in enumerate(raw, start=1):
        label = f"{where}, disturbance {i}"
        if not isinstance(entry, dict):
            problems.append(f"{label}: must be a table")
            continue
        problems.extend(f"{label}: unknown key {key!r}"
                        for key in sorted(set(entry) - {"component", "variable", "times", "values"}))
        component, variable = entry.get("component"), entry.get("variable")
        times, vals = entry.get("times"), entry.get("values")
        if not isinstance(component, str) or not isinstance(variable, str):
            problems.append(f"{label}: needs component and variable (strings)")
            continue
        if not (isinstance(times, list) and isinstance(vals, list) and times
                and len(times) == len(vals)):
            problems.append(f"{label}: times and values must be non-empty lists of equal length")
            continue
        if not all(_number(v) for v in (*times, *vals)):
            problems.append(f"{label}: times and values must be finite numbers")
            continue
        if any(b <= a for a, b in itertools.pairwise(times)):
            problems.append(f"{label}: times must increase")
            continue
        disturbances.append(Disturbance(component, variable, tuple(map(float, times)),
                                        tuple(map(float, vals))))
    if problems:
        raise ScenarioError("\n".join(problems))
    return Scenario(name=name, path=path, description=str(data.get("description", "")),
                    system=system, stop_time=values["stop_time"], step=values["step"],
                    algorithm=algorithm, start_time=values["start_time"], without=tuple(without),
                    parameters={c: dict(t) for c, t in parameters.items()},
                    disturbances=tuple(disturbances), label=where)


def _system_file(system: str, path: Path | None) -> tuple[str, str | None]:
    """(the system as a Scenario holds it, the problem with it or None); see the module docstring."""
    given = Path(system).expanduser()
    has_folder = given.is_absolute() or len(given.parts) > 1
    base = path.parent if path is not None else Path.cwd()
    candidate = given if given.is_absolute() else base / given
    if has_folder:
        if not candidate.is_file():
            relative = "" if given.is_absolute() else " (relative to the scenario's file)"
            return system, f"system = {system!r}: no such file {candidate.resolve()}{relative}"
        return str(candidate.resolve()), None
    if path is not None and path.parent.resolve() != SCENARIO_DIR.resolve() and candidate.is_file():
        return str(candidate.resolve()), None
    return system, None


def _find(name_or_path: str) -> Path:
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" and candidate.is_file():
        return candidate
    bundled = SCENARIO_DIR / f"{name_or_path}.toml"
    if bundled.is_file():
        return bundled
    known = ", ".join(list_scenarios())
    msg = f"unknown scenario {name_or_path!r} (known: {known}; or give a .toml file)"
    raise ScenarioError(msg)


def load_scenario(name_or_path: str) -> Scenario:
    """Read a bundled scenario by name (``lane-change``) or a TOML file by path."""
    path = _find(name_or_path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        msg = f"{path.name}: not UTF-8 text (byte {err.start}: {err.reason}); TOML files are UTF-8"
        raise ScenarioError(msg) from None
    except OSError as err:
        msg = f"{path.name}: cannot read ({err.strerror or err})"
        raise ScenarioError(msg) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        msg = f"{path.name}: not valid TOML ({' '.join(str(err).split())})"
        raise ScenarioError(msg) from None
    except RecursionError:
        msg = f"{path.name}: nested too deeply to be a scenario"
        raise ScenarioError(msg) from None
    return parse_scenario(data, path.stem, path.name, path)


def list_scenarios() -> list[str]:
    """Names of the bundled scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
