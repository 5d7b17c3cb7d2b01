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
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["PREFIX", "new_folder", "remove_stale", "run_folder"]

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
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


def new_folder(tag: str = "") -> Path:
    """A new folder of this process, named so that :func:`remove_stale` finds it once the process is gone."""
    return Path(tempfile.mkdtemp(prefix=f"{PREFIX}{os.getpid()}-{tag + '-' if tag else ''}"))


@contextlib.contextmanager
def run_folder() -> Iterator[Path]:
    """A new run folder (stale ones removed first); removed when the block ends, however it ends."""
    remove_stale()
    folder = new_folder()
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
