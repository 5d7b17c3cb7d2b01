"""The process that appends a table's lines to its file (:class:`cosim.results.files.LineFile`).

A ``write`` into a regular file is copied into it page by page, and a SIGKILL that reaches the writer
between two pages (the kernel throttling it while dirty pages are written back) ends the write there:
the file then ends inside a line.  No order of writes avoids it in the process that is killed, so the
lines are written here, in a process of its own session that a kill of the run or of its process group
does not reach.  The run sends whole lines over a pipe; this process appends only whole lines (a line
cut short, by a kill while it was sent, is dropped) and ends when the pipe ends or the run is gone.

``python -I -S line_writer.py DATA STATUS FILE PARENT``: ``DATA`` the pipe's read end, ``STATUS`` where
the outcome is told (``done LINES SIZE`` or ``failed LINES SIZE ERRNO TEXT``: the lines and bytes
appended), ``FILE`` the file open for writing at its end, ``PARENT`` the run's pid.  Standard library
only: it runs without the project's packages (``-S``: no site, so it starts in a few milliseconds).
"""

from __future__ import annotations

import os
import select
import sys

__all__ = ["append_all", "run"]

CHUNK = 1 << 20  # bytes read from the pipe at a time, at most
WAIT = 0.5  # s between two looks at whether the run is still there, while the pipe is quiet


def append_all(fd: int, data: bytes | bytearray) -> tuple[int, OSError | None]:
    """Write all of ``data`` (again for what a short write left); (bytes written, the error or None)."""
    view = memoryview(data)
    done = 0
    while done < len(view):
        try:
            written = os.write(fd, view[done:])
        except OSError as err:
            return done, err
        if written <= 0:
            return done, OSError(28, os.strerror(28))
        done += written
    return done, None


def run(data_fd: int, status_fd: int, file_fd: int, parent: int) -> int:
    """Append the whole lines that come over ``data_fd`` to ``file_fd`` until the pipe ends; tell how."""
    size = os.lseek(file_fd, 0, os.SEEK_END)
    lines = 0
    pending = bytearray()
    while True:
        ready, _, _ = select.select([data_fd], [], [], WAIT)
        if not ready:
            if os.getppid() != parent:  # the run is gone, though another process keeps the pipe open
                break
            continue
        chunk = os.read(data_fd, CHUNK)
        if not chunk:
            break
        pending += chunk
        end = pending.rfind(b"\n") + 1
        if not end:
            continue
        written, err = append_all(file_fd, pending[:end])
        if err is not None:  # a full disk: back to the last whole line, and no more
            keep = pending.rfind(b"\n", 0, written) + 1
            os.ftruncate(file_fd, size + keep)
            lines += pending.count(b"\n", 0, keep)
            text = (err.strerror or str(err)).replace("\n", " ")
            os.write(status_fd, f"failed {lines} {size + keep} {err.errno or 0} {text}\n".encode())
            return 1
        size += end
        lines += pending.count(b"\n", 0, end)
        del pending[:end]
    os.write(status_fd, f"done {lines} {size}\n".encode())
    return 0


if __name__ == "__main__":
    sys.exit(run(*(int(a) for a in sys.argv[1:5])))
