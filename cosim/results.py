"""Results of a run on disk: CSV time histories and a JSON summary.

The CSV follows the FMI cross-check conventions: a header of quoted names,
``"time"`` first, then ``"component.variable"`` columns, one row per
communication point, full double precision.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

from .master import RunResult

__all__ = ["summary", "write_csv", "write_summary"]


def write_csv(result: RunResult, path: Path) -> Path:
    """Write the time histories; returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n")
        writer.writerow(["time", *result.columns])
        for t, row in zip(result.times, result.rows):
            writer.writerow([float(t), *(float(v) for v in row)])
    return path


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
