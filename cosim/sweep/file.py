"""A sweep file (TOML): the scenario it runs, its axes of values, and the cases they make.

A sweep file (TOML) names a scenario and its axes::

    description = "Where does the uncontrolled bicycle recover by itself?"
    scenario = "slow-balance"            # bundled, or a .toml path (relative to this file)
    without = ["rider"]                  # components to leave out
    stop_time = 20.0                     # optional overrides of the scenario's
    step = 0.01
    metric = "fell"                      # what the heat map shows (see METRICS)

    [set]                                # the same value in every case
    "bicycle.roll_start" = 0.0

    [axes]                               # any value a scenario can set
    "bicycle.speed_start" = {from = 0.5, to = 10.0, num = 20}   # a grid
    "bicycle.rollRate_start" = [0.05, 0.5, 1.0]                # a list
    "rider.maxRollReference" = {low = 0.1, high = 0.4}         # random, uniform

    [random]                             # with random axes: how many samples, which seed
    samples = 50
    seed = 1

    [ties]                               # values tied to an axis
    "rider.targetSpeed" = "bicycle.speed_start"

    [plot]
    lines = "weave-capsize"              # the linear weave and capsize speeds on the speed axis

The cases are the product of the grid and list axes (first axis slowest),
crossed with the random samples (drawn with numpy's PCG64 from the seed);
at most ``MAX_CASES`` = 100 000 of them (a sweep file asking for more is
refused before anything runs: at 2-3 cases a second on two cores that is
half a day already).  They are made one by one as the sweep submits them
(:mod:`.cluster`); each is one co-simulation through the same master as ``run`` (:mod:`.cases`).
"""

from __future__ import annotations

import itertools
import math
import shlex
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any

import numpy as np

from cosim.engine.scenario import Scenario, load_scenario
from cosim.errors import ScenarioError, shown

__all__ = ["KEYS", "MAX_CASES", "METRICS", "SWEEP_DIR", "Case", "Sweep", "list_sweeps", "load_sweep",
           "parse_sweep"]

MAX_CASES = 100_000  # cases of one sweep

SWEEP_DIR = Path(__file__).parents[1] / "sweeps"  # cosim/sweeps
METRICS = ("fell", "fall_time", "max_abs_roll", "final_abs_roll", "recovered", "final_lateral_error",
           "settling_time", "steer_torque_peak", "steer_torque_rms")
KEYS = {"description", "scenario", "without", "stop_time", "step", "metric", "axes", "random", "ties",
        "plot", "set"}  # the keys a sweep file may have


@dataclass(frozen=True)
class Case:
    """One co-simulation of a sweep: its number and the values it sets (``component.variable``)."""

    index: int
    values: dict[str, Any]

    def overrides(self) -> dict[str, dict[str, Any]]:
        """``{component: {variable: value}}``."""
        out: dict[str, dict[str, Any]] = {}
        for key, value in self.values.items():
            component, variable = key.split(".", 1)
            out.setdefault(component, {})[variable] = value
        return out


@dataclass(frozen=True)
class Sweep:
    """A sweep read from TOML (see the module docstring)."""

    name: str
    description: str
    scenario: Scenario
    scenario_ref: str  # how ``run`` names the scenario (a bundled name or a path)
    axes: dict[str, tuple[Any, ...] | None]  # None: a random axis
    random: dict[str, tuple[float, float]] = field(default_factory=dict)
    samples: int = 0
    seed: int = 0
    ties: dict[str, str] = field(default_factory=dict)
    fixed: dict[str, Any] = field(default_factory=dict)
    without: tuple[str, ...] = ()
    stop_time: float | None = None
    step: float | None = None
    metric: str = "fell"
    lines: str = ""

    def count(self) -> int:
        """How many cases there are (without making them)."""
        return math.prod(len(v) for v in self.axes.values() if v is not None) * (self.samples if self.random
                                                                                 else 1)

    def iter_cases(self) -> Iterator[Case]:
        """Every case, numbered from 0, made one at a time."""
        grid = [(k, v) for k, v in self.axes.items() if v is not None]
        names = [k for k, _ in grid]
        draws: list[dict[str, float]] = [{}]
        if self.random:
            rng = np.random.Generator(np.random.PCG64(self.seed))
            draws = [{k: float(rng.uniform(low, high)) for k, (low, high) in self.random.items()}
                     for _ in range(self.samples)]
        index = 0
        for combo in itertools.product(*(v for _, v in grid)):
            for draw in draws:
                values = dict(self.fixed) | dict(zip(names, combo)) | draw
                values |= {tied: values[axis] for tied, axis in self.ties.items()}
                yield Case(index, values)
                index += 1

    def cases(self) -> list[Case]:
        """Every case, numbered from 0."""
        return list(self.iter_cases())

    def command(self, case: Case) -> str:
        """The command line that runs ``case`` alone."""
        words = ["python", "-m", "cosim", "run", self.scenario_ref]
        if self.stop_time is not None:
            words += ["--stop-time", repr(self.stop_time)]
        if self.step is not None:
            words += ["--step", repr(self.step)]
        for component in self.without:
            words += ["--without", component]
        for key, value in case.values.items():
            text = ("true" if value else "false") if isinstance(value, bool) else (
                repr(value) if isinstance(value, float) else str(value))
            words += ["--set", f"{key}={text}"]
        return shlex.join(words)


def _axis(key: str, spec: Any, where: str, problems: list[str]) -> tuple[Any, ...]:
    if isinstance(spec, list):
        if not spec:
            problems.append(f"{where}: axes.{key}: an empty list")
        return tuple(spec)
    if isinstance(spec, dict) and set(spec) == {"from", "to", "num"}:
        low, high, num = spec["from"], spec["to"], spec["num"]
        finite = all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                     for v in (low, high))
        if not (finite and isinstance(num, int) and not isinstance(num, bool) and num >= 1):
            problems.append(f"{where}: axes.{key}: from and to must be finite numbers, "
                            "num a positive integer")
            return ()
        if num > MAX_CASES:
            problems.append(f"{where}: axes.{key}: num = {num}: more than the {MAX_CASES} cases a sweep "
                            "may have (cosim.sweep.file.MAX_CASES)")
            return ()
        if num == 1:
            return (float(low),)
        first, span = Decimal(repr(float(low))), Decimal(repr(float(high))) - Decimal(repr(float(low)))
        return tuple(float(first + span * k / (num - 1)) for k in range(num))  # 0.3, not 0.30000000000000004
    if isinstance(spec, dict) and set(spec) == {"low", "high"}:
        low, high = spec["low"], spec["high"]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                   for v in (low, high)) or not low < high:
            problems.append(f"{where}: axes.{key}: low and high must be finite numbers, low < high")
            return (0.0, 1.0)
        return (float(low), float(high))
    problems.append(f"{where}: axes.{key} = {shown(spec)}: give a list, {{from, to, num}} or {{low, high}}")
    return ()


def parse_sweep(data: dict[str, Any], name: str, where: str, base: Path | None = None) -> Sweep:
    """Build a Sweep from TOML data, listing every problem at once."""
    problems = [f"{where}: unknown key {key!r}" for key in sorted(set(data) - KEYS)]
    ref = data.get("scenario")
    scenario = None
    if not isinstance(ref, str) or not ref:
        problems.append(f"{where}: scenario: give a bundled scenario's name or a .toml file")
    else:
        if ref.endswith(".toml") and base is not None and not Path(ref).is_absolute():
            ref = str((base / ref).resolve())
        try:
            scenario = load_scenario(ref)
        except ScenarioError as err:
            problems.append(str(err))
    axes_data = data.get("axes", {})
    axes: dict[str, Any] = {}
    random: dict[str, tuple[float, float]] = {}
    if not isinstance(axes_data, dict) or not axes_data:
        problems.append(f"{where}: [axes] must name at least one axis")
        axes_data = {}
    for key, spec in axes_data.items():
        if key.count(".") < 1 or not all(key.split(".", 1)):
            problems.append(f"{where}: axes.{key}: name it COMPONENT.VARIABLE")
        values = _axis(key, spec, where, problems)
        if isinstance(spec, dict) and set(spec) == {"low", "high"}:
            random[key] = values  # type: ignore[assignment]
            axes[key] = None
        else:
            axes[key] = values
    random_spec = data.get("random", {})
    samples, seed = 0, 0
    if random:
        samples, seed = random_spec.get("samples"), random_spec.get("seed", 0)
        if not (isinstance(samples, int) and not isinstance(samples, bool) and samples >= 1):
            problems.append(f"{where}: random.samples = {shown(samples)}: a positive integer, "
                            "with random axes")
            samples = 0
        if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
            problems.append(f"{where}: random.seed = {shown(seed)}: a non-negative integer")
            seed = 0
    ties = data.get("ties", {})
    if not isinstance(ties, dict) or not all(isinstance(v, str) for v in ties.values()):
        problems.append(f"{where}: [ties] maps COMPONENT.VARIABLE to an axis name")
        ties = {}
    problems += [f"{where}: ties.{tied} = {axis!r}: no such axis" for tied, axis in ties.items()
                 if axis not in axes]
    without = data.get("without", [])
    if not isinstance(without, list) or not all(isinstance(w, str) for w in without):
        problems.append(f"{where}: without = {shown(without)}: a list of component names")
        without = []
    fixed = data.get("set", {})
    if not isinstance(fixed, dict) or any(isinstance(v, (dict, list)) for v in fixed.values()):
        problems.append(f"{where}: [set] maps COMPONENT.VARIABLE to one value each")
        fixed = {}
    problems += [f"{where}: set.{key}: name it COMPONENT.VARIABLE" for key in fixed
                 if key.count(".") < 1 or not all(key.split(".", 1))]
    times = {}
    for key in ("stop_time", "step"):
        value = data.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            problems.append(f"{where}: {key} = {shown(value)}: a number")
            value = None
        times[key] = None if value is None else float(value)
    metric = data.get("metric", "fell")
    if metric not in METRICS:
        problems.append(f"{where}: metric = {shown(metric)}: one of {', '.join(METRICS)}")
    plot = data.get("plot", {})
    lines = plot.get("lines", "") if isinstance(plot, dict) else ""
    if lines not in ("", "weave-capsize"):
        problems.append(f"{where}: plot.lines = {shown(lines)}: only 'weave-capsize'")
    if random and isinstance(samples, int) and samples > MAX_CASES:
        problems.append(f"{where}: random.samples = {samples}: more than the {MAX_CASES} cases a sweep "
                        "may have (cosim.sweep.file.MAX_CASES)")
        samples = 0
    count = math.prod(len(v) for v in axes.values() if v is not None) * (samples if random else 1)
    if count > MAX_CASES:
        sizes = " x ".join(str(len(v) if v is not None else samples) for v in axes.values())
        problems.append(f"{where}: {sizes} = {count} cases, more than the {MAX_CASES} a sweep may have "
                        "(cosim.sweep.file.MAX_CASES)")
    if problems or scenario is None:
        raise ScenarioError("\n".join(problems))
    return Sweep(name=name, description=str(data.get("description", "")), scenario=scenario,
                 scenario_ref=ref, axes=axes, random=random, samples=samples, seed=seed, ties=dict(ties),
                 fixed=dict(fixed),
                 without=tuple(without), stop_time=times["stop_time"], step=times["step"], metric=metric,
                 lines=lines)


def load_sweep(name_or_path: str) -> Sweep:
    """A bundled sweep by name (``self-stability``) or a sweep file by path."""
    path = Path(name_or_path)
    if not (path.suffix == ".toml" and path.is_file()):
        path = SWEEP_DIR / f"{name_or_path}.toml"
        if not path.is_file():
            msg = (f"unknown sweep {name_or_path!r} (bundled: {', '.join(list_sweeps())}; "
                   "or give a .toml file)")
            raise ScenarioError(msg)
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError) as err:
        msg = f"{path.name}: not a valid sweep file ({' '.join(str(err).split())})"
        raise ScenarioError(msg) from None
    return parse_sweep(data, path.stem, path.name, path.parent)


def list_sweeps() -> list[str]:
    """Names of the bundled sweeps."""
    return sorted(p.stem for p in SWEEP_DIR.glob("*.toml"))
