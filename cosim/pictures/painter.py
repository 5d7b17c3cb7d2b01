"""The process that draws a run's two pictures while the run steps (:class:`Painter`).

``python -m cosim.pictures.painter FD PID`` is that process: it imports matplotlib
(and nothing of the master) at once, draws a figure to load the fonts, then
draws what the run sends over the socket ``FD`` (:func:`_paint`); it ends
with the run ``PID`` (a killed run's painter writes nothing after it).
This module imports only the standard library (and :mod:`cosim.errors`), so
that the command line can start the painter before it imports anything else.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.errors import ResultsError

# what a painter needs is imported where it is used (start-up time): the process, its socket and its
# connection where one is made (a run without pictures makes none), the pictures (numpy, matplotlib:
# cosim.pictures.plots) where they are drawn; the command line imports this module first

__all__ = ["Painter"]


class Painter:
    """A process that imports matplotlib while the run steps, then draws the run's PNG pictures at once.

    Importing matplotlib and drawing the two pictures were 1.2 s after the
    last step; started before the FMUs, the import is done beside the run,
    and the two pictures are drawn side by side (two processes).  ``stop``
    is asked while waiting (every 50 ms): a reason kills the drawing, and
    the pictures not finished are not written (their partial files are
    removed).  Where the process cannot be started or dies, the pictures are
    drawn in this process.
    """

    def __init__(self) -> None:
        import socket
        import subprocess
        from multiprocessing.connection import Connection

        ours, theirs = socket.socketpair()
        try:  # a session of its own: the run ends it (a Ctrl-C of the terminal reaches the run only)
            self._process: Any = subprocess.Popen(  # noqa: S603 - this interpreter, this package
                [sys.executable, "-m", "cosim.pictures.painter", str(theirs.fileno()), str(os.getpid())],
                pass_fds=[theirs.fileno()],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True)
        except OSError:
            self._process = None
        theirs.close()
        self._conn = Connection(ours.detach())
        self._ended = False  # it said it has drawn everything, and leaves

    def draw(self, result: Any, jobs: list[tuple[str, Path, dict[str, Any]]],
             stop: Callable[[], Any] | None = None) -> dict[str, Path]:
        """The pictures ``(key, path, options)`` of ``result``, by key (at a stop: ``Stopped``).

        ``options`` are the drawing function's keywords (``title``, ``roles``, ``units``).
        """
        from . import plots

        drawn: dict[str, Path] = {}
        failure: tuple[str, str] | None = None
        alive = self._process is not None
        try:
            if alive:
                self._conn.send((result.times, result.values, result.columns, result.name, result.fell,
                                 result.fall_time, jobs))
            while alive:
                if stop is not None and stop():
                    self._kill(jobs, drawn)
                    raise plots.Stopped
                if not self._conn.poll(0.05):
                    continue
                message = self._conn.recv()
                if message[0] == "end":
                    self._ended = True
                    break
                if message[0] == "done":
                    drawn[message[1]] = Path(message[2])
                    plots.DRAWN[Path(message[2]).name] = message[3]
                else:
                    failure = (message[2], message[3])
        except (EOFError, OSError, BrokenPipeError):  # the painter is gone: what is left, drawn here
            self._kill(jobs, drawn)
        finally:
            self.close()
        if failure is not None:
            raise ResultsError(failure[1]) if failure[0] == "ResultsError" else RuntimeError(failure[1])
        for key, path, options in jobs:
            if key not in drawn:
                if stop is not None and stop():
                    raise plots.Stopped
                drawn[key] = plots.PICTURES[key](result, path, **options)
        return drawn

    def _kill(self, jobs: list[tuple[str, Path, dict[str, Any]]], drawn: dict[str, Path]) -> None:
        """End the painter's group; remove the partial files of the pictures it had not finished."""
        if self._process is not None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self._process.pid, signal.SIGKILL)
            self._process.wait(timeout=10)
        for key, path, _ in jobs:
            if key not in drawn:
                for partial in path.parent.glob(f".{path.stem[:200]}.*.partial{path.suffix}"):
                    partial.unlink(missing_ok=True)

    def close(self) -> None:
        """End the process if it still runs (idempotent): at once, unless it has drawn and is leaving."""
        if self._process is not None:
            if self._process.poll() is None:
                try:
                    if not self._ended:  # a run that ended before its pictures (bad input, an error)
                        raise TimeoutError  # noqa: TRY301 - ended below
                    self._process.wait(timeout=5)
                except Exception:  # noqa: BLE001 - not leaving: ended
                    self._kill([], {})
            self._process = None
        self._conn.close()


def _end_with(parent: int) -> None:
    """End this process when its parent ``parent`` (the run, or the painter) ends (``PR_SET_PDEATHSIG``).

    A killed run's painter must not write a picture into the folder after it: the next run's files are
    the only ones there (the folder's partial files are the next run's to remove).
    """
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # it ended before that: end now
        os._exit(0)


def _paint(conn: Any, run: int) -> None:
    """The painter's process: import matplotlib, then draw what comes (all but the last picture in forks).

    Signals are the run's to answer (the run kills this process's group to stop the drawing).  Each
    picture is written whole (``write_whole``) and reported as ``("done", key, path, described)``, a
    failure as ``("failed", key, kind, text)``; ``("end",)`` when every picture is done.
    """
    from . import plots

    _end_with(run)
    painter = os.getpid()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # the run's to answer: it kills this group
        signal.signal(sig, signal.SIG_IGN)
    plt = plots.pyplot()
    warm, ax = plt.subplots(figsize=(2, 2))  # the fonts and the first drawing's costs, while the run steps
    ax.plot([0.0, 1.0], [0.0, 1.0], label="warm")
    ax.legend()
    warm.canvas.draw()
    plt.close(warm)
    try:
        times, values, columns, name, fell, fall_time, jobs = conn.recv()
    except (EOFError, OSError):
        os._exit(0)
    result = plots.Recorded(name, times, columns, values, fell, fall_time)
    children = []

    def one(key: str, path: Path, options: dict[str, Any]) -> None:
        try:
            plots.PICTURES[key](result, path, **options)
            conn.send(("done", key, str(path), plots.DRAWN[path.name]))
        except Exception as err:  # noqa: BLE001 - told to the run, which raises it there
            conn.send(("failed", key, type(err).__name__, str(err)))

    for i, (key, path, options) in enumerate(jobs):
        if i < len(jobs) - 1 and (pid := os.fork()) == 0:  # a child draws this one beside the others
            _end_with(painter)
            one(key, path, options)
            os._exit(0)
        elif i < len(jobs) - 1:
            children.append(pid)
        else:
            one(key, path, options)
    for pid in children:
        os.waitpid(pid, 0)
    conn.send(("end",))
    os._exit(0)


if __name__ == "__main__":
    from cosim._safe_path import without_current_folder

    without_current_folder()
    from multiprocessing.connection import Connection

    _paint(Connection(int(sys.argv[1])), int(sys.argv[2]))
