"""Results of a run on disk: CSV time histories and a JSON summary.

The CSV follows the FMI cross-check conventions: a header of quoted names,
``"time"`` first, then ``"component.variable"`` columns, one row per
communication point, full double precision.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, TextIO

from .errors import CosimError
from .master import RunResult

__all__ = ["CsvStream", "check_folder", "csv_text", "summary", "write_csv", "write_summary"]


def check_folder(folder: str | Path) -> Path:
    """Create the results folder and check that a file can be written in it; one-line error if not."""
    folder = Path(folder)
    label = f"--out {folder}"
    if folder.exists() and not folder.is_dir():
        msg = f"{label}: exists and is not a folder"
        raise CosimError(msg)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-check-") as probe:
            probe.write(b"x")
            probe.flush()
            os.fsync(probe.fileno())
    except OSError as err:
        msg = f"{label}: cannot write results there ({err.strerror or err})"
        raise CosimError(msg) from None
    return folder


class CsvStream:
    """The CSV written as the run goes: each row is flushed at its communication point.

    A killed run leaves a valid file of complete rows up to the last
    communication point reached (the flush interval is one communication
    step).  ``close`` ends the file.
    """

    def __init__(self, path: Path, file: TextIO | None = None) -> None:
        self.path = path
        self._file = path.open("w", newline="", encoding="utf-8") if file is None else file
        self._writer = csv.writer(self._file, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")

    def header(self, columns: list[str]) -> None:
        """The header row: ``"time"``, then the columns."""
        self._writer.writerow(["time", *columns])
        self._file.flush()

    def row(self, t: float, values: list[float]) -> None:
        """One communication point."""
        self._writer.writerow([float(t), *(float(v) for v in values)])
        self._file.flush()

    def write(self, result: RunResult) -> None:
        """A whole run's header and rows."""
        self.header(result.columns)
        for t, values in zip(result.times, result.rows):
            self.row(t, values)

    def close(self) -> Path:
        """Close the file; returns its path."""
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


def _last(result: RunResult, column: str) -> float | None:
    return float(result.series(column)[-1]) if column in result.columns and result.rows else None


def summary(result: RunResult, description: str = "") -> dict[str, Any]:
    """The run in a few numbers: did it fall, how far did it lean, where did it end."""
    roll = result.series("bicycle.roll") if "bicycle.roll" in result.columns else None
    max_roll = float(abs(roll).max()) if roll is not None and len(roll) else None
    data: dict[str, Any] = {
        "scenario": result.name,
        "description": description,
        "algorithm": result.algorithm,
        "step": result.step,
        "start_time": result.times[0] if result.times else None,
        "end_time": result.times[-1] if result.times else None,
        "status": result.status,
        "message": result.message,
        "last_step": result.last_step,  # None: every step was the full step
        "fell": result.fell,
        "fall_time": result.fall_time,
        "max_abs_roll": max_roll,
        "final_position": [_last(result, "bicycle.x"), _last(result, "bicycle.y")],
        "final_yaw": _last(result, "bicycle.yaw"),
        "final_speed": _last(result, "bicycle.speed"),
        "communication_steps": max(0, len(result.times) - 1),
        "wall_time": result.wall_time,
        "warnings": list(dict.fromkeys(f"{c}: {text}" for c, status, text in result.log
                                       if status != "ok")),  # each once, in order
    }
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in data.items()}


def write_summary(result: RunResult, path: Path, description: str = "") -> Path:
    """Write :func:`summary` as JSON; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary(result, description), indent=2) + "\n", encoding="utf-8")
    return path
