"""Run a scenario end to end: load it and its system, simulate, write results and plots."""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.engine.columns import units_of
from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.result import RunResult
from cosim.engine.scenario import load_scenario
from cosim.pictures import plots
from cosim.pictures.caption import Caption, caption
from cosim.pictures.roles import roles
from cosim.results import files as results

from .errors import CosimError, ResultsError
from .workdir import run_folder

__all__ = ["BUNDLED_PARAMETERS", "Outputs", "SweepOutputs", "bundled_parameter_sets", "parse_parameters",
           "parse_set", "run_scenario", "run_sweep"]

BUNDLED_PARAMETERS = Path(__file__).parent / "parameters"  # the measured bicycles as .ssv files


@dataclass(frozen=True)
class Outputs:
    """Files a run wrote."""

    csv: Path | None  # None: --format without csv
    summary: Path
    time_histories: Path | None
    top_view: Path | None
    animation: Path | None
    page: Path | None = None  # the run's page (--html)
    files: tuple[Path, ...] = ()  # the time histories in every --format asked for (the CSV first)


def _value(text: str) -> Any:
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    if not math.isfinite(value):
        msg = f"--set value {text!r} is not finite"
        raise CosimError(msg)
    return value


def parse_set(items: Sequence[str] | None) -> dict[str, dict[str, Any]]:
    """``["rider.maneuver=1", ...]`` -> ``{"rider": {"maneuver": 1}}``."""
    out: dict[str, dict[str, Any]] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        component, dot, variable = name.strip().partition(".")
        if not sep or not dot or not component or not variable or not value.strip():
            msg = f"--set {item!r}: expected COMPONENT.PARAMETER=VALUE, e.g. bicycle.speed_start=3"
            raise CosimError(msg)
        out.setdefault(component, {})[variable] = _value(value)
    return out


def bundled_parameter_sets() -> list[str]:
    """Names of the bundled parameter files (``cosim/parameters/<name>.ssv``)."""
    return sorted(p.stem for p in BUNDLED_PARAMETERS.glob("*.ssv"))


def parse_parameters(items: Sequence[str] | None) -> list[tuple[str, dict[str, dict[str, Any]]]]:
    """``["browser", "bicycle=my.ssv"]`` -> ``[(label, {component: {name: value}}), ...]``.

    Each item is ``[COMPONENT=]FILE``: an ``.ssv`` file, or the name of a
    bundled one (``browser``).  Without a component the file goes to every
    component that declares all its parameters (a bicycle set: the bicycle and
    the rider's model of it).
    """
    from cosim.system.ssp import read_ssv

    out = []
    for item in items or ():
        component, sep, source = item.partition("=")
        if not sep:
            component, source = "*", item
        component, source = component.strip(), source.strip()
        if not component or not source:
            msg = (f"--parameters {item!r}: expected [COMPONENT=]FILE, e.g. browser or "
                   "bicycle=browser.ssv")
            raise CosimError(msg)
        path = Path(source)
        if not path.is_file():
            bundled = BUNDLED_PARAMETERS / f"{path.stem.lower()}.ssv"
            if path.parent != Path() or not bundled.is_file():
                msg = (f"--parameters {item!r}: no file {source!r}, and no bundled set of that name "
                       f"(bundled: {', '.join(bundled_parameter_sets())})")
                raise CosimError(msg)
            path = bundled
        out.append((str(source), {component: read_ssv(path)}))
    return out


def _system_path(name: str, ssp: str | Path | None, dist: str | Path | None) -> Path:
    """The system package: ``ssp`` if given, else ``name`` as :func:`cosim.system.dist.find_system` finds."""
    from cosim.system.dist import find_system

    path = Path(ssp) if ssp else find_system(dist, name)
    if not path.is_file():
        msg = f"system {path} not found"
        raise CosimError(msg)
    return path


def _system(name: str, ssp: str | Path | None, dist: str | Path | None, unzip_dir: Path | None = None) -> Any:
    from cosim.system.ssp import read_ssp

    return read_ssp(_system_path(name, ssp, dist), unzip_dir)


def run_scenario(scenario: str, *, stop_time: float | None = None, step: float | None = None,
                 set: Sequence[str] | None = None, out: str | Path = "results",  # noqa: A002
                 animate: bool = False, algorithm: str | None = None, ssp: str | Path | None = None,
                 without: Sequence[str] | None = None, dist: str | Path | None = None,
                 parameters: Sequence[str] | None = None, plot: bool = True, html: bool = False,
                 format: Sequence[str] | None = None,  # noqa: A002 - the option's name
                 outputs: Sequence[str] | None = None, input_file: str | Path | None = None,
                 fmi_logging: bool = False,
                 progress: Callable[[float], None] | None = None,
                 stop: Callable[[], str | None] | None = None, painter: Any = None,
                 notes: Callable[[str], None] | None = None,
                 ) -> tuple[RunResult, Outputs]:
    """Run one scenario and write its results.

    Parameters
    ----------
    scenario : str
        A bundled scenario's name (``python -m cosim list``) or a TOML file.
    stop_time, step : float, optional
        Override the scenario's stop time and communication step [s].
    set : list of str, optional
        Parameter overrides ``COMPONENT.PARAMETER=VALUE``.
    out : path
        Folder for the results (``<scenario>.csv``, ``<scenario>.json``, PNGs).
    animate : bool
        Also write an animated GIF.
    algorithm : str, optional
        ``gauss-seidel`` or ``jacobi`` (None: the scenario's).
    ssp : path, optional
        The system package (None: the scenario's ``system``, looked for as
        :func:`cosim.system.dist.find_system` says).
    without : list of str, optional
        Components to leave out (e.g. ``["rider"]``).
    dist : path, optional
        The folder of the built FMUs, which must then hold the system (None:
        ``./dist``, else the per-user cache, built into where it is empty).
    parameters : list of str, optional
        Parameter files ``[COMPONENT=]FILE`` (``.ssv``; a bundled set by its
        name, e.g. ``browser``), applied after the scenario's values and
        before ``set``.
    plot : bool
        Write the PNG plots.
    html : bool
        Also write the run's page, ``<scenario>.html`` (:mod:`cosim.pictures.ride_page`): the bicycle in
        3D with a time slider, its path and its time histories; one self-contained file.
    format : list of str, optional
        The time histories' files, ``csv``, ``parquet``, ``mat`` (items may be comma-separated;
        default ``csv``): ``<scenario>.<format>`` (:mod:`cosim.results.formats`).  The CSV is written as
        the run goes; the others whole at its end (after a failure, of the rows so far).
    outputs : list of str, optional
        The columns those files hold (``component.variable``, items may be comma-separated; default:
        every recorded column: each component's outputs and the inputs the scenario or
        ``input_file`` sets).  The plots and the summary see every column.
    input_file : path, optional
        A CSV of input values (:mod:`cosim.engine.input_file`): ``time`` first, then columns named
        ``component.variable`` of Real inputs no connection drives; linear between its rows, as
        FMPy's ``--input-file``.
    fmi_logging : bool
        Write every FMI call and every message the FMUs log (all their categories) to stderr, as
        FMPy's ``--fmi-logging``; the run then steps in Python.
    progress : callable, optional
        Called with the fraction done after each step.
    stop : callable, optional
        Asked at every communication point (and between the FMI calls that
        instantiate and initialize the FMUs); a reason (e.g. ``"SIGINT"``)
        ends the run there, status ``interrupted``, with its results so far.
        Asked again before each picture and after each frame of the GIF: a
        reason there stops the drawing, and the picture in progress is not
        written (the command line's ``stop`` answers each signal once, so a
        run interrupted while stepping still draws what ran, and a further
        signal stops that).
    notes : callable, optional
        Called with each line worth telling while the run goes: each warning
        the FMUs logged (``warning: bicycle: ...``, once each; the summary
        keeps them too) and that the animation is being drawn (the command
        line prints them on stderr, unless ``--quiet``).

    Returns
    -------
    RunResult, Outputs
        What happened, and the files written (a picture not drawn: None).
        The results folder is checked first, and held while the run writes
        into it (:func:`cosim.results.files.hold`: another run into the same
        folder is refused); the CSV is written as the run goes (each row
        whole, :class:`cosim.results.files.CsvStream`); the JSON and the pictures
        are each written whole or not at all; the FMUs and the system
        package are extracted into one run folder (:mod:`cosim.workdir`),
        removed however the run ends.  When an FMI call fails, or a row
        cannot be written (a full disk), the summary of the results so far
        is written first, if it can be, then the error is raised, saying
        whether the summary was written.
    """
    from cosim.results.formats import parse_formats

    formats = parse_formats(format)
    folder = results.check_folder(out)
    sc = load_scenario(scenario)
    _check_names(folder, sc.name, [".csv", ".json", "_time.png", "_path.png", ".gif", ".html", ".parquet",
                                   ".mat"])
    files_given = parse_parameters(parameters)
    overrides = parse_set(set)
    table = None
    if input_file is not None:
        from cosim.engine.input_file import read_input_file

        table = read_input_file(Path(input_file))
    summary_path = folder / f"{sc.name}.json"
    with contextlib.ExitStack() as held:
        # matplotlib imported beside the run, in the process that will draw (ended however the run ends)
        if plot and painter is None:
            from cosim.pictures.painter import Painter

            painter = Painter()
        if painter is not None:
            held.enter_context(contextlib.closing(painter))
        with run_folder() as work:
            system = _system(sc.system, ssp, dist, work / "system")
            plan = prepare(sc, system.fmus, [Connection(*c) for c in system.connections],
                           system.parameters, stop_time=stop_time, step=step, algorithm=algorithm,
                           overrides=overrides, without=tuple(without or ()), parameter_files=files_given,
                           input_table=table)
            chosen = _chosen_outputs(plan, outputs)
            page = _page_setup(sc, plan, files_given, overrides, without) if html else None
            ran = caption(sc, plan, system.parameters, files_given, overrides)
            held.enter_context(results.hold(folder))
            stream = (results.CsvStream(folder / f"{sc.name}.csv", columns=chosen) if "csv" in formats
                      else None)
            call_log = _fmi_log() if fmi_logging else None
            try:
                result = simulate(plan, progress=progress, stop=stop, sink=stream, work_dir=work,
                                  fmi_log=call_log)
            except CosimError as err:
                partial = getattr(err, "result", None)
                if partial is not None:
                    _tell_warnings(partial, notes)
                if partial is not None and partial.n_rows:
                    _summary_after(err, partial, summary_path, sc.description, ran)
                    _other_formats(err, partial, folder, formats, chosen)
                raise
            finally:
                if stream is not None:
                    stream.close()
        _tell_warnings(result, notes)
        summary = results.write_summary(result, summary_path, sc.description, ran=ran.as_dict())
        written = [stream.path] if stream is not None else []
        written += _other_formats(None, result, folder, formats, chosen)
        looks = {"title": ran, "roles": roles(result.columns, plan.connections),
                 "units": units_of(plan.models)}
        pictures = _pictures(result, folder, sc, plot=plot, animate=animate, page=page, stop=stop,
                             painter=painter, looks=looks, notes=notes)
    return result, Outputs(csv=stream.path if stream is not None else None, summary=summary,
                           files=tuple(written), **pictures)


def _chosen_outputs(plan: Any, outputs: Sequence[str] | None) -> list[str] | None:
    """The columns ``--outputs`` names, checked against what the run records (one line per name if not)."""
    if not outputs:
        return None
    names = [n.strip() for item in outputs for n in item.split(",") if n.strip()]
    recorded = [f"{c}.{v.name}" for c, model in plan.models.items() for v in model.modelVariables
                if v.causality == "output"]
    recorded += [f"{d.component}.{d.variable}" for d in plan.disturbances]
    unknown = [n for n in names if n not in recorded]
    if unknown or not names:
        listed = ", ".join(recorded)
        msg = "\n".join(f"--outputs {n!r}: not a recorded variable (recorded: {listed})" for n in unknown) \
            or "--outputs: no variable named"
        raise CosimError(msg)
    return list(dict.fromkeys(names))


def _other_formats(err: CosimError | None, result: RunResult, folder: Path, formats: Sequence[str],
                   chosen: list[str] | None) -> list[Path]:
    """The time histories as Parquet and MAT where asked for; after a failure ``err`` says what is written."""
    from cosim.results import formats as fmt

    writers = {"parquet": fmt.write_parquet, "mat": fmt.write_mat}
    written = []
    for name in formats:
        if name in writers and result.n_rows:
            try:
                written.append(writers[name](result, folder / f"{result.name}.{name}", chosen))
            except CosimError as failed:
                if err is None:
                    raise
                err.also(str(failed))
            else:
                if err is not None:
                    err.also(f"the rows so far are in {written[-1]}")
    return written


def _fmi_log() -> Callable[[str], None]:
    """Where ``--fmi-logging`` writes: one line on stderr per FMI call and per message of an FMU."""
    import sys

    def log(line: str) -> None:
        with contextlib.suppress(OSError, ValueError):  # stderr gone: the run goes on
            sys.stderr.write(line + "\n")

    return log


def _check_names(folder: Path, name: str, suffixes: list[str]) -> None:
    """Refuse a name whose results' file names the folder cannot hold, before anything runs."""
    problem = results.file_name_problem(folder, [name + suffix for suffix in suffixes])
    if problem:
        msg = f"{name[:40]}...: the name makes results' file names too long ({problem}); rename the file"
        raise CosimError(msg)


def _tell_warnings(result: RunResult, notes: Callable[[str], None] | None) -> None:
    """Each warning the run's FMUs logged, once, as one line ``warning: component: text`` to ``notes``.

    A text more than one component logged (a measured set given to the bicycle and to the rider's
    model of it) is one line naming them all: ``warning: bicycle, rider: text``.
    """
    if notes is None:
        return
    said: dict[str, list[str]] = {}
    for component, status, text in result.log:
        if status == "warning":
            who = said.setdefault(" ".join(text.split()), [])
            if component not in who:
                who.append(component)
    for text, components in said.items():
        notes(f"warning: {', '.join(components)}: {text}")


def _summary_after(err: CosimError, partial: RunResult, path: Path, description: str,
                   ran: Caption | None = None) -> None:
    """The summary of a failed run's results so far, and what became of it added to ``err``'s line."""
    try:
        results.write_summary(partial, path, description, ran=ran.as_dict() if ran is not None else None)
    except ResultsError as failed:
        err.also(str(failed))
    else:
        if isinstance(err, ResultsError):
            err.also(f"the summary of the rows written is in {path}")


def _pictures(result: RunResult, folder: Path, sc: Any, *, plot: bool, animate: bool,
              page: tuple[Any, Any] | None, stop: Callable[[], str | None] | None,
              painter: Any = None, looks: dict[str, Any] | None = None,
              notes: Callable[[str], None] | None = None) -> dict[str, Path | None]:
    """The pictures of a run that recorded something, each whole; those not drawn (a stop, no rows) None.

    The two PNGs are drawn by ``painter`` (:class:`cosim.pictures.plots.Painter`) where there is one, side by
    side; then the page (``page``: the bicycle's parameters and the page's header, :func:`_page_setup`,
    or None for no page) and the GIF here, after them.  ``looks``: the PNGs' keywords (``title``: the
    :class:`~cosim.pictures.caption.Caption`, ``roles``, ``units``; None: the scenario's description).
    """
    name = sc.name
    looks = looks or {"title": sc.description}
    drawn: dict[str, Path | None] = dict.fromkeys(("time_histories", "top_view", "animation", "page"))
    if not result.rows or (stop is not None and stop()):
        return drawn
    try:
        if plot:
            jobs = [("time_histories", folder / f"{name}_time.png", looks),
                    ("top_view", folder / f"{name}_path.png", looks)]
            if painter is not None:
                drawn.update(painter.draw(result, jobs, stop))
            else:
                for key, path, options in jobs:
                    if stop is not None and stop():
                        return drawn
                    drawn[key] = plots.plot_time_histories(result, path, **options) \
                        if key == "time_histories" else plots.plot_path(result, path, **options)
        if page is not None and not (stop is not None and stop()):
            from cosim.pictures import ride_page

            drawn["page"] = ride_page.write_page(result, folder / f"{name}.html", page[0], page[1])
        if animate and not (stop is not None and stop()):
            if notes is not None:
                notes(f"drawing the animation ({plots.frame_count(result)} frames) ...")
            drawn["animation"] = plots.animate(result, folder / f"{name}.gif", stop=stop,
                                               roles=looks.get("roles"), title=looks.get("title", ""))
    except plots.Stopped:
        pass
    return drawn


def _shown_value(value: Any) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else repr(value) if isinstance(
        value, float) else str(value)


def _page_setup(sc: Any, plan: Any, files_given: list[tuple[str, dict[str, dict[str, Any]]]],
                overrides: dict[str, dict[str, Any]], without: Sequence[str] | None) -> tuple[Any, Any]:
    """The run page's bicycle (its parameters as the run sets them; None without a bicycle) and header.

    Read while the run's FMUs are extracted (the FMU's own start values are the parameters no binding
    or override sets).
    """
    from cosim.pictures import ride_page

    params, label = None, "no bicycle in this run"
    if "bicycle" in plan.fmus:
        values = ride_page.parameter_values(plan.fmus["bicycle"], plan.parameters.get("bicycle", {}))
        try:
            params = ride_page.bicycle_parameters(values)
        except (KeyError, TypeError, ValueError) as err:
            label = f"the bicycle's parameters cannot be read ({err}): the bicycle is not drawn"
        else:
            label = _parameter_set_label(values, [name for name, _ in files_given])
    listed = [f"{component}.{name} = {_shown_value(value)} (scenario {sc.where})"
              for component, table in sc.parameters.items() for name, value in table.items()]
    listed += [f"--parameters {name} ({', '.join(sorted(table))})" for name, table in files_given]
    listed += [f"{component}.{name} = {_shown_value(value)} (--set)"
               for component, table in overrides.items() for name, value in table.items()]
    options = [f"from t = {plan.start_time:g} to {plan.stop_time:g} s"]
    options += [f"without {name}" for name in sorted(set(sc.without) | set(without or ()))]
    header = ride_page.PageHeader(scenario=sc.name, description=sc.description, parameter_set=label,
                                  overrides=listed, options=options)
    return params, header


def _parameter_set_label(values: dict[str, Any], files: list[str]) -> str:
    """How the page names the bicycle's parameters: the files given, and the known set they equal, if any."""
    from bicycle import BenchmarkParameters

    from cosim.pictures.ride_page import bicycle_parameter_names
    from cosim.system.ssp import read_ssv

    names = bicycle_parameter_names()
    known = [("the benchmark bicycle of Meijaard et al. (2007), Table 1",
              dict(zip(names, BenchmarkParameters.benchmark().as_tuple())))]
    known += [(f"the bundled set {name} (Moore 2012)", read_ssv(BUNDLED_PARAMETERS / f"{name}.ssv"))
              for name in bundled_parameter_sets()]
    same = [label for label, table in known
            if all(n in table and float(table[n]) == float(values[n]) for n in names)]
    given = f"--parameters {', '.join(files)}" if files else "the system's bindings"
    return f"{given}: {' = '.join(same) if same else 'none of the known sets'}"


def _sweep_after(err: ResultsError, sw: Any, rows: list[dict[str, Any]], table: Path, summary: Path,
                 text: str) -> None:
    """After a sweep's results could not be written: the table in case order and the summary, if they fit."""
    from cosim.sweep import report as sweep_report

    try:
        sweep_report.write_table(sw, rows, table)
    except ResultsError:
        err.also(f"{table.name} keeps its {len(rows)} rows in the order the cases finished")
    else:
        err.also(f"{table.name} holds the {len(rows)} cases finished")
    try:
        results.write_text_whole(summary, text)
    except ResultsError as failed:
        err.also(str(failed))


@dataclass(frozen=True)
class SweepOutputs:
    """Files a sweep wrote."""

    table: Path
    summary: Path
    picture: Path | None
    series: list[Path]
    page: Path | None = None  # the sweep's page (--html)
    parquet: Path | None = None


def _checked_units(sw: Any, path: Path) -> dict[str, str]:
    """The system's units (``component.variable`` -> unit, from its FMUs' model descriptions, read once).

    Values set in every case (``[set]``, ``--set``) that no case could take are refused here, before
    any case runs.
    """
    from cosim.fmi.fmu import read_model
    from cosim.sweep.file import Case

    from .errors import ScenarioError

    with run_folder() as work:
        system = _system("", path, None, work / "system")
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


def _resumed(sw: Any, table: Path, series: Path, keep_series: bool) -> dict[int, dict[str, Any]]:
    """The rows an earlier run of the sweep left in ``table`` (``--resume``), the table cut back to them.

    With ``keep_series`` a row counts only if its case's series is in a complete part (every case of
    the part has its row); parts that are not are removed, and the cases of both run again.
    """
    from cosim.sweep import report as sweep_report

    done = sweep_report.read_table_rows(sw, table)
    if keep_series:
        parts = sweep_report.SeriesParts.cases_in(series)
        kept: set[int] = set()
        for part, cases in parts.items():
            if cases and cases <= set(done):
                kept |= cases
            else:
                part.unlink()
        done = {i: row for i, row in done.items() if i in kept}
    sweep_report.write_table(sw, [done[i] for i in sorted(done)], table)  # only these rows, in case order
    return done


def _with_set(sw: Any, items: Sequence[str] | None) -> Any:
    """The sweep with ``--set`` values in every case (its ``fixed``); one line per value it varies."""
    import dataclasses

    values = {f"{c}.{v}": value for c, table in parse_set(items).items() for v, value in table.items()}
    varied = set(sw.axes) | set(sw.ties)
    problems = [f"--set {key}: the sweep varies it (an axis or a tie of {sw.name}); set it there"
                for key in values if key in varied]
    if problems:
        raise CosimError("\n".join(problems))
    return dataclasses.replace(sw, fixed={**sw.fixed, **values}) if values else sw


def run_sweep(sweep: str, *, out: str | Path = "results", scheduler: str | None = None,
              workers: int | None = None, keep_series: bool = False, ssp: str | Path | None = None,
              dist: str | Path | None = None, html: bool = False,
              progress: Callable[[int, int], None] | None = None,
              stop: Callable[[], str | None] | None = None, resume: bool = False,
              set: Sequence[str] | None = None,  # noqa: A002 - the option's name
              ) -> tuple[list[dict[str, Any]], SweepOutputs]:
    """Run a sweep (:mod:`cosim.sweep`) on Dask and write its table, summary and picture.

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
        The system package, as for :func:`run_scenario`.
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
    written whole.  The results folder is held as for :func:`run_scenario`.
    A row or file that cannot be written (a full disk) ends the sweep with
    :class:`~cosim.errors.ResultsError` (exit 1), saying what the table
    holds and whether the summary was written.
    """
    import time

    from cosim.sweep.file import load_sweep

    folder = results.check_folder(out)
    sw = _with_set(load_sweep(sweep), set)
    last = max(sw.count() - 1, 0)
    _check_names(folder, sw.name, [".csv", ".json", ".png", ".parquet", ".html", f"/series-{last}.parquet",
                                   f"/case-{last}.html"])
    if workers is not None and workers < 1:
        msg = f"--workers {workers}: must be at least 1"
        raise CosimError(msg)
    path = _system_path(sw.scenario.system, ssp, dist)
    units = _checked_units(sw, path)
    started = time.perf_counter()
    closing: list[Any] = []  # the thread closing the cluster while the results are written
    try:
        return _sweep_results(sw, folder, path, units, scheduler, workers, keep_series, progress, stop,
                              resume, html, started, closing)
    finally:
        for thread in closing:
            thread.join()


def _sweep_results(sw: Any, folder: Path, path: Path, units: dict[str, str], scheduler: str | None,
                   workers: int | None, keep_series: bool, progress: Callable[[int, int], None] | None,
                   stop: Callable[[], str | None] | None, resume: bool, html: bool, started: float,
                   closing: list[Any]) -> tuple[list[dict[str, Any]], SweepOutputs]:
    """:func:`run_sweep` from the running of its cases on (the cluster closed by a thread in ``closing``)."""
    import json
    import time

    from cosim.sweep import report as sweep_report
    from cosim.sweep.cluster import SweepStats, run_cases

    n_cases = sw.count()
    table_path, series_folder = folder / f"{sw.name}.csv", folder / sw.name
    stats = SweepStats()
    case_page = _case_pages(sw, path, series_folder) if html and keep_series else None
    rows: list[dict[str, Any]] = []
    with results.hold(folder):
        earlier = _resumed(sw, table_path, series_folder, keep_series) if resume else {}
        parts = sweep_report.SeriesParts(series_folder, units) if keep_series else None
        written: list[dict[str, Any]] = list(earlier.values())  # the rows in the table

        def finished(row: dict[str, Any]) -> None:  # each row at once (with its series, after their part)
            if case_page is not None and "series" in row:
                case_page(row)
            for ready in parts.add(row) if parts is not None else [row]:
                table.row(ready)
                written.append(ready)

        table = sweep_report.TableStream(sw, table_path, append=resume)
        failure: ResultsError | None = None
        try:
            try:
                run_cases(sw, path, scheduler=scheduler, workers=workers, keep_series=keep_series,
                          progress=progress, stop=stop, on_row=finished, skip=earlier, stats=stats,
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
        wall = time.perf_counter() - started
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
            "scheduler": scheduler or f"local cluster, {workers or os.cpu_count()} workers",
            "measured": stats.summary(),
        }
        text = json.dumps(facts, indent=2) + "\n"
        summary = folder / f"{sw.name}.json"
        if failure is not None:
            _sweep_after(failure, sw, rows, table.path, summary, text)
            raise failure
        sweep_report.write_table(sw, rows, table.path)  # in case order
        parquet = sweep_report.write_table_parquet(sw, rows, folder / f"{sw.name}.parquet", units)
        results.write_text_whole(summary, text)
        picture = sweep_report.plot_sweep(sw, rows, folder / f"{sw.name}.png", units)
        page = None
        if html:
            from cosim.sweep import page as sweep_page

            pages = {int(p.stem[5:]): f"{sw.name}/{p.name}" for p in series_folder.glob("case-*.html")}
            series = {case: f"{sw.name}/{part.name}"
                      for part, cases in sweep_report.SeriesParts.cases_in(series_folder).items()
                      for case in cases} if keep_series else {}
            page = sweep_page.write_page(sw, rows, folder / f"{sw.name}.html", facts, pages=pages,
                                         series=series)
    return rows, SweepOutputs(table=table.path, summary=summary, picture=picture,
                              series=list(parts.files) if parts is not None else [], page=page,
                              parquet=parquet)


def _case_pages(sw: Any, ssp: Path, folder: Path) -> Callable[[dict[str, Any]], str]:
    """What writes a sweep case's own page from its row and series (``<folder>/case-<n>.html``).

    The bicycle's parameters are the system's and the scenario's, read once here, with the case's
    values over them; the pages share one ``plotly.min.js`` in ``folder``.
    """
    from plotly.offline import get_plotlyjs

    from cosim.pictures import ride_page
    from cosim.sweep import page as sweep_page
    from cosim.system.ssp import read_ssp

    with run_folder() as work:
        system = read_ssp(ssp, work / "system")
        plan = prepare(sw.scenario, system.fmus, [Connection(*c) for c in system.connections],
                       system.parameters, stop_time=sw.stop_time, step=sw.step, without=sw.without)
        base = (ride_page.parameter_values(plan.fmus["bicycle"], plan.parameters.get("bicycle", {}))
                if "bicycle" in plan.fmus else None)
    folder.mkdir(parents=True, exist_ok=True)
    results.write_text_whole(folder / "plotly.min.js", get_plotlyjs())

    def write(row: dict[str, Any]) -> str:
        case = row["case"]
        values = {k.split(".", 1)[1]: v for k, v in row.items()
                  if isinstance(k, str) and k.startswith("bicycle.")}
        params = ride_page.bicycle_parameters(base | values) if base is not None else None
        result = sweep_page.series_result(row, row["series"], f"{sw.name} case {case}", plan.step,
                                          plan.algorithm)
        overrides = [f"{k} = {_shown_value(row[k])} (the case)" for k in [*sw.axes, *sw.ties] if k in row]
        header = ride_page.PageHeader(scenario=f"{sw.name}, case {case}", description=sw.description,
                                      parameter_set="the system's bindings, the scenario's and the case's "
                                      "values", overrides=overrides,
                                      options=[f"alone: {row.get('command', '')}"])
        ride_page.write_page(result, folder / f"case-{case}.html", params, header,
                             max_frames=sweep_page.CASE_FRAMES, plotlyjs="plotly.min.js")
        return f"{folder.name}/case-{case}.html"

    return write
