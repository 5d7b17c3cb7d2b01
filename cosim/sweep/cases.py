"""A sweep's cases in a worker: each one co-simulation, its row of metrics, and its series if kept.

Each case is one co-simulation through the same master as ``run``
(:func:`cosim.engine.plan.prepare` and :func:`cosim.engine.master.simulate`): its row
is the same whether it runs alone, in a local cluster or on any Dask
cluster, bit for bit on one machine.  The cases go to the workers in
chunks of consecutive cases (:func:`run_chunk`, one Dask task each, sized by
:mod:`.cluster`); in a worker they share
its :class:`cosim.fmi.pool.Pool` (the FMUs extracted and read once, the
instances reset and reused), and a case costs little more than its steps.  A case that fails (a bad value,
fmi2Error, fmi2Fatal) is a row with its status and message.  Each row
carries the command that runs the case alone (``command``).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cosim.engine.columns import column_info, units_of
from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.result import RunResult
from cosim.errors import CosimError
from cosim.fmi.pool import Pool
from cosim.pictures.roles import roles
from cosim.system.ssp import read_ssp
from cosim.workdir import new_folder

from .file import METRICS, Case, Sweep

__all__ = ["SETTLED", "case_metrics", "run_case", "run_chunk", "series_of", "series_result"]

SETTLED = 0.1  # settling: |roll| stays within this fraction of its peak from then on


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


def series_result(series: dict[str, Any], name: str = "", *, row: dict[str, Any] | None = None,
                  step: float = 0.0, algorithm: str = "") -> RunResult:
    """The :class:`~cosim.engine.result.RunResult` of a kept series (:func:`series_of`).

    Its times, rows and columns (Integer and Boolean columns typed as recorded); with the case's
    ``row`` how it ended too (status, message, fall, wall time), and the run's ``step`` and
    ``algorithm``.
    """
    times = series["times"].tolist()
    columns = list(series["columns"])
    result = RunResult(name=name, algorithm=algorithm, step=step, times=times, columns=columns,
                       rows=np.asarray(series["values"]).reshape(len(times), len(columns)).tolist())
    types = series.get("types")
    if types:  # Integer and Boolean columns are written as whole numbers
        result.info = [c if c.name == "time" else dataclasses.replace(c, type=kind)
                       for c, kind in zip(column_info({}, result.columns), ["Real", *types])]
    if row is not None:
        result.status, result.message = str(row.get("status") or "completed"), str(row.get("message") or "")
        result.fell, result.fall_time = bool(row.get("fell")), row.get("fall_time")
        result.wall_time = float(row.get("wall_time") or 0.0)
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
            partial = err.result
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
