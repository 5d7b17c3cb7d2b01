"""A sweep end to end: load and check it, run its cases on Dask, write its table, summary, picture, pages."""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.engine.columns import units_of
from cosim.engine.plan import Connection, prepare
from cosim.errors import CosimError, ResultsError, ScenarioError
from cosim.fmi.fmu import read_model
from cosim.pictures import ride_page
from cosim.pictures.units import shown_units
from cosim.results.files import (
    check_folder,
    check_names,
    file_entry,
    hold,
    remove_files,
    remove_partials,
    write_text_whole,
)
from cosim.system.dist import system_path
from cosim.system.parameters import parse_set, set_text
from cosim.system.ssp import read_ssp
from cosim.workdir import run_folder

from . import report
from .cases import series_result
from .cluster import Closing, SweepStats, run_cases
from .file import Case, Sweep, load_sweep
from .page import CASE_FRAMES, write_page

# plotly is imported where the case pages are written (start-up time: a sweep without --html needs none)

__all__ = ["SweepOutputs", "run_sweep"]


@dataclass(frozen=True)
class SweepOutputs:
    """Files a sweep wrote."""

    table: Path
    summary: Path
    picture: Path | None
    series: list[Path]
    page: Path | None = None  # the sweep's page (--html)
    parquet: Path | None = None
    removed: tuple[str, ...] = ()  # files of an earlier run of the sweep it did not write, removed


@dataclass(frozen=True)
class _Job:
    """What :func:`run_sweep` has checked and :func:`_results` runs: the sweep, where, and how."""

    sweep: Sweep
    folder: Path  # the results folder (checked)
    ssp: Path  # the system package
    units: dict[str, str]  # component.variable -> unit (the FMUs')
    scheduler: str | None
    workers: int | None
    keep_series: bool
    html: bool
    resume: bool
    progress: Callable[[int, int], None] | None
    stop: Callable[[], str | None] | None
    started: float  # time.perf_counter() when the sweep started


def run_sweep(sweep: str, *, out: str | Path = "results", scheduler: str | None = None,
              workers: int | None = None, keep_series: bool = False, ssp: str | Path | None = None,
              dist: str | Path | None = None, html: bool = False,
              progress: Callable[[int, int], None] | None = None,
              stop: Callable[[], str | None] | None = None, resume: bool = False,
              set: Sequence[str] | None = None,  # noqa: A002 - the option's name
              ) -> tuple[list[dict[str, Any]], SweepOutputs]:
    """Run a sweep (:mod:`cosim.sweep.file`) on Dask and write its table, summary and picture.

    Parameters
    ----------
    sweep : str
        A bundled sweep's name (``self-stability``) or a sweep file.
    out : path
        Folder for ``<sweep>.csv``, ``<sweep>.parquet``, ``<sweep>.json``,
        ``<sweep>.png`` (and ``<sweep>/series-<n>.parquet`` with
        ``keep_series``).
    scheduler : str, optional
        Address of a Dask scheduler; None: a local cluster.
    workers : int, optional
        Workers of the local cluster (None: one per core).
    keep_series : bool
        Also write each case's time series (Parquet, in parts of 64 cases).
    ssp, dist : path, optional
        The system package, as for :func:`cosim.run.run_scenario`.
    html : bool
        Also write ``<sweep>.html`` (:mod:`cosim.sweep.page`): the map, and each case's command and
        key metrics; with ``keep_series`` each case's own page too, ``<sweep>/case-<n>.html``.
    progress : callable, optional
        Called with (cases done, cases to run).
    stop : callable, optional
        Asked after each chunk of cases and while waiting for one; a reason
        ends the sweep with the finished rows (exit 130/143/129 on the
        command line).
    resume : bool
        Continue the sweep whose table is in ``out`` (an interrupted or
        killed run of the same sweep file): its rows are kept and only the
        cases without one run; the table at the end is the one an
        uninterrupted run writes (``wall_time`` aside).  A table that is not
        this sweep's, or none, is one line (exit 2).
    set : list of str, optional
        ``COMPONENT.VARIABLE=VALUE`` values for every case (``--set``), over the sweep file's
        ``[set]``; a value the sweep varies (an axis or a tie) is refused.

    The table is written as the cases finish (each row whole, in the order
    they finish: a killed sweep leaves every finished case's row; with
    ``keep_series`` a row follows its series' part), and put in case order
    when the sweep ends; the summary, the Parquet table and the picture are
    written whole.  The results folder is held as for :func:`cosim.run.run_scenario`.
    A row or file that cannot be written (a full disk) ends the sweep with
    :class:`~cosim.errors.ResultsError` (exit 1), saying what the table
    holds and whether the summary was written.
    """
    folder = check_folder(out)
    sw = _with_set(load_sweep(sweep), set)
    last = max(sw.count() - 1, 0)
    check_names(folder, sw.name, [".csv", ".json", ".png", ".parquet", ".html", f"/series-{last}.parquet",
                                  f"/case-{last}.html"])
    if workers is not None and workers < 1:
        msg = f"--workers {workers}: must be at least 1"
        raise CosimError(msg)
    path = system_path(sw.scenario.system, ssp, dist)
    job = _Job(sweep=sw, folder=folder, ssp=path, units=_checked_units(sw, path), scheduler=scheduler,
               workers=workers, keep_series=keep_series, html=html, resume=resume, progress=progress,
               stop=stop, started=time.perf_counter())
    closing = Closing()  # the cluster closes while the results are written
    try:
        return _results(job, closing)
    finally:
        closing.wait()


def _results(job: _Job, closing: Closing) -> tuple[list[dict[str, Any]], SweepOutputs]:
    """:func:`run_sweep` from the running of its cases on (the cluster closed by ``closing``)."""
    sw, folder, keep_series = job.sweep, job.folder, job.keep_series
    n_cases = sw.count()
    table_path, series_folder = folder / f"{sw.name}.csv", folder / sw.name
    stats = SweepStats()
    if series_folder.is_symlink() or (series_folder.exists() and not series_folder.is_dir()):
        msg = (f"{series_folder}: not a folder (a link, or a file): a sweep's series and pages go into a "
               "folder of that name; remove it, or give another --out")
        raise CosimError(msg)
    case_page = _case_pages(sw, job.ssp, series_folder) if job.html and keep_series else None
    rows: list[dict[str, Any]] = []
    with hold(folder):
        removed = _earlier_files(job, series_folder)
        earlier = _resumed(sw, table_path, series_folder, keep_series) if job.resume else {}
        parts = report.SeriesParts(series_folder, job.units) if keep_series else None
        written: list[dict[str, Any]] = list(earlier.values())  # the rows in the table

        def finished(row: dict[str, Any]) -> None:  # each row at once (with its series, after their part)
            if case_page is not None and "series" in row:
                case_page(row)
            for ready in parts.add(row) if parts is not None else [row]:
                table.row(ready)
                written.append(ready)

        table = report.TableStream(sw, table_path, append=job.resume)
        failure: ResultsError | None = None
        try:
            try:
                run_cases(sw, job.ssp, scheduler=job.scheduler, workers=job.workers, keep_series=keep_series,
                          progress=job.progress, stop=job.stop, on_row=finished, skip=earlier, stats=stats,
                          closing=closing)
            finally:
                if parts is not None:  # the series of the cases finished: their part, then their rows
                    for ready in parts.flush():
                        table.row(ready)
                        written.append(ready)
        except ResultsError as err:  # a full disk: the table holds the rows written
            failure = err
        finally:
            table.close()
        rows = sorted(written, key=lambda row: row["case"])
        wall = time.perf_counter() - job.started
        statuses: dict[str, int] = {}
        for row in rows:
            statuses[row["status"]] = statuses.get(row["status"], 0) + 1
        status = "error" if failure else "interrupted" if len(rows) < n_cases else "completed"
        ran = len(rows) - len(earlier)
        facts = {
            "sweep": sw.name, "description": sw.description, "scenario": sw.scenario_ref,
            "status": status, "message": str(failure) if failure else "",
            "cases": n_cases, "finished": len(rows), "resumed": len(earlier), "statuses": statuses,
            "fell": sum(bool(r.get("fell")) for r in rows), "wall_time": wall,
            "cases_per_second": ran / wall if wall > 0 else None,
            "scheduler": job.scheduler or f"local cluster, {job.workers or os.cpu_count()} workers",
            "measured": stats.summary(),
        }
        text = json.dumps(facts, indent=2) + "\n"
        summary = folder / f"{sw.name}.json"
        if failure is not None:
            _sweep_after(failure, sw, rows, table.path, summary, text)
            raise failure
        report.write_table(sw, rows, table.path)  # in case order
        parquet = report.write_table_parquet(sw, rows, folder / f"{sw.name}.parquet", job.units)
        write_text_whole(summary, text)
        picture = report.plot_sweep(sw, rows, folder / f"{sw.name}.png", job.units)
        page = None
        if job.html:
            pages = {int(p.stem[5:]): f"{sw.name}/{p.name}" for p in series_folder.glob("case-*.html")}
            series = {case: f"{sw.name}/{part.name}"
                      for part, cases in report.SeriesParts.cases_in(series_folder).items()
                      for case in cases} if keep_series else {}
            page = write_page(sw, rows, folder / f"{sw.name}.html", facts, pages=pages, series=series)
        unmade = [f"{sw.name}{s}" for s, made in ((".png", picture), (".html", page)) if made is None]
        removed += tuple(remove_files(folder, unmade))
        facts["files"] = _files(folder, sw.name, series_folder)  # the summary again: its files with it
        write_text_whole(summary, json.dumps(facts, indent=2) + "\n")
    return rows, SweepOutputs(table=table.path, summary=summary, picture=picture,
                              series=list(parts.files) if parts is not None else [], page=page,
                              parquet=parquet, removed=removed)


def _earlier_files(job: _Job, series: Path) -> tuple[str, ...]:
    """Before the cases run: the files of an earlier run of the sweep that this one does not write, removed.

    One run's files are one set; a killed run's partial files go too.  Returns the names removed.

    Without ``--resume`` every series part and case page of an earlier run goes (its parts, cut where
    its cases finished, would add to this run's); with it, :func:`_resumed` keeps those of its rows.
    """
    name = job.sweep.name
    remove_partials(job.folder)
    removed = remove_files(job.folder, [] if job.html else [f"{name}.html"])
    if series.is_dir():
        remove_partials(series)
        stale = [] if job.resume else [p.name for p in series.glob("series-*.parquet")]
        if not (job.html and job.keep_series):
            stale += [p.name for p in series.glob("case-*.html")] + ["plotly.min.js"]
        elif not job.resume:
            stale += [p.name for p in series.glob("case-*.html")]
        removed += [f"{name}/{n}" for n in remove_files(series, stale)]
    return tuple(removed)


def _files(folder: Path, name: str, series: Path) -> list[dict[str, Any]]:
    """The sweep's files (:func:`~cosim.results.files.file_entry`), its summary aside."""
    paths = [folder / f"{name}{s}" for s in (".csv", ".parquet", ".png", ".html")]
    if series.is_dir():
        paths += sorted(p for p in series.iterdir() if p.name.startswith(("series-", "case-", "plotly")))
    return [{**file_entry(p), "name": str(p.relative_to(folder))} for p in paths if p.is_file()]


def _sweep_after(err: ResultsError, sw: Sweep, rows: list[dict[str, Any]], table: Path, summary: Path,
                 text: str) -> None:
    """After a sweep's results could not be written: the table in case order and the summary, if they fit."""
    try:
        report.write_table(sw, rows, table)
    except ResultsError:
        err.also(f"{table.name} keeps its {len(rows)} rows in the order the cases finished")
    else:
        err.also(f"{table.name} holds the {len(rows)} cases finished")
    try:
        write_text_whole(summary, text)
    except ResultsError as failed:
        err.also(str(failed))


def _checked_units(sw: Sweep, path: Path) -> dict[str, str]:
    """The system's units (``component.variable`` -> unit, from its FMUs' model descriptions, read once).

    Values set in every case (``[set]``, ``--set``) that no case could take are refused here, before
    any case runs.
    """
    with run_folder() as work:
        system = read_ssp(path, work / "system")
        models = {name: read_model(Path(fmu), name) for name, fmu in system.fmus.items()}
        if sw.fixed:
            try:
                prepare(sw.scenario, system.fmus, [Connection(*c) for c in system.connections],
                        system.parameters, stop_time=sw.stop_time, step=sw.step,
                        overrides=Case(0, dict(sw.fixed)).overrides(), without=sw.without, models=models)
            except ScenarioError as err:
                lines = [f"{sw.name}, a value for every case: {line}" for line in str(err).splitlines()
                         if line.startswith("--set ")]
                if lines:
                    raise ScenarioError("\n".join(lines)) from None
    return units_of(models)


def _resumed(sw: Sweep, table: Path, series: Path, keep_series: bool) -> dict[int, dict[str, Any]]:
    """The rows an earlier run of the sweep left in ``table`` (``--resume``), the table cut back to them.

    With ``keep_series`` a row counts only if its case's series is in a complete part (every case of
    the part has its row); parts that are not are removed, and the cases of both run again.
    """
    done = report.read_table_rows(sw, table)
    if keep_series:
        parts = report.SeriesParts.cases_in(series)
        kept: set[int] = set()
        for part, cases in parts.items():
            if cases and cases <= set(done):
                kept |= cases
            else:
                part.unlink()
        done = {i: row for i, row in done.items() if i in kept}
    report.write_table(sw, [done[i] for i in sorted(done)], table)  # only these rows, in case order
    return done


def _with_set(sw: Sweep, items: Sequence[str] | None) -> Sweep:
    """The sweep with ``--set`` values in every case (its ``fixed``); one line per value it varies."""
    values = {f"{c}.{v}": value for c, table in parse_set(items).items() for v, value in table.items()}
    varied = set(sw.axes) | set(sw.ties)
    problems = [f"--set {key}: the sweep varies it (an axis or a tie of {sw.name}); set it there"
                for key in values if key in varied]
    if problems:
        raise CosimError("\n".join(problems))
    return dataclasses.replace(sw, fixed={**sw.fixed, **values}) if values else sw


def _case_pages(sw: Sweep, ssp: Path, folder: Path) -> Callable[[dict[str, Any]], str]:
    """What writes a sweep case's own page from its row and series (``<folder>/case-<n>.html``).

    The bicycle's parameters are the system's and the scenario's, read once here, with the case's
    values over them; the pages share one ``plotly.min.js`` in ``folder``.
    """
    from plotly.offline import get_plotlyjs

    with run_folder() as work:
        system = read_ssp(ssp, work / "system")
        plan = prepare(sw.scenario, system.fmus, [Connection(*c) for c in system.connections],
                       system.parameters, stop_time=sw.stop_time, step=sw.step, without=sw.without)
        base = (ride_page.parameter_values(plan.fmus["bicycle"], plan.parameters.get("bicycle", {}))
                if "bicycle" in plan.fmus else None)
        shown = shown_units(plan.models)  # angles in deg, as the run's page
    folder.mkdir(parents=True, exist_ok=True)
    write_text_whole(folder / "plotly.min.js", get_plotlyjs())

    def write(row: dict[str, Any]) -> str:
        case = row["case"]
        values = {k.split(".", 1)[1]: v for k, v in row.items()
                  if isinstance(k, str) and k.startswith("bicycle.")}
        params = ride_page.bicycle_parameters(base | values) if base is not None else None
        result = series_result(row["series"], f"{sw.name} case {case}", row=row, step=plan.step,
                               algorithm=plan.algorithm)
        overrides = [f"{k} = {set_text(row[k])} (the case)" for k in [*sw.axes, *sw.ties] if k in row]
        header = ride_page.PageHeader(scenario=f"{sw.name}, case {case}", description=sw.description,
                                      parameter_set="the system's bindings, the scenario's and the case's "
                                      "values", overrides=overrides,
                                      options=[f"alone: {row.get('command', '')}"])
        ride_page.write_page(result, folder / f"case-{case}.html", params, header,
                             max_frames=CASE_FRAMES, plotlyjs="plotly.min.js", units=shown)
        return f"{folder.name}/case-{case}.html"

    return write
