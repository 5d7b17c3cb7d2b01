"""Results of a run on disk: CSV time histories and a JSON summary.

The CSV follows the FMI cross-check conventions: a header of quoted names,
``"time"`` first, then ``"component.variable"`` columns, one row per
communication point, full double precision.

Every file is written one way: a new file beside its place, never an
existing one and never through a link (:func:`new_file`), renamed over it.
A table is renamed into place at once and grows by whole lines only
(:class:`LineFile`: the lines appended by a process of their own, so that a
killed run leaves whole lines; a write that fails, e.g. on a full disk, is
cut back to the last complete line and raises
:class:`~cosim.errors.ResultsError` naming the file); a whole file (the JSON
summary, a picture) is renamed into place when complete (:func:`write_whole`).
A file being written is locked, so that the next run can tell a killed
run's partial file and remove it (:func:`remove_partials`).  One run at a
time writes into a results folder (:func:`hold`).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import io
import json
import math
import os
import re
import select
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO, TextIO

from cosim.errors import CosimError, ResultsError

from .line_writer import append_all

if TYPE_CHECKING:
    from cosim.engine.result import RunResult

__all__ = ["CsvLines", "CsvStream", "LineFile", "check_folder", "check_names", "csv_text", "file_entry",
           "file_name_problem", "hold", "new_file", "remove_files", "remove_partials", "summary", "write_csv",
           "write_summary", "write_text_whole", "write_whole"]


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
            fcntl.flock(probe.fileno(), fcntl.LOCK_EX)  # a probe left by a kill is removed (remove_partials)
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
    """A file that grows by whole lines only, a new file in its place (never written through a link).

    The file is made beside ``path`` and renamed over it (:func:`new_file`), so that what was there,
    a link included, is replaced, never written through.  Its lines are appended by a process of
    their own (:mod:`cosim.results.line_writer`): a ``write`` into a file is cut at a page boundary
    when the writer is killed while the kernel holds it there, which no order of writes avoids in the
    killed process; the line writer, in a session of its own, appends only whole lines, and those
    the run sent whole before it was killed.  Where that process cannot be started, the lines are
    written here, each with one ``write``.  A write that fails (a full disk, a quota) cuts the file
    back to its last complete line and raises :class:`~cosim.errors.ResultsError` (at that line, or
    at one of the next); the file then takes no more lines.

    Parameters
    ----------
    path : Path
        The file.
    append : bool
        Continue an existing file (its last line must be complete; a link there is refused) instead
        of starting it anew.
    """

    def __init__(self, path: Path, *, append: bool = False) -> None:
        self.path = path
        try:
            if append:
                fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC)
            else:
                fd, temporary = new_file(path)
                temporary.replace(path)  # the new file in its place: a link there is replaced
            self.size = os.lseek(fd, 0, os.SEEK_END)
        except OSError as err:
            raise ResultsError(f"{path}: cannot write ({_reason(err)})") from None
        self._fd: int | None = fd
        self.lines = 0  # the lines of the file (sent to it, or held by it once it failed)
        self.failure: str | None = None  # why the file takes no more lines
        self._writer = _LineWriter.start(fd)

    def write(self, text: str) -> None:
        """Append one line (``text`` ends with its newline)."""
        if self.failure is not None or self._fd is None:
            raise ResultsError(f"{self.path}: {self.failure or 'closed'}")
        data = text.encode("utf-8")
        if self._writer is not None:
            if not self._writer.send(data):
                self._failed(self._writer.outcome())
            self.lines += 1
            return
        done, err = append_all(self._fd, data)
        if err is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self.size)
            self._failed((self.lines, _reason(err)))
        self.size += done
        self.lines += 1

    def _failed(self, outcome: tuple[int, str | None]) -> None:
        """The file takes no more lines; raise, saying why (the lines it holds in ``lines``)."""
        held, reason = outcome
        self.lines = held
        self.failure = reason or "the process writing it ended"
        self.close()
        raise ResultsError(f"{self.path}: cannot write ({self.failure})")

    def close(self) -> None:
        """Close the file (idempotent); a failure of the last lines raises :class:`ResultsError`."""
        writer, self._writer = self._writer, None
        if self._fd is not None:
            fd, self._fd = self._fd, None
            with contextlib.suppress(OSError):
                os.close(fd)
        if writer is not None:
            held, reason = writer.finish()
            if reason is not None and self.failure is None:
                self._failed((held, reason))


def _reason(err: OSError) -> str:
    return err.strerror or str(err)


class _LineWriter:
    """The process that appends a :class:`LineFile`'s lines (:mod:`cosim.results.line_writer`)."""

    def __init__(self, process: Any, data: int, status: int) -> None:
        self.process, self.data, self.status = process, data, status
        self._poll = select.poll()
        self._poll.register(status, select.POLLIN)
        self._told: tuple[int, str | None] | None = None

    @classmethod
    def start(cls, fd: int) -> _LineWriter | None:
        """The writer of the file open at ``fd`` (appending at its end), or None where none can start."""
        import subprocess  # noqa: PLC0415 - where a table is written (start-up time)

        if not sys.executable:
            return None
        data_r, data_w = os.pipe()
        status_r, status_w = os.pipe()
        script = str(Path(__file__).with_name("line_writer.py"))
        try:
            process = subprocess.Popen(  # noqa: S603 - this interpreter, the project's own script
                [sys.executable, "-I", "-S", script, str(data_r), str(status_w), str(fd), str(os.getpid())],
                pass_fds=(data_r, status_w, fd), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, start_new_session=True)
        except OSError:
            for end in (data_r, data_w, status_r, status_w):
                os.close(end)
            return None
        os.close(data_r)
        os.close(status_w)
        return cls(process, data_w, status_r)

    def send(self, data: bytes) -> bool:
        """Hand one line over; False if the writer failed (or ended)."""
        if self._poll.poll(0):
            return False
        try:
            _, err = append_all(self.data, data)
        except BrokenPipeError:
            return False
        return err is None

    def outcome(self) -> tuple[int, str | None]:
        """What the writer told: (the lines the file holds, why it failed or None); waits for it."""
        if self._told is None:
            text = b""
            with contextlib.suppress(OSError):
                while chunk := os.read(self.status, 4096):
                    text += chunk
            words = text.decode("utf-8", "replace").split(" ", 4)
            if words[:1] == ["done"] and len(words) >= 2:
                self._told = (int(words[1]), None)
            elif words[:1] == ["failed"] and len(words) >= 5:
                self._told = (int(words[1]), words[4].strip())
            else:
                self._told = (0, "the process writing it ended")
        return self._told

    def finish(self) -> tuple[int, str | None]:
        """The pipe closed, the writer waited for: (lines written, why it failed or None)."""
        with contextlib.suppress(OSError):
            os.close(self.data)
        told = self.outcome()
        with contextlib.suppress(OSError):
            os.close(self.status)
        self.process.wait()
        return told


# the name of a file being written (new_file): ".<stem>.<pid>.partial<suffix>", a suffix of the results'
_PARTIAL = re.compile(r"\..+\.[0-9]+\.partial\.(csv|json|png|gif|html|parquet|mat|js)")
_PROBE = re.compile(r"\.write-check-[A-Za-z0-9_]{8}")  # check_folder's probe (tempfile's 8 characters)


def new_file(path: Path) -> tuple[int, Path]:
    """A new, empty file beside ``path`` (``.<stem>.<pid>.partial<suffix>``), locked while it is open.

    Made with ``O_EXCL | O_NOFOLLOW``: never an existing file, never through a link; a leftover of that
    name (this pid's, so its writer is gone) is removed first.  The lock (``flock``) tells
    :func:`remove_partials` that its writer is alive.  Returns the open descriptor and the file's path.
    """
    temporary = path.with_name(f".{path.stem[:200]}.{os.getpid()}.partial{path.suffix}")
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
    try:
        fd = os.open(temporary, flags, 0o666)
    except FileExistsError:
        temporary.unlink()  # a link or a file of an earlier process of this pid: not followed
        fd = os.open(temporary, flags, 0o666)
    fcntl.flock(fd, fcntl.LOCK_EX)
    return fd, temporary


def remove_partials(folder: Path) -> list[str]:
    """Remove the partial files in ``folder`` whose writer is gone; their names.

    A partial file (:func:`new_file`, a probe of :func:`check_folder`) is locked by its writer while
    it is open, so one that can be locked here has no writer left (a killed run's): removed, if it is
    a regular file of this user with the name of a results file's partial file.  Any other file is
    left alone, as is one whose lock is held (a writer still at work).
    """
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not (_PARTIAL.fullmatch(entry.name) or _PROBE.fullmatch(entry.name)):
            continue
        try:
            fd = os.open(entry.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            mine, there = os.fstat(fd), os.lstat(entry.path)
            if (stat.S_ISREG(mine.st_mode) and mine.st_uid == os.geteuid()
                    and (mine.st_dev, mine.st_ino) == (there.st_dev, there.st_ino)):
                Path(entry.path).unlink()
                removed.append(entry.name)
        except OSError:
            pass
        finally:
            os.close(fd)
    return removed


def write_whole(path: Path, write: Callable[[BinaryIO], Any]) -> Path:
    """Make ``path`` whole or not at all: ``write(file)`` into a new file beside it, renamed into place.

    ``file`` is the new file (:func:`new_file`: never an existing file or a link), open for writing in
    binary; the rename replaces what was at ``path`` (a link too: never written through).

    Raises
    ------
    ResultsError
        If writing fails (a full disk, ...): ``path`` is then as it was.
    """
    try:
        fd, temporary = new_file(path)
    except OSError as err:
        raise ResultsError(f"{path}: not written ({_reason(err)})") from None
    try:
        with os.fdopen(fd, "wb") as file:
            write(file)
            file.flush()
            temporary.replace(path)  # before the file (and its lock) is closed
    except OSError as err:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise ResultsError(f"{path}: not written ({_reason(err)})") from None
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise
    return path


def write_text_whole(path: Path, text: str) -> Path:
    """:func:`write_whole` of a text (UTF-8); returns ``path``."""
    data = text.encode("utf-8")
    return write_whole(path, lambda file: file.write(data))


def file_entry(path: Path) -> dict[str, Any]:
    """A file as a summary lists it: its name, size in bytes and SHA-256 (read back from the file)."""
    digest = hashlib.sha256()
    size = 0
    with path.open("rb") as f:
        while chunk := f.read(1 << 20):
            digest.update(chunk)
            size += len(chunk)
    return {"name": path.name, "size": size, "sha256": digest.hexdigest()}


def remove_files(folder: Path, names: Iterable[str]) -> list[str]:
    """Remove the files ``names`` in ``folder`` that are there (regular files or links); their names.

    The files of an earlier run a run does not write (:func:`cosim.run.run_scenario`: one run's files
    are one set).  A folder of such a name is left alone.
    """
    removed = []
    for name in names:
        path = folder / name
        try:
            if path.is_symlink() or path.is_file():
                path.unlink()
                removed.append(name)
        except OSError:
            continue
    return removed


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
    communication point whose row was handed over (:class:`LineFile`).  The
    file is made when the header is written (a run refused before it leaves
    no CSV), a new file in its place.  A row that cannot be written (a full
    disk) is cut off and raises :class:`~cosim.errors.ResultsError`, saying
    what the file holds (at that row, or at one of the next: the rows go to
    the file beside the run).  ``close`` ends the file, and raises that error
    if the last rows failed.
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
        self._times: list[float] = []  # of the rows handed over, for what a failure says
        self._whole: list[int] = []  # the fields written as whole numbers (Integer, Boolean)
        self._digest = hashlib.sha256()
        self._size = 0

    def _write(self, line: str, t: float | None = None) -> None:
        if self._text is not None:
            self._text.write(line)
            return
        if self._file is None:
            self._file = LineFile(self.path)
        try:
            self._file.write(line)
        except ResultsError:
            self._failed(t)
        data = line.encode("utf-8")
        self._digest.update(data)
        self._size += len(data)

    def _failed(self, t: float | None = None) -> None:
        """Raise what the file holds after a failed write (its lines counted by the LineFile)."""
        lines = self._file.lines if self._file is not None else 0
        failure = self._file.failure if self._file is not None else "not opened"
        held = max(0, lines - 1)  # rows, the header aside
        if held < len(self._times):
            t = self._times[held]
        at = f" at t = {t!r} s" if t is not None else ""
        self.rows = held
        self.last_time = self._times[held - 1] if held else None
        told = (f"it holds the header and the {held} complete rows to t = {self.last_time!r} s" if held
                else "it holds no complete row")
        msg = f"{self.path}: cannot write the row{at} ({failure}); {told}"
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
        self._times.append(float(t))
        self._write(self._line(fields), t)
        self.rows += 1
        self.last_time = float(t)

    def write(self, result: RunResult) -> None:
        """A whole run's header and rows."""
        self.header(result.columns, [c.type for c in result.info[1:]] if result.info else None)
        for t, values in zip(result.times, result.values.tolist() if result.blocks else result.rows):
            self.row(t, values)

    def close(self) -> Path:
        """Close the file (idempotent); returns its path.  Raises if its last rows could not be written."""
        if self._file is not None:
            try:
                self._file.close()
            except ResultsError:
                self._failed()
        return self.path

    def entry(self) -> dict[str, Any]:
        """The file as the summary lists it (:func:`file_entry`), from what was written (after ``close``)."""
        return {"name": self.path.name, "size": self._size, "sha256": self._digest.hexdigest()}


def write_csv(result: RunResult, path: Path) -> Path:
    """Write the time histories, whole or not at all; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text_whole(path, csv_text(result))


def csv_text(result: RunResult) -> str:
    """The time histories as :func:`write_csv` writes them, as text."""
    buffer = io.StringIO(newline="")
    CsvStream(Path(), buffer).write(result)
    return buffer.getvalue()


def summary(result: RunResult, description: str = "", ran: dict[str, Any] | None = None,
            files: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """The run in a few numbers: did it fall, how far did it lean, where did it end.

    ``ran``: what the run did, beside the scenario's description
    (:meth:`cosim.pictures.caption.Caption.as_dict`: its start speed, parameter set and the values set),
    kept as ``ran``.  Read from the result's running values: the rows need not be kept.  ``files``: the
    run's other files (:func:`file_entry`: name, size, SHA-256), kept as ``files``: the summary belongs
    to them, and to no other file of that name.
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
        **({"files": files} if files is not None else {}),
    }
    data = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in data.items()}
    # every column of the time histories: FMI type, unit, display unit, description (cosim.engine.columns)
    data["columns"] = [c.as_dict() for c in result.info]
    return data


def write_summary(result: RunResult, path: Path, description: str = "",
                  ran: dict[str, Any] | None = None, files: list[dict[str, Any]] | None = None) -> Path:
    """Write :func:`summary` as JSON, whole or not at all (:func:`write_whole`); returns ``path``."""
    text = json.dumps(summary(result, description, ran, files), indent=2) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text_whole(path, text)
