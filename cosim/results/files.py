"""Results of a run on disk: CSV time histories and a JSON summary.

The CSV follows the FMI cross-check conventions: a header of quoted names,
``"time"`` first, then ``"component.variable"`` columns, one row per
communication point, full double precision.

Nothing half-written is left: a table grows by whole lines only
(:class:`LineFile`: each line one ``write`` of all its bytes, and a write
that fails, e.g. on a full disk, is cut back to the last complete line and
raises :class:`~cosim.errors.ResultsError` naming the file); a whole file
(the JSON summary, a picture) is written beside its place and renamed into
it when complete (:func:`write_whole`).  One run at a time writes into a
results folder (:func:`hold`).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from cosim.errors import CosimError, ResultsError

if TYPE_CHECKING:
    from cosim.engine.result import RunResult

__all__ = ["CsvLines", "CsvStream", "LineFile", "check_folder", "check_names", "csv_text",
           "file_name_problem", "hold", "summary", "write_csv", "write_summary", "write_text_whole",
           "write_whole"]


def check_folder(folder: str | Path) -> Path:
    """Create the results folder and check that a file can be written in it; one-line error if not."""
    folder = Path(folder)
    label = f"--out {folder}"
    try:
        if folder.exists() and not folder.is_dir():
            msg = f"{label}: exists and is not a folder"
            raise CosimError(msg)
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-check-") as probe:
            probe.write(b"x")
            probe.flush()
            os.fsync(probe.fileno())
    except OSError as err:
        msg = f"{label}: cannot write results there ({err.strerror or err})"
        raise CosimError(msg) from None
    return folder


@contextlib.contextmanager
def hold(folder: Path) -> Iterator[Path]:
    """Hold ``folder`` for one run's results: another run (of any process) is refused while it is held.

    The hold is an exclusive ``flock`` on the folder itself, so nothing is
    left in the folder and a killed run's hold ends with its process.

    Raises
    ------
    CosimError
        (exit status 2) While another run holds the folder.
    """
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as err:
        msg = f"--out {folder}: cannot write results there ({err.strerror or err})"
        raise CosimError(msg) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            msg = (f"--out {folder}: another run is writing its results there (one run at a time per "
                   "results folder: wait for it, or give another --out)")
            raise CosimError(msg) from None
        yield folder
    finally:
        os.close(fd)  # ends the hold


def file_name_problem(folder: Path, names: list[str]) -> str | None:
    """Why one of the files ``names`` cannot be made in ``folder`` (a name or path too long), or None.

    A name may hold ``/`` (a file in a folder of its own); each part must fit ``NAME_MAX`` (255 bytes
    on Linux), the whole path ``PATH_MAX`` (4096).
    """
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    for name in names:
        for part in name.split("/"):  # a name may be a file in a folder of its own (a sweep's series)
            size = len(os.fsencode(part))
            if size > name_max:
                return (f"{part[:40]}... is {size} bytes long, more than the {name_max} a file name may "
                        "have there")
        if len(os.fsencode(str(folder.absolute() / name))) >= 4096:
            return f"{folder / name[:40]}... would be a path longer than the 4096 bytes a path may have"
    return None


def check_names(folder: Path, name: str, suffixes: list[str]) -> None:
    """Refuse a name whose results' file names the folder cannot hold, before anything runs."""
    problem = file_name_problem(folder, [name + suffix for suffix in suffixes])
    if problem:
        msg = f"{name[:40]}...: the name makes results' file names too long ({problem}); rename the file"
        raise CosimError(msg)


class LineFile:
    """A file that grows by whole lines only.

    Each line is written with one ``write`` of all its bytes (repeated only
    for what a short write left), straight to the file: no buffer can hold
    part of a line when the process is killed.  A write that fails (a full
    disk, a quota) cuts the file back to its last complete line and raises
    :class:`~cosim.errors.ResultsError`; the file then takes no more lines.

    Parameters
    ----------
    path : Path
        The file.
    append : bool
        Continue an existing file (its last line must be complete) instead
        of starting it anew.
    """

    def __init__(self, path: Path, *, append: bool = False) -> None:
        self.path = path
        flags = os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC | (os.O_APPEND if append else os.O_TRUNC)
        try:
            self._fd: int | None = os.open(path, flags, 0o666)
            self.size = os.lseek(self._fd, 0, os.SEEK_END)
        except OSError as err:
            raise ResultsError(f"{path}: cannot write ({err.strerror or err})") from None
        self.lines = 0
        self.failure: str | None = None  # why the file takes no more lines

    def write(self, text: str) -> None:
        """Append one line (``text`` ends with its newline)."""
        if self._fd is None:
            raise ResultsError(f"{self.path}: {self.failure or 'closed'}")
        data = memoryview(text.encode("utf-8"))
        done = 0
        try:
            while done < len(data):
                written = os.write(self._fd, data[done:])
                if written <= 0:
                    raise OSError(28, os.strerror(28))  # noqa: TRY301 - handled as a failed write
                done += written
        except OSError as err:
            self._cut(err.strerror or str(err))
            raise ResultsError(f"{self.path}: cannot write ({self.failure})") from None
        self.size += done
        self.lines += 1

    def _cut(self, reason: str) -> None:
        """Back to the last complete line; no more lines."""
        self.failure = reason
        with contextlib.suppress(OSError):
            os.ftruncate(self._fd, self.size)
        self.close()

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            with contextlib.suppress(OSError):
                os.close(fd)


def write_whole(path: Path, write: Callable[[Path], Any]) -> Path:
    """Make ``path`` whole or not at all: ``write(temporary)`` beside it, then rename it into place.

    Raises
    ------
    ResultsError
        If writing fails (a full disk, ...): ``path`` is then as it was.
    """
    temporary = path.with_name(f".{path.stem[:200]}.{os.getpid()}.partial{path.suffix}")  # the same suffix
    try:
        write(temporary)
        temporary.replace(path)
    except OSError as err:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise ResultsError(f"{path}: not written ({err.strerror or err})") from None
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise
    return path


def write_text_whole(path: Path, text: str) -> Path:
    """:func:`write_whole` of a text (UTF-8); returns ``path``."""
    return write_whole(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))


class CsvLines:
    """CSV lines as text, one at a time (one writer and buffer for every line): ``lines(fields)``."""

    def __init__(self, quoting: int = csv.QUOTE_NONNUMERIC) -> None:
        self._buffer = io.StringIO()
        self._writer = csv.writer(self._buffer, quoting=quoting, lineterminator="\n")

    def __call__(self, fields: list[Any]) -> str:
        """The line of ``fields``, its newline included."""
        self._buffer.seek(0)
        self._buffer.truncate()
        self._writer.writerow(fields)
        return self._buffer.getvalue()


class CsvStream:
    """The CSV written as the run goes: each row goes to the file whole at its communication point.

    A killed run leaves a valid file of complete rows up to the last
    communication point reached.  The file is made when the header is
    written (a run refused before it leaves no CSV).  A row that cannot be
    written (a full disk) is cut off and raises
    :class:`~cosim.errors.ResultsError`, saying what the file holds.
    ``close`` ends the file.
    """

    def __init__(self, path: Path, file: TextIO | None = None, columns: list[str] | None = None) -> None:
        self.path = path
        self._text = file  # a text stream instead of the file (csv_text)
        self._wanted = columns  # the columns written, in this order (None: every column; --outputs)
        self._pick: list[int] | None = None  # their places in a row
        self._file: LineFile | None = None
        self._line = CsvLines()
        self.rows = 0
        self.last_time: float | None = None
        self._whole: list[int] = []  # the fields written as whole numbers (Integer, Boolean)

    def _write(self, line: str, t: float | None = None) -> None:
        if self._text is not None:
            self._text.write(line)
            return
        if self._file is None:
            self._file = LineFile(self.path)
        try:
            self._file.write(line)
        except ResultsError:
            at = f" at t = {t!r} s" if t is not None else ""
            held = (f"it holds the header and the {self.rows} complete rows to t = {self.last_time!r} s"
                    if self.rows else "it holds no complete row")
            msg = f"{self.path}: cannot write the row{at} ({self._file.failure}); {held}"
            raise ResultsError(msg) from None

    def header(self, columns: list[str], types: list[str] | None = None) -> None:
        """The header row: ``"time"``, then the columns; ``types``: each column's FMI type.

        Integer and Boolean columns are written as whole numbers (a Boolean 0 or 1), Reals in
        full double precision; no value is written ``-0.0`` (it is 0.0).
        """
        if self._wanted is not None:
            self._pick = [columns.index(c) for c in self._wanted]
            types = [types[j] for j in self._pick] if types else None
            columns = self._wanted
        self._whole = [j + 1 for j, kind in enumerate(types or ()) if kind in ("Integer", "Boolean")]
        self._write(self._line(["time", *columns]))

    def row(self, t: float, values: list[float]) -> None:
        """One communication point."""
        if self._pick is not None:
            values = [values[j] for j in self._pick]
        fields = [float(t) + 0.0, *(float(v) + 0.0 for v in values)]  # + 0.0: -0.0 becomes 0.0
        for j in self._whole:
            if math.isfinite(fields[j]):
                fields[j] = int(fields[j])
        self._write(self._line(fields), t)
        self.rows += 1
        self.last_time = float(t)

    def write(self, result: RunResult) -> None:
        """A whole run's header and rows."""
        self.header(result.columns, [c.type for c in result.info[1:]] if result.info else None)
        for t, values in zip(result.times, result.values.tolist() if result.blocks else result.rows):
            self.row(t, values)

    def close(self) -> Path:
        """Close the file; returns its path."""
        if self._file is not None:
            self._file.close()
        return self.path


def write_csv(result: RunResult, path: Path) -> Path:
    """Write the time histories; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    stream = CsvStream(path)
    stream.write(result)
    return stream.close()


def csv_text(result: RunResult) -> str:
    """The time histories as :func:`write_csv` writes them, as text."""
    buffer = io.StringIO(newline="")
    CsvStream(Path(), buffer).write(result)
    return buffer.getvalue()


def summary(result: RunResult, description: str = "", ran: dict[str, Any] | None = None) -> dict[str, Any]:
    """The run in a few numbers: did it fall, how far did it lean, where did it end.

    ``ran``: what the run did, beside the scenario's description
    (:meth:`cosim.pictures.caption.Caption.as_dict`: its start speed, parameter set and the values set),
    kept as ``ran``.  Read from the result's running values: the rows need not be kept.
    """
    data: dict[str, Any] = {
        "scenario": result.name,
        "description": description,
        **({"ran": ran} if ran is not None else {}),
        "algorithm": result.algorithm,
        "step": result.step,
        "start_time": result.first_time,
        "end_time": result.last_time,
        "status": result.status,
        "message": result.message,
        "last_step": result.last_step,  # None: every step was the full step
        "fell": result.fell,
        "fall_time": result.fall_time,
        "max_abs_roll": result.peak("bicycle.roll"),
        "final_position": [result.final("bicycle.x"), result.final("bicycle.y")],
        "final_yaw": result.final("bicycle.yaw"),
        "final_speed": result.final("bicycle.speed"),
        "communication_steps": max(0, result.n_rows - 1),
        "wall_time": result.wall_time,
        "warnings": list(dict.fromkeys(f"{c}: {text}" for c, status, text in result.log
                                       if status != "ok")),  # each once, in order
    }
    data = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in data.items()}
    # every column of the time histories: FMI type, unit, display unit, description (cosim.engine.columns)
    data["columns"] = [c.as_dict() for c in result.info]
    return data


def write_summary(result: RunResult, path: Path, description: str = "",
                  ran: dict[str, Any] | None = None) -> Path:
    """Write :func:`summary` as JSON, whole or not at all (:func:`write_whole`); returns ``path``."""
    text = json.dumps(summary(result, description, ran), indent=2) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text_whole(path, text)
