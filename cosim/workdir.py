"""One temporary folder per run, removed on every way out, and stale ones of killed runs removed.

Each run extracts its system package and FMUs into
``<tmp>/bicycle-cosim-<pid>-<random>/`` (``<tmp>``: :func:`tempfile.gettempdir`,
i.e. ``$TMPDIR`` or ``/tmp``).  :func:`run_folder` removes it when the run
ends, normally, by an error or by an interrupt.  A run that was killed
(SIGKILL, a crash) cannot; the next run removes such a folder, but only one
it can prove this program made (:func:`made_here`): a real folder (not a
symbolic link) of this user, holding the marker file ``MARKER`` that
:func:`new_folder` writes (a regular file of this user naming the pid of
the folder's name), whose process no longer runs.  Anything else with a
name like it (a folder of the user's, ``bicycle-cosim-2024-results``) is
left alone.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["MARKER", "PREFIX", "made_here", "new_folder", "remove_stale", "run_folder"]

PREFIX = "bicycle-cosim-"
MARKER = ".bicycle-cosim-folder"  # inside each folder new_folder makes: "pid <pid>\n"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    except OverflowError:  # no such pid can exist
        return False
    return True


def _marker_text(pid: int) -> str:
    return f"pid {pid}\n"


def made_here(folder: Path) -> int | None:
    """The pid of the process that made ``folder`` with :func:`new_folder` if the folder proves it, else None.

    The proof: ``folder`` is a directory (not a link to one) owned by this
    user, and holds ``MARKER``, a regular file owned by this user whose text
    names the pid that the folder's name carries.
    """
    pid_text = folder.name[len(PREFIX):].split("-", 1)[0] if folder.name.startswith(PREFIX) else ""
    if not pid_text.isdigit():
        return None
    try:
        own = os.lstat(folder)
        mark = os.lstat(folder / MARKER)
        if not (stat.S_ISDIR(own.st_mode) and stat.S_ISREG(mark.st_mode)
                and own.st_uid == mark.st_uid == os.getuid() and mark.st_size < 64):
            return None
        text = (folder / MARKER).read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError):
        return None
    return int(pid_text) if text == _marker_text(int(pid_text)) else None


def remove_stale(parent: str | Path | None = None) -> list[Path]:
    """Remove the folders :func:`new_folder` made for processes that no longer run; the folders removed."""
    parent = Path(parent or tempfile.gettempdir())
    removed = []
    for folder in parent.glob(f"{PREFIX}*-*"):
        pid = made_here(folder)
        if pid is not None and not _alive(pid):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


def new_folder(tag: str = "") -> Path:
    """A new folder of this process, marked so that :func:`remove_stale` can prove it made it."""
    folder = Path(tempfile.mkdtemp(prefix=f"{PREFIX}{os.getpid()}-{tag + '-' if tag else ''}"))
    (folder / MARKER).write_text(_marker_text(os.getpid()), encoding="ascii")
    return folder


@contextlib.contextmanager
def run_folder() -> Iterator[Path]:
    """A new run folder (stale ones removed first); removed when the block ends, however it ends."""
    remove_stale()
    folder = new_folder()
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
