"""Command line: ``python -m cosim run SCENARIO``, ``sweep SWEEP``, ``list`` and ``build``.

The parser only maps options onto :func:`cosim.run.run_scenario` (its ``dest``
names are that function's keywords).  Problems are reported in one line per
problem on stderr with a non-zero exit status, never as a traceback: every
failure reaches one printer (:func:`main`), which turns a
:class:`~cosim.errors.CosimError` into its lines and status, a failure to
write the standard output (a full disk, ``> /dev/full``) into one line and
status 1 (a closed pipe ends quietly), any other ``OSError`` (a file or name
the system refuses, e.g. one too long to look up) into one line naming the
file and status 2, and anything unexpected into one line naming it and
status 1.

SIGINT, SIGTERM and SIGHUP are requests to stop (:class:`_Interrupts`): the
run ends at its next check point with the results so far, and the exit
status is 130, 143 or 129 (128 + the signal's number).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Self

from bicycle_fmi.builder import command as builder_command

from cosim.engine.scenario import list_scenarios, load_scenario
from cosim.pictures.painter import Painter
from cosim.system.dist import build_dist, version
from cosim.system.parameters import bundled_parameter_sets

from .errors import CosimError, shown

# the run (the master, fmpy, numpy) and the sweep (Dask) are imported when a command needs them (start-up
# time): `run` first starts the process that draws its pictures, so that it imports matplotlib while this
# one loads and steps; `list` and --help need neither
# the command's help is plain text (the module's docstring is reST)
DESCRIPTION = textwrap.fill("Co-simulate the bicycle and rider FMUs (FMI 2.0) on fmpy: run a scenario, sweep "
                            "many cases on Dask, list the bundled scenarios and sweeps, build the FMUs.", 100)

__all__ = ["main"]


def _progress(stream=sys.stderr) -> Callable[[float], None]:  # noqa: ANN001
    """A progress bar for runs that take more than a second.

    On a terminal it redraws at most every 0.2 s; otherwise (a log file, CI)
    it prints one line when a run that took more than a second is done.
    """
    start = time.perf_counter()
    last = [0.0]
    tty = stream.isatty()

    def report(fraction: float) -> None:
        now = time.perf_counter()
        elapsed = now - start
        if elapsed < 1.0 or (fraction < 1.0 and (not tty or now - last[0] < 0.2)):
            return
        last[0] = now
        if not tty:
            stream.write(f"run took {elapsed:.1f} s\n")
            return
        percent = int(100 * fraction)
        eta = elapsed / fraction * (1 - fraction) if fraction > 0 else 0.0
        stream.write(f"\r[{'#' * (percent // 4):<25}] {percent:3d} %  {elapsed:5.1f} s elapsed, "
                     f"{eta:5.1f} s left")
        if fraction >= 1.0:
            stream.write("\n")
        stream.flush()

    return report


EXIT_STATUSES = """exit status:
  0    completed (a fall is a result: the summary says so)
  1    the simulation failed (integration failure, fmi2Error or fmi2Fatal, an FMU that cannot be loaded,
       results that cannot be written, e.g. on a full disk)
  2    bad input (options, scenario, parameter files, system package, a results folder another run holds)
  129  interrupted by SIGHUP: the results so far are written
  130  interrupted by SIGINT (Ctrl-C): the results so far are written
  143  interrupted by SIGTERM: the results so far are written"""

def _paragraph(text: str) -> str:
    """Text wrapped for a terminal (the parsers keep the exit statuses' layout, so they do not wrap)."""
    return textwrap.fill(text, 100)


def sweep_format_page() -> str:
    """The sweep file format's reference: the checkout's ``docs/sweeps.md``, else the installed copy of it."""
    here = Path(__file__).resolve().parent
    for page in (here.parent / "docs" / "sweeps.md", here / "docs" / "sweeps.md"):
        if page.is_file():
            return str(page)
    return "docs/sweeps.md in the project's source"


def create_command_parser(parser: argparse.ArgumentParser) -> None:
    """Sub-commands ``run``, ``list`` and ``build``."""
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario and write results and plots", epilog=EXIT_STATUSES,
                         description=_paragraph("Run a scenario (a bundled one by name, or a .toml file) "
                                                "through the co-simulation master and write its results and "
                                                "plots."),
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("scenario", help="a bundled scenario's name or a .toml file")
    run.add_argument("--stop-time", dest="stop_time", type=float, help="stop time [s]")
    run.add_argument("--step", dest="step", type=float, help="communication step [s]")
    run.add_argument("--set", dest="set", action="append", metavar="COMPONENT.PARAM=VALUE",
                     help="override a parameter (repeatable)")
    run.add_argument("--out", dest="out", default="results", help="results folder (default: results)")
    run.add_argument("--animate", dest="animate", action="store_true", help="also write an animated GIF")
    run.add_argument("--html", dest="html", action="store_true",
                     help="also write <scenario>.html: the bicycle in 3D with a time slider, its path and "
                          "its time histories (one page that opens offline)")
    run.add_argument("--no-plots", dest="plot", action="store_false",
                     help="write no PNG pictures (the CSV and the JSON only)")
    run.add_argument("--format", dest="format", action="append", metavar="csv|parquet|mat",
                     help="the time histories' files, <scenario>.<format>, each column's unit with it: csv "
                          "(default; units in the JSON summary), parquet (units in the schema), mat "
                          "(Dymola/OpenModelica result format); comma-separated or repeated")
    run.add_argument("--outputs", dest="outputs", action="append", metavar="NAMES",
                     help="the columns of those files, e.g. bicycle.roll,bicycle.steer (default: every "
                          "recorded variable); comma-separated or repeated")
    run.add_argument("--input-file", dest="input_file", metavar="CSV",
                     help="input values over time: time, then component.variable columns of inputs no "
                          "connection drives (linear between rows, as FMPy's --input-file)")
    run.add_argument("--fmi-logging", dest="fmi_logging", action="store_true",
                     help="write every FMI call and every message of the FMUs to stderr (steps in Python)")
    run.add_argument("--algorithm", dest="algorithm", choices=("gauss-seidel", "jacobi"),
                     help="communication ordering (default: the scenario's)")
    run.add_argument("--ssp", dest="ssp", help="system package (default: the scenario's, in --dist)")
    run.add_argument("--without", dest="without", action="append", metavar="COMPONENT",
                     help="leave a component out, e.g. --without rider (repeatable)")
    bundled = ", ".join(bundled_parameter_sets())
    run.add_argument("--parameters", dest="parameters", action="append", metavar="[COMPONENT=]FILE",
                     help="a parameter file (.ssv) for a component (default: every component that "
                          f"has its parameters), or a bundled set by name: {bundled} "
                          "(repeatable; before --set)")
    run.add_argument("--dist", dest="dist", help="folder of the built FMUs, which must then hold the system "
                     "(default: ./dist if there, else a per-user cache, built into once)")
    run.add_argument("--quiet", dest="quiet", action="store_true",
                     help="print no warnings and no progress on stderr (the summary keeps the warnings; "
                          "errors are always printed)")
    sub.add_parser("list", help="list the bundled scenarios and sweeps",
                   description=_paragraph("List the bundled scenarios and sweeps, each with its "
                                          "description."))
    sweep = sub.add_parser("sweep", help="run many cases of a scenario on Dask: a table, a map",
                           description=_paragraph("Run many cases of a scenario on Dask (a grid, lists of "
                                                  "values or random samples of its parameters) and write "
                                                  "their table and map."),
                           epilog=f"the sweep file's format (axes, ties, fixed values, random samples):\n  "
                                  f"{sweep_format_page()}\n\n{EXIT_STATUSES}",
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    sweep.add_argument("sweep", help="a bundled sweep's name (self-stability, rider-envelope) or a .toml")
    sweep.add_argument("--out", dest="out", default="results", help="results folder (default: results)")
    sweep.add_argument("--scheduler", dest="scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: a local cluster)")
    sweep.add_argument("--workers", dest="workers", type=int,
                       help="workers of the local cluster (default: one per core)")
    sweep.add_argument("--keep-series", dest="keep_series", action="store_true",
                       help="also write each case's time series, <out>/<sweep>/series-<n>.parquet")
    sweep.add_argument("--html", dest="html", action="store_true",
                       help="also write <sweep>.html: the map, each case's command and key metrics (with "
                            "--keep-series, each case's own page)")
    sweep.add_argument("--resume", dest="resume", action="store_true",
                       help="continue an interrupted sweep from its table in --out: run only the cases "
                            "without a row")
    sweep.add_argument("--set", dest="set", action="append", metavar="COMPONENT.PARAM=VALUE",
                       help="a value for every case, over the sweep file's [set] (repeatable; not an axis)")
    sweep.add_argument("--ssp", dest="ssp", help="system package (default: the scenario's, found as for run)")
    sweep.add_argument("--dist", dest="dist", help="folder of the built FMUs (as for run)")
    sweep.add_argument("--quiet", dest="quiet", action="store_true",
                       help="print no progress on stderr (errors are always printed)")
    build = sub.add_parser("build", help="build the FMUs and the system packages "
                           "(python -m bicycle_fmi.builder)",
                           description=_paragraph("Build Bicycle.fmu, Rider.fmu and the system packages into "
                                                  "a folder: the builder's own command, python -m "
                                                  "bicycle_fmi.builder (in a checkout also python "
                                                  "build_fmu.py)."))
    builder_command.create_command_parser(build)


def _case_progress(stream=sys.stderr) -> Callable[[int, int], None]:  # noqa: ANN001
    """Cases done: a bar redrawn on a terminal; elsewhere a line at every tenth of the cases."""
    tty = stream.isatty()
    last = [-1]

    def report(done: int, total: int) -> None:
        if tty:
            filled = 25 * done // total
            stream.write(f"\r[{'#' * filled:<25}] {done}/{total} cases")
            if done == total:
                stream.write("\n")
        elif 10 * done // total > last[0]:
            last[0] = 10 * done // total
            stream.write(f"{done}/{total} cases\n")
        stream.flush()

    return report


def _say(text: str = "") -> None:
    """One line of the command's report on stdout (a failure to write it: :class:`_OutputError`)."""
    try:
        print(text)
    except BrokenPipeError:
        raise
    except OSError as err:
        raise _OutputError(err) from None


class _OutputError(CosimError):
    """The standard output cannot be written (a full disk, /dev/full): the command's report is lost."""

    exit_status = 1

    def __init__(self, err: OSError) -> None:
        super().__init__(f"cannot write to the standard output ({err.strerror or err})")


def _note(line: str) -> None:
    """One line of what a run tells as it goes (a warning, a picture being drawn) on stderr."""
    print(line, file=sys.stderr, flush=True)


def _sweep(args: dict[str, Any]) -> int:
    from cosim.sweep.run import run_sweep

    quiet = args.pop("quiet", False)
    with _Interrupts() as interrupts:
        rows, files = run_sweep(**args, progress=None if quiet else _case_progress(), stop=interrupts.reason)
    failed = sum(r["status"] not in ("completed", "terminated") for r in rows)
    fell = sum(bool(r.get("fell")) for r in rows)
    if interrupts.received is not None:
        print(f"sweep interrupted by {interrupts.received.name}: {len(rows)} cases finished, "
              f"in {files.table}", file=sys.stderr)
        return _SIGNAL_EXIT[interrupts.received]
    if files.removed and not quiet:
        _note(f"{files.table.stem}: removed {', '.join(files.removed)}: an earlier run's (this run did not "
              "write them)")
    _say(f"{len(rows)} cases: {fell} fell, {failed} failed (see their status and message)")
    _say(f"results: {files.table}  {files.parquet}  {files.summary}")
    if files.series:
        _say(f"series: {files.series[0].parent}/series-*.parquet ({len(files.series)} files)")
    if files.picture is not None:
        _say(f"plot: {files.picture}")
    if files.page is not None:
        _say(f"page: {files.page}")
    return 0


def _build(args: dict[str, Any]) -> int:
    """``build``: the builder's command (:func:`build_dist`, its failures as one line); prints the paths."""
    args.pop("execute")  # the builder's build_all, which build_dist calls
    built = build_dist(args.pop("dist"), **args)
    for path in built.values():
        _say(str(path))
    return 0


_SIGNAL_EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


class _Interrupts:
    """SIGINT, SIGTERM and SIGHUP as requests to stop, each answered once by :meth:`reason`.

    The handler only notes the signal: it never raises, so no exception can
    land inside an FMU's own Python code (an FMU runs in this process) or
    between two lines of a results file.  The run asks :meth:`reason` at its
    check points (the communication points, between the FMI calls of
    instantiation and initialization, between the cases of a sweep, before
    each picture and after each frame of the GIF) and ends there.  Each
    signal answers one question: the run ends at the first; a further signal
    stops the drawing of the pictures too.  ``received`` is the first signal
    (the exit status).  A process stuck inside an FMU call ends only by
    SIGKILL (or SIGQUIT): its CSV still holds complete rows, and the next run
    removes its run folder.
    """

    def __init__(self) -> None:
        self.received: signal.Signals | None = None
        self._pending: list[signal.Signals] = []
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> Self:
        for sig in _SIGNAL_EXIT:
            self._previous[sig] = signal.signal(sig, self._note)
        return self

    def __exit__(self, *_exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def _note(self, signum: int, _frame: object) -> None:
        sig = signal.Signals(signum)
        if self.received is None:
            self.received = sig
        self._pending.append(sig)

    def reason(self) -> str | None:
        """The name of a signal not answered yet (and it is then answered), else None."""
        return self._pending.pop(0).name if self._pending else None


def _error(err: CosimError) -> int:
    for line in str(err).splitlines():
        print(f"error: {line}", file=sys.stderr)
    return err.exit_status


def _run(args: dict[str, Any]) -> int:
    quiet = args.pop("quiet", False)
    painter = Painter() if args.get("plot", True) else None  # before the imports below: it imports matplotlib
    try:
        from .run import run_scenario

        with _Interrupts() as interrupts:
            result, files = run_scenario(**args, keep_rows=False, progress=None if quiet else _progress(),
                                         stop=interrupts.reason, painter=painter,
                                         notes=None if quiet else _note)
    finally:
        if painter is not None:
            painter.close()
    if interrupts.received is not None:
        what = (result.message if result.status == "interrupted" else
                f"{result.status}, then interrupted by {interrupts.received.name} while drawing the pictures "
                "(those not finished are not written)")
        print(f"{result.name}: {what}; the results so far: {'  '.join(map(str, files.files))}",
              file=sys.stderr)
        return _SIGNAL_EXIT[interrupts.received]
    _say(f"{result.name}: {result.status}" + (f" ({result.message})" if result.message else ""))
    if result.fell:
        _say(f"the bicycle fell at t = {result.fall_time:.6f} s")
    if result.last_step is not None:
        _say(f"the last step was {result.last_step:.6g} s, to end at the stop time")
    _say(f"results: {'  '.join(map(str, files.files))}  {files.summary}")
    for picture in (files.time_histories, files.top_view, files.animation):
        if picture is not None:
            _say(f"plot: {picture}")
    if files.page is not None:
        _say(f"page: {files.page}")
    return 0 if result.status == "completed" or result.fell else 1


def _list() -> int:
    from cosim.pictures.caption import fill_description

    for name in list_scenarios():
        sc = load_scenario(name)
        _say(f"{name:16s} {fill_description(sc.description, sc.parameters, known=())}")
    from cosim.sweep.file import list_sweeps, load_sweep

    for name in list_sweeps():
        _say(f"{name:16s} (sweep) {load_sweep(name).description}")
    return 0


def _quiet_stdout() -> None:
    """Send what is left of the standard output nowhere (it cannot be written; nothing more to say there)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m cosim`` and ``bicycle-cosim``: every failure ends here, as one line."""
    parser = argparse.ArgumentParser(prog="bicycle-cosim", description=DESCRIPTION, epilog=EXIT_STATUSES,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    create_command_parser(parser)
    args = vars(parser.parse_args(argv))
    command = args.pop("command")
    commands: dict[str, Callable[[], int]] = {"list": _list, "build": lambda: _build(args),
                                              "sweep": lambda: _sweep(args), "run": lambda: _run(args)}
    try:
        status = commands[command]()
        try:
            sys.stdout.flush()  # a closed pipe or a full device shows here, not at exit
        except BrokenPipeError:
            raise
        except OSError as err:
            raise _OutputError(err) from None
    except BrokenPipeError:  # the reader went away (| head): end quietly
        _quiet_stdout()
        return 0
    except _OutputError as err:
        _quiet_stdout()
        return _error(err)
    except CosimError as err:
        return _error(err)
    except KeyboardInterrupt:  # a SIGINT outside the handler's time (before it is set up, or after)
        print("error: interrupted", file=sys.stderr)
        return _SIGNAL_EXIT[signal.SIGINT]
    except OSError as err:  # a file or name given that the system refuses (e.g. a name too long to look up)
        where = f"{shown(str(err.filename), 80)}: " if err.filename is not None else ""
        print(f"error: {where}{err.strerror or err}", file=sys.stderr)
        return 2
    except RecursionError:
        print("error: the input is nested too deeply to be handled", file=sys.stderr)
        return 2
    except MemoryError:
        print("error: out of memory", file=sys.stderr)
        return 1
    except Exception as err:  # noqa: BLE001 - a bug: still one line, naming it
        text = " ".join(str(err).split())[:300]
        print(f"error: internal error, {type(err).__name__}: {text} (please report it)", file=sys.stderr)
        return 1
    return status
