"""Sweeps: many co-simulations of one scenario over axes of values, run on Dask.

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
half a day already).  They are made one by one as the sweep submits them,
at most ``IN_FLIGHT`` = 256 at a time.
Each case is one co-simulation through the same master as ``run``
(:func:`cosim.engine.plan.prepare` and :func:`cosim.engine.master.simulate`): its row
is the same whether it runs alone, in a local cluster or on any Dask
cluster, bit for bit on one machine.  The cases go to the workers in
chunks of consecutive cases (:func:`run_chunk`, one Dask task each, sized to
about ``CHUNK_SECONDS`` by the cases' measured cost); in a worker they share
its :class:`cosim.fmi.pool.Pool` (the FMUs extracted and read once, the
instances reset and reused), and a case costs little more than its steps.  A case that fails (a bad value,
fmi2Error, fmi2Fatal) is a row with its status and message.  Each row
carries the command that runs the case alone (``command``).
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import os
import shlex
import shutil
import threading
import time
import tomllib
from collections.abc import Callable, Container, Iterator, Sequence
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any

import numpy as np

from cosim.engine.columns import units_of
from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.result import RunResult
from cosim.engine.scenario import Scenario, load_scenario
from cosim.errors import CosimError, ScenarioError, shown
from cosim.fmi.pool import Pool
from cosim.pictures.roles import roles
from cosim.workdir import new_folder, remove_stale

__all__ = ["IN_FLIGHT", "MAX_CASES", "METRICS", "SWEEP_DIR", "Case", "Sweep", "SweepStats", "case_metrics",
           "connect", "list_sweeps", "load_sweep", "run_case", "run_cases", "run_chunk"]

MAX_CASES = 100_000  # cases of one sweep
IN_FLIGHT = 256  # cases submitted and not yet finished, at most

SWEEP_DIR = Path(__file__).parents[1] / "sweeps"  # cosim/sweeps
METRICS = ("fell", "fall_time", "max_abs_roll", "final_abs_roll", "recovered", "final_lateral_error",
           "settling_time", "steer_torque_peak", "steer_torque_rms")
SETTLED = 0.1  # settling: |roll| stays within this fraction of its peak from then on
_KEYS = {"description", "scenario", "without", "stop_time", "step", "metric", "axes", "random", "ties",
         "plot", "set"}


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
    problems = [f"{where}: unknown key {key!r}" for key in sorted(set(data) - _KEYS)]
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


# -- one case -------------------------------------------------------------------------------------------
def _column(result: RunResult, name: str) -> np.ndarray | None:
    return result.series(name) if name in result.columns and result.n_rows else None


def case_metrics(result: RunResult, connections: Sequence[Connection] = ()) -> dict[str, Any]:
    """The numbers a sweep reports of one run (None where they do not apply).

    The controller's steer torque and lateral error are found by what drives the bicycle
    (:func:`cosim.pictures.roles.roles`: the output connected to its ``steerTorque``), whatever the
    controller's component is called.
    """
    found = roles(result.columns, connections)
    roll = _column(result, "bicycle.roll")
    out: dict[str, Any] = dict.fromkeys(METRICS)
    out["fell"], out["fall_time"] = result.fell, result.fall_time
    if roll is not None:
        magnitude = np.abs(roll)
        peak = float(magnitude.max())
        out["max_abs_roll"], out["final_abs_roll"] = peak, float(magnitude[-1])
        out["recovered"] = bool(not result.fell and result.status == "completed" and magnitude[-1] < peak)
        outside = np.nonzero(magnitude > SETTLED * peak)[0]
        if not result.fell and peak > 0.0 and len(outside) and outside[-1] + 1 < len(magnitude):
            out["settling_time"] = float(result.times[outside[-1] + 1] - result.times[0])
    lateral = _column(result, found["lateral_error"]) if "lateral_error" in found else None
    if lateral is not None:
        out["final_lateral_error"] = float(lateral[-1])
    torque = _column(result, found["steer_torque"]) if "steer_torque" in found else None
    if torque is not None:
        out["steer_torque_peak"] = float(np.abs(torque).max())
        out["steer_torque_rms"] = float(np.sqrt(np.mean(torque * torque)))
    return out


_SYSTEMS: dict[str, Any] = {}  # per process: package digest -> the system, extracted into the run folder
_POOL: list[Pool] = []  # per process: the FMUs extracted once and the instances kept (cosim.fmi.pool)


def _system(ssp: bytes, digest: str) -> tuple[Any, Pool]:
    """The system package, extracted once per process into its run folder; and the process's pool.

    The run folder is this process's (:func:`cosim.workdir.new_folder`): the sweep removes it once its
    process is gone (:func:`cosim.workdir.remove_stale`).
    """
    if not _POOL:
        folder = new_folder("sweep")
        (folder / "fmus").mkdir()
        _POOL.append(Pool(folder / "fmus"))
    pool = _POOL[0]
    if digest not in _SYSTEMS:
        from cosim.system.ssp import read_ssp

        folder = pool.folder.parent / f"system-{digest[:16]}"
        folder.mkdir()
        path = folder / "system.ssp"
        path.write_bytes(ssp)
        _SYSTEMS[digest] = read_ssp(path, folder / "system")
    return _SYSTEMS[digest], pool


def series_of(result: RunResult) -> dict[str, Any]:
    """A run's time series as a sweep keeps them: ``{"columns", "times", "values"}`` (numpy arrays).

    ``cosim.results.files.csv_text(series_result(series))`` is the CSV ``run`` writes of the same run.
    """
    return {"columns": list(result.columns), "times": np.array(result.times, dtype=float),
            "values": result.values, "types": [c.type for c in result.info[1:]]}


def series_result(series: dict[str, Any], name: str = "") -> RunResult:
    """The :class:`~cosim.engine.result.RunResult` of a kept series (its times and rows; nothing else)."""
    from cosim.engine.columns import column_info

    result = RunResult(name=name, algorithm="", step=0.0, times=series["times"].tolist(),
                       rows=series["values"].tolist(), columns=list(series["columns"]))
    types = series.get("types")
    if types:  # Integer and Boolean columns are written as whole numbers
        result.info = [c if c.name == "time" else dataclasses.replace(c, type=kind)
                       for c, kind in zip(column_info({}, result.columns), ["Real", *types])]
    return result


def run_case(sweep: Sweep, case: Case, ssp: bytes, digest: str, keep_series: bool = False
             ) -> dict[str, Any]:
    """Run one case; its row (and, with ``keep_series``, its time series as ``series``: :func:`series_of`)."""
    return _case(sweep, case, ssp, digest, keep_series)[0]


def _case(sweep: Sweep, case: Case, ssp: bytes, digest: str, keep_series: bool
          ) -> tuple[dict[str, Any], float]:
    """:func:`run_case`'s row, and the time of the case's steps [s] (0 where it did not step)."""
    row: dict[str, Any] = {"case": case.index, **case.values, "status": "", "message": ""}
    row |= dict.fromkeys(METRICS)
    started = time.perf_counter()
    stepping = 0.0
    try:
        system, pool = _system(ssp, digest)
        plan = prepare(sweep.scenario, system.fmus, [Connection(*c) for c in system.connections],
                       system.parameters, stop_time=sweep.stop_time, step=sweep.step,
                       overrides=case.overrides(), without=sweep.without, models=pool.models(system.fmus))
        try:
            result = simulate(plan, pool=pool, as_array=True)
        except CosimError as err:
            partial = getattr(err, "result", None)
            row["status"], row["message"] = "error", " ".join(str(err).split())
            if partial is not None:
                stepping = partial.step_time
                row |= case_metrics(partial, plan.connections)
                if keep_series:
                    row["series"] = series_of(partial)
        else:
            stepping = result.step_time
            row |= case_metrics(result, plan.connections)
            row["status"], row["message"] = result.status, result.message
            if keep_series:
                row["series"] = series_of(result)
    except CosimError as err:
        row["status"], row["message"] = "bad input", " ".join(str(err).split())
    except Exception as err:  # noqa: BLE001 - any failure of a case is its row, never the sweep's end
        row["status"], row["message"] = "error", f"{type(err).__name__}: {err}"
    row["wall_time"] = time.perf_counter() - started
    row["command"] = sweep.command(case)
    return row, stepping


_RAN: list[int] = []  # per process: the cases run (the first one pays for starting the FMUs)


def _resident_mib() -> float:
    """The resident memory of this process [MiB] (/proc/self/statm; 0 where there is none)."""
    try:
        pages = int(Path("/proc/self/statm").read_text(encoding="ascii").split()[1])
    except (OSError, ValueError, IndexError):
        return 0.0
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def run_chunk(sweep: Sweep, cases: list[Case], ssp: bytes, digest: str, keep_series: bool = False
              ) -> dict[str, Any]:
    """Run a chunk of cases in turn (one Dask task); their rows, and what the worker measured.

    Returns ``{"rows": [...], "worker": pid, "wall": s, "steps": s, "first": (wall, steps) of the
    worker's first case if this chunk had it, else None, "rss_mib": resident memory after it, "units":
    component.variable -> unit}``.
    """
    started = time.perf_counter()
    rows, steps, first = [], 0.0, None
    for case in cases:
        row, stepping = _case(sweep, case, ssp, digest, keep_series)
        if not _RAN:
            first = (row["wall_time"], stepping)
        _RAN.append(case.index)
        rows.append(row)
        steps += stepping
    system, pool = _system(ssp, digest)
    return {"rows": rows, "worker": os.getpid(), "wall": time.perf_counter() - started, "steps": steps,
            "first": first, "rss_mib": _resident_mib(), "units": units_of(pool.models(system.fmus))}


@dataclass
class SweepStats:
    """What a sweep measured of itself (filled by :func:`run_cases`).

    ``workers``: per worker (its pid, as a string), the cases it ran, the
    wall time of its chunks and of their cases' steps [s] without its first
    case, its first case's wall time and steps, its resident memory after its
    first and after its last chunk [MiB].
    """

    cluster_start: float = 0.0  # s to start the local cluster and connect (0 for --scheduler)
    units: dict[str, str] = field(default_factory=dict)  # component.variable -> unit (from the workers)
    chunks: int = 0
    retried: int = 0  # cases run again, one by one, after the worker running their chunk died
    workers: dict[str, dict[str, Any]] = field(default_factory=dict)

    def add(self, chunk: dict[str, Any]) -> None:
        """Note one finished chunk."""
        self.chunks += 1
        self.units = self.units or chunk.get("units", {})
        w = self.workers.setdefault(str(chunk["worker"]), {"cases": 0, "wall": 0.0, "steps": 0.0,
                                                           "first": None, "rss_first_mib": chunk["rss_mib"],
                                                           "rss_last_mib": chunk["rss_mib"]})
        w["cases"] += len(chunk["rows"])
        wall, steps = chunk["wall"], chunk["steps"]
        if chunk["first"] is not None:
            w["first"] = list(chunk["first"])
            wall, steps = wall - chunk["first"][0], steps - chunk["first"][1]
            w["rss_first_mib"] = chunk["rss_mib"]
        w["wall"] += wall
        w["steps"] += steps
        w["rss_last_mib"] = chunk["rss_mib"]

    def summary(self) -> dict[str, Any]:
        """For the sweep's JSON: the figures, and the ratio of the cases' wall time to their steps'."""
        wall = sum(w["wall"] for w in self.workers.values())
        steps = sum(w["steps"] for w in self.workers.values())
        return {"cluster_start_s": self.cluster_start, "chunks": self.chunks, "retried": self.retried,
                "case_wall_over_steps": wall / steps if steps > 0 else None, "workers": self.workers}


CHUNK_SECONDS = 0.5  # a chunk's cases take about this long (so a task's scheduling is a small part)
MAX_CHUNK = 64
CHUNKS_QUEUED = 3  # chunks submitted per worker and not yet finished, at most


def _chunk_size(stats: SweepStats, left: int, workers: int) -> int:
    """Cases for the next chunk: about CHUNK_SECONDS of them, by the mean wall time of the cases so far.

    One case per chunk until a case has finished (its cost unknown); never more than a share of what
    is left that keeps every worker busy to the end.
    """
    done = sum(w["cases"] - (w["first"] is not None) for w in stats.workers.values())
    wall = sum(w["wall"] for w in stats.workers.values())
    if done <= 0 or wall <= 0:
        return 1
    size = round(CHUNK_SECONDS / (wall / done))
    return max(1, min(MAX_CHUNK, size, left // (2 * max(1, workers)) or 1))


def connect(scheduler: str, timeout: float = 10.0) -> Any:
    """A Dask client of the scheduler at ``scheduler``, or a one-line error why not.

    The address is checked first (a scheme Dask knows, a host and a port);
    then a Dask handshake and an ``identity`` request, bounded as a whole by
    ``timeout`` seconds, must come back from a scheduler before the client
    connects: a port that accepts connections but never speaks Dask, or
    speaks something else, is refused instead of hanging (Dask bounds only
    the TCP connection) or failing on what it sent (a garbage frame length
    was "Unable to allocate 3.01 EiB").

    Raises
    ------
    CosimError
        (exit status 2) Naming the address and what went wrong.
    """
    import asyncio

    from distributed import Client
    from distributed.comm import connect as comm_connect
    from distributed.comm import parse_address
    from distributed.comm.registry import get_backend

    label = f"--scheduler {scheduler!r}"
    if not scheduler.strip():
        msg = f"{label}: give a Dask scheduler's address, e.g. tcp://127.0.0.1:8786"
        raise CosimError(msg)
    try:
        scheme, location = parse_address(scheduler)
        get_backend(scheme).get_address_host_port(location)
    except (ValueError, TypeError) as err:
        msg = f"{label}: not a Dask scheduler's address ({err}); e.g. tcp://127.0.0.1:8786"
        raise CosimError(msg) from None

    async def identity() -> Any:
        comm = await comm_connect(scheduler, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(identity(), timeout))
    except TimeoutError:
        msg = f"{label}: no Dask scheduler answered within {timeout:g} s"
        raise CosimError(msg) from None
    except Exception as err:  # noqa: BLE001 - whatever the other end did: one line
        text = " ".join(str(err).split())[:160]
        msg = f"{label}: cannot connect to a Dask scheduler there ({type(err).__name__}: {text})"
        raise CosimError(msg) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        msg = f"{label}: answers, but not as a Dask scheduler"
        raise CosimError(msg)
    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as err:
        msg = f"{label}: cannot connect ({err})"
        raise CosimError(msg) from None


def run_cases(sweep: Sweep, ssp_path: Path, *, scheduler: str | None = None, workers: int | None = None,
              keep_series: bool = False, progress: Callable[[int, int], None] | None = None,
              stop: Callable[[], str | None] | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None,
              skip: Container[int] = (), stats: SweepStats | None = None,
              closing: list[threading.Thread] | None = None) -> list[dict[str, Any]]:
    """Run every case on Dask, in chunks; the rows in case order (finished ones only, if stopped).

    The cases are made as the sweep goes and submitted in chunks of
    consecutive cases (one Dask task each, sized to about
    ``CHUNK_SECONDS`` by the cases' measured cost: :func:`_chunk_size`), at
    most ``IN_FLIGHT`` cases at a time; the sweep itself and the system
    package are sent to the workers once.  Each worker extracts the FMUs
    once and reuses its instances from case to case (:mod:`cosim.fmi.pool`).
    A worker that dies (killed, out of memory) loses nothing: Dask runs its
    chunk on another worker, and a chunk that cannot be run is run again one
    case at a time; a case that kills every worker it runs on is a row with
    status ``error`` saying so.  No row is given twice.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    ssp_path : Path
        The system package; its bytes go to every worker once.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``, checked by
        :func:`connect`); None: a local cluster of ``workers`` processes
        (default: one per core), one thread each.
    keep_series : bool
        Return each case's time series (``row["series"]``).
    progress : callable, optional
        Called with (cases done, cases) after each case.
    stop : callable, optional
        Asked after each chunk and while waiting for one (every 0.1 s); a
        reason ends the sweep with the finished rows (the others are
        cancelled).
    on_row : callable, optional
        Called with each row as its case finishes (in the order they
        finish), e.g. to write it at once; what it raises ends the sweep
        (the others cancelled) and goes to the caller.
    skip : container of int
        Cases not to run (``--resume``: those whose rows the table holds).
    stats : SweepStats, optional
        Filled with what the sweep measured of itself.
    closing : list, optional
        Where given, the client and the local cluster are closed by a thread appended to it (the
        workers take a while to end; the caller writes its results meanwhile and joins the thread);
        else before this returns.
    """
    import hashlib

    import dask
    from distributed import Client, LocalCluster, as_completed

    total = sweep.count()
    stats = stats if stats is not None else SweepStats()
    if skip and all(i in skip for i in range(total)):
        return []  # nothing left to run (--resume of a finished sweep)
    remove_stale()
    ssp = ssp_path.read_bytes()
    digest = hashlib.sha256(ssp).hexdigest()
    rows: dict[int, dict[str, Any]] = {}
    cluster = scratch = None
    started = time.perf_counter()
    client = connect(scheduler) if scheduler is not None else None
    n_workers = workers or os.cpu_count() or 1
    if client is None:
        scratch = new_folder("dask")  # the workers' scratch space
        # the workers' own logs stay quiet below CRITICAL: a case's failure is its row, and a worker still
        # sending its heartbeat while the cluster closes (after a stop or a full disk) logs an ERROR with
        # a traceback that is no failure of the sweep's
        # no statistical profiler in the workers: it samples each worker's stack every 10 ms and keeps
        # what it saw, a worker's memory growing by about 2 MB per 1000 cases (its stacks run through
        # the FMUs' own Python in per-run folders), for a profile nobody reads here
        with dask.config.set({"temporary-directory": scratch, "distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1,
                                   processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL,
                                   scheduler_port=0, local_directory=scratch)
        client = Client(cluster)
        stats.cluster_start = time.perf_counter() - started
    else:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    pending: dict[Any, list[Case]] = {}  # future -> its cases
    in_flight = 0
    try:
        shared = client.scatter(ssp, broadcast=True, hash=False)
        shared_sweep = client.scatter(sweep, broadcast=True, hash=False)
        cases = (case for case in sweep.iter_cases() if case.index not in skip)
        left = total - sum(1 for i in range(total) if i in skip) if skip else total
        retry: list[Case] = []  # the cases of a chunk that failed, to run one by one
        finished = as_completed()

        def submit() -> None:
            nonlocal in_flight, left
            # a few chunks per worker queued (each starts at once), at most IN_FLIGHT cases
            while in_flight < IN_FLIGHT and len(pending) < CHUNKS_QUEUED * n_workers:
                if retry:
                    chunk = [retry.pop(0)]
                else:
                    size = min(_chunk_size(stats, left, n_workers), IN_FLIGHT - in_flight)
                    chunk = list(itertools.islice(cases, size))
                    left -= len(chunk)
                if not chunk:
                    return
                future = client.submit(run_chunk, shared_sweep, chunk, shared, digest, keep_series,
                                       pure=False)
                pending[future] = chunk
                in_flight += len(chunk)
                finished.add(future)

        def take(future: Any) -> list[dict[str, Any]]:
            """The rows of a finished chunk; a failed chunk's cases again, one by one (or as rows)."""
            nonlocal in_flight
            chunk = pending.pop(future)
            in_flight -= len(chunk)
            try:
                done = future.result()
            except Exception as err:  # noqa: BLE001 - its worker died (KilledWorker), or Dask could not run it
                if len(chunk) > 1:
                    stats.retried += len(chunk)
                    retry.extend(chunk)
                    return []
                text = " ".join(f"{type(err).__name__}: {err}".split())[:300]
                return [{"case": chunk[0].index, **chunk[0].values, "status": "error",
                         "message": f"the worker running this case died ({text})", **dict.fromkeys(METRICS),
                         "wall_time": None, "command": sweep.command(chunk[0])}]
            stats.add(done)
            return done["rows"]

        submit()
        while pending:
            batch = finished.next_batch(block=False)
            if not batch:
                if stop is not None and stop():
                    break
                time.sleep(0.1)
                continue
            for future in batch:
                for row in take(future):
                    if row["case"] in rows:  # never twice (a chunk Dask ran again after a worker died)
                        continue
                    rows[row["case"]] = row
                    if on_row is not None:
                        on_row(row)
                    if progress is not None:
                        progress(len(rows), total - len(skip) if skip else total)
            if stop is not None and stop():
                break
            submit()
    finally:
        if pending:
            client.cancel(list(pending))

        def close() -> None:
            client.close()
            if cluster is not None:
                cluster.close()
                shutil.rmtree(scratch, ignore_errors=True)
                remove_stale()  # the workers' folders (each worker extracts the system once)

        if closing is None:
            close()
        else:  # the caller writes its results while the workers end, and waits for this before it returns
            closer = threading.Thread(target=close, name="closing the Dask cluster")
            closer.start()
            closing.append(closer)
    return [rows[i] for i in sorted(rows)]
