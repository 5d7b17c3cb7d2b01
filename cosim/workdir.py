"""One temporary folder per run, removed on every way out, and stale ones of killed runs removed.

Each run extracts its system package and FMUs into
``<tmp>/bicycle-cosim-<pid>-<random>/`` (``<tmp>``: :func:`tempfile.gettempdir`,
i.e. ``$TMPDIR`` or ``/tmp``).  :func:`run_folder` removes it when the run
ends, normally, by an error or by an interrupt.  A run that was killed
(SIGKILL, a crash) cannot; the next run removes every such folder whose
process no longer exists.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .archive import remove

__all__ = ["PREFIX", "remove_stale", "run_folder"]

PREFIX = "bicycle-cosim-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale(parent: str | Path | None = None) -> list[Path]:
    """Remove the run folders of processes that no longer exist; the folders removed."""
    parent = Path(parent or tempfile.gettempdir())
    removed = []
    for folder in parent.glob(f"{PREFIX}*-*"):
        pid_text = folder.name[len(PREFIX):].split("-", 1)[0]
        if folder.is_dir() and pid_text.isdigit() and not _alive(int(pid_text)):
            remove(folder)
            removed.append(folder)
    return removed


@contextlib.contextmanager
def run_folder() -> Iterator[Path]:
    """A new run folder (stale ones removed first); removed when the block ends, however it ends."""
    remove_stale()
    folder = Path(tempfile.mkdtemp(prefix=f"{PREFIX}{os.getpid()}-"))
    try:
        yield folder
    finally:
        remove(folder)
