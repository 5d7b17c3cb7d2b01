"""Run a scenario end to end: load it and its system, simulate, write results and plots."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.engine.input_file import read_input_file
from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.result import RunResult
from cosim.engine.scenario import load_scenario
from cosim.pictures import plots
from cosim.pictures.caption import Caption, caption
from cosim.pictures.painter import Painter
from cosim.pictures.roles import roles
from cosim.pictures.units import shown_units
from cosim.results import files as results
from cosim.results.formats import mat_problems, parse_formats, write_mat, write_parquet
from cosim.system.dist import system_path
from cosim.system.parameters import bicycle_parameter_names, known_sets, parse_parameters, parse_set, set_text
from cosim.system.ssp import read_ssp

from .errors import CosimError, ResultsError
from .workdir import run_folder

# the page's module is imported where a run asks for its page (start-up time: 6 ms of a run of 0.3 s;
# --html)

__all__ = ["Outputs", "run_scenario"]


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


def run_scenario(scenario: str, *, stop_time: float | None = None, step: float | None = None,
                 set: Sequence[str] | None = None, out: str | Path = "results",  # noqa: A002
                 animate: bool = False, algorithm: str | None = None, ssp: str | Path | None = None,
                 without: Sequence[str] | None = None, dist: str | Path | None = None,
                 parameters: Sequence[str] | None = None, plot: bool = True, html: bool = False,
                 format: Sequence[str] | None = None,  # noqa: A002 - the option's name
                 outputs: Sequence[str] | None = None, input_file: str | Path | None = None,
                 fmi_logging: bool = False, keep_rows: bool = True,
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
    keep_rows : bool
        Return the run's rows in its result (``result.series``).  False (the command line): the rows
        are held only while a picture, the page or a Parquet or MAT file needs them, and not at all
        for the CSV alone (streamed), so that the run's memory does not grow with its length; the
        summary is made from running values either way.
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
    formats = parse_formats(format)
    folder = results.check_folder(out)
    sc = load_scenario(scenario)
    results.check_names(folder, sc.name, list(RESULT_SUFFIXES))
    files_given = parse_parameters(parameters)
    overrides = parse_set(set)
    table = None
    if input_file is not None:
        table = read_input_file(Path(input_file))
    summary_path = folder / f"{sc.name}.json"
    with contextlib.ExitStack() as held:
        # matplotlib imported beside the run, in the process that will draw (ended however the run ends)
        if plot and painter is None:
            painter = Painter()
        if painter is not None:
            held.enter_context(contextlib.closing(painter))
        with run_folder() as work:
            system = read_ssp(system_path(sc.system, ssp, dist), work / "system")
            plan = prepare(sc, system.fmus, [Connection(*c) for c in system.connections],
                           system.parameters, stop_time=stop_time, step=step, algorithm=algorithm,
                           overrides=overrides, without=tuple(without or ()), parameter_files=files_given,
                           input_table=table)
            chosen = _chosen_outputs(plan, outputs)
            if "mat" in formats and (problems := mat_problems(chosen or _recorded(plan))):
                raise CosimError("\n".join(problems))
            ran = caption(sc, plan, system.parameters, files_given, overrides)
            page = _page_setup(sc, plan, files_given, overrides, without, ran.description) if html else None
            held.enter_context(results.hold(folder))
            results.remove_partials(folder)  # a killed run's (their writers are gone: the folder is ours)
            _one_set(folder, sc.name, _planned(sc.name, formats, plot=plot, html=html, animate=animate),
                     notes, "does not write")
            stream = (results.CsvStream(folder / f"{sc.name}.csv", columns=chosen) if "csv" in formats
                      else None)
            call_log = _fmi_log() if fmi_logging else None
            needed = keep_rows or plot or animate or html or any(f != "csv" for f in formats)
            result = None
            try:
                result = simulate(plan, progress=progress, stop=stop, sink=stream, work_dir=work,
                                  fmi_log=call_log, keep_rows=needed)
                if stream is not None:
                    stream.close()  # the last rows written (a failure raises here)
            except CosimError as err:
                if stream is not None:
                    with contextlib.suppress(CosimError):
                        stream.close()
                if err.result is None and result is not None:  # the CSV's last rows failed
                    result.status, result.message = "error", str(err)
                    err.result = result
                partial = err.result
                if partial is not None:
                    _tell_warnings(partial, notes)
                kept = [stream.path] if stream is not None and stream.path.exists() else []
                if partial is not None and partial.n_rows:
                    kept += _other_formats(err, partial, folder, formats, chosen)
                    if _summary_after(err, partial, summary_path, ran, kept):
                        kept.append(summary_path)
                removed = results.remove_files(folder, [n for n in _names(sc.name)
                                                        if folder / n not in kept])
                if removed:
                    err.also(f"{', '.join(removed)}: an earlier run's, removed (this run did not write them)")
                raise
        _tell_warnings(result, notes)
        written = [stream.path] if stream is not None else []
        written += _other_formats(None, result, folder, formats, chosen)
        entries = [stream.entry()] if stream is not None else []
        entries += [results.file_entry(path) for path in written[len(entries):]]
        summary = results.write_summary(result, summary_path, ran.description, ran=ran.as_dict(),
                                        files=entries)
        looks = {"title": ran, "roles": roles(result.columns, plan.connections),
                 "units": shown_units(plan.models)}
        pictures = _pictures(result, folder, sc, plot=plot, animate=animate, page=page, stop=stop,
                             painter=painter, looks=looks, notes=notes)
        drawn = [path for path in pictures.values() if path is not None and path.is_file()]
        if drawn:  # the summary again, with the pictures
            summary = results.write_summary(result, summary_path, ran.description, ran=ran.as_dict(),
                                            files=entries + [results.file_entry(path) for path in drawn])
        _one_set(folder, sc.name, [p.name for p in (*written, summary, *drawn)], notes, "did not write")
    if not keep_rows:
        result.drop_rows()
    return result, Outputs(csv=stream.path if stream is not None else None, summary=summary,
                           files=tuple(written), **pictures)


# the files a run writes, each named after its scenario (the first five: written by every run that asks)
RESULT_SUFFIXES = (".csv", ".json", "_time.png", "_path.png", ".gif", ".html", ".parquet", ".mat")


def _names(name: str) -> list[str]:
    """Every file a run of the scenario ``name`` may write."""
    return [name + suffix for suffix in RESULT_SUFFIXES]


def _planned(name: str, formats: Sequence[str], *, plot: bool, html: bool, animate: bool) -> list[str]:
    """The files this run means to write (the JSON always)."""
    wanted = {".json"} | {f".{f}" for f in formats}
    wanted |= {"_time.png", "_path.png"} if plot else set()
    wanted |= ({".html"} if html else set()) | ({".gif"} if animate else set())
    return [name + suffix for suffix in RESULT_SUFFIXES if suffix in wanted]


def _one_set(folder: Path, name: str, kept: Sequence[str], notes: Callable[[str], None] | None,
             tense: str) -> None:
    """One run's files are one set: the files of an earlier run named after ``name`` not in ``kept``, removed.

    Said in one line to ``notes`` (``tense``: "does not write" before the run, "did not write" after it).
    """
    removed = results.remove_files(folder, [n for n in _names(name) if n not in kept])
    if removed and notes is not None:
        notes(f"{name}: removed {', '.join(removed)} from {folder}: an earlier run's (this run {tense} them)")


def _recorded(plan: Any) -> list[str]:
    """The columns a run of ``plan`` records: every component's outputs, then the inputs it sets."""
    recorded = [f"{c}.{v.name}" for c, model in plan.models.items() for v in model.modelVariables
                if v.causality == "output"]
    return recorded + [f"{d.component}.{d.variable}" for d in plan.disturbances]


def _chosen_outputs(plan: Any, outputs: Sequence[str] | None) -> list[str] | None:
    """The columns ``--outputs`` names, checked against what the run records (one line per name if not)."""
    if not outputs:
        return None
    names = [n.strip() for item in outputs for n in item.split(",") if n.strip()]
    recorded = _recorded(plan)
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
    writers = {"parquet": write_parquet, "mat": write_mat}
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
    def log(line: str) -> None:
        with contextlib.suppress(OSError, ValueError):  # stderr gone: the run goes on
            sys.stderr.write(line + "\n")

    return log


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


def _summary_after(err: CosimError, partial: RunResult, path: Path, ran: Caption, kept: list[Path]) -> bool:
    """The summary of a failed run's results so far (listing ``kept``); what became of it added to ``err``.

    True if it was written.
    """
    try:
        results.write_summary(partial, path, ran.description, ran=ran.as_dict(),
                              files=[results.file_entry(p) for p in kept])
    except (ResultsError, OSError) as failed:
        err.also(str(failed))
        return False
    if isinstance(err, ResultsError):
        err.also(f"the summary of the rows written is in {path}")
    return True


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
                    drawn[key] = plots.PICTURES[key](result, path, **options)
        if page is not None and not (stop is not None and stop()):
            from cosim.pictures import ride_page

            drawn["page"] = ride_page.write_page(result, folder / f"{name}.html", page[0], page[1],
                                                 units=looks.get("units"))
        if animate and not (stop is not None and stop()):
            if notes is not None:
                notes(f"drawing the animation ({plots.frame_count(result)} frames) ...")
            drawn["animation"] = plots.animate(result, folder / f"{name}.gif", stop=stop,
                                               roles=looks.get("roles"), title=looks.get("title", ""))
    except plots.Stopped:
        pass
    return drawn


def _page_setup(sc: Any, plan: Any, files_given: list[tuple[str, dict[str, dict[str, Any]]]],
                overrides: dict[str, dict[str, Any]], without: Sequence[str] | None,
                description: str) -> tuple[Any, Any]:
    """The run page's bicycle (its parameters as the run sets them; None without a bicycle) and header.

    ``description``: the scenario's, with the values the run used (:func:`cosim.pictures.caption.caption`).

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
    listed = [f"{component}.{name} = {set_text(value)} (scenario {sc.where})"
              for component, table in sc.parameters.items() for name, value in table.items()]
    listed += [f"--parameters {name} ({', '.join(sorted(table))})" for name, table in files_given]
    listed += [f"{component}.{name} = {set_text(value)} (--set)"
               for component, table in overrides.items() for name, value in table.items()]
    options = [f"from t = {plan.start_time:g} to {plan.stop_time:g} s"]
    options += [f"without {name}" for name in sorted(set(sc.without) | set(without or ()))]
    header = ride_page.PageHeader(scenario=sc.name, description=description, parameter_set=label,
                                  overrides=listed, options=options)
    return params, header


def _parameter_set_label(values: dict[str, Any], files: list[str]) -> str:
    """How the page names the bicycle's parameters: the files given, and the known set they equal, if any."""
    names = bicycle_parameter_names()
    same = [label for label, table in known_sets()
            if all(n in table and float(table[n]) == float(values[n]) for n in names)]
    given = f"--parameters {', '.join(files)}" if files else "the system's bindings"
    return f"{given}: {' = '.join(same) if same else 'none of the known sets'}"
