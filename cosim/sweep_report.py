"""A sweep's results on disk: the table (CSV, one row per case), each case's series, and the plots.

* ``<sweep>.csv``: ``case``, the values each case set (axes, then ties),
  ``status``, ``message``, the metrics of :data:`cosim.sweep.METRICS`,
  ``wall_time`` and ``command`` (the command that runs the case alone).
  Empty cells where a metric does not apply.
* ``<sweep>/case-<n>.csv`` with ``--keep-series``: the time histories, as
  ``run`` writes them.
* ``<sweep>.png``: for two axes a heat map of the sweep's metric (grid
  axes) or a scatter coloured by it (random axes); for one axis a line plot
  of the metric and of max |roll|.  With ``lines = "weave-capsize"`` the
  linear weave and capsize speeds of the bicycle are drawn on the speed axis.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from .plots import _title, pyplot
from .sweep import METRICS, Sweep

__all__ = ["columns", "plot_sweep", "write_series", "write_table"]


def columns(sweep: Sweep) -> list[str]:
    """The table's columns in order."""
    return ["case", *sweep.axes, *sweep.ties, "status", "message", *METRICS, "wall_time", "command"]


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # every digit: the table reads back to the same numbers
    return value


def write_table(sweep: Sweep, rows: list[dict[str, Any]], path: Path) -> Path:
    """Write the rows (in case order); returns ``path``."""
    names = columns(sweep)
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(names)
        for row in rows:
            writer.writerow([_cell(row.get(n)) for n in names])
    return path


def write_series(rows: list[dict[str, Any]], folder: Path) -> list[Path]:
    """Each case's time series (rows that carry one) as ``case-<n>.csv``."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for row in rows:
        if "series" in row:
            path = folder / f"case-{row['case']}.csv"
            path.write_text(row["series"], encoding="utf-8")
            written.append(path)
    return written


def _numbers(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    def number(v: Any) -> float:
        if isinstance(v, bool):
            return float(v)
        return float(v) if isinstance(v, (int, float)) and v is not None else math.nan
    return np.array([number(r.get(key)) for r in rows], dtype=float)


def _speed_lines(ax: Any, vertical: bool) -> None:
    """The linear weave and capsize speeds of the benchmark bicycle."""
    from bicycle import BenchmarkParameters, linear

    p = BenchmarkParameters.benchmark()
    for label, speed, style in (("weave", linear.weave_speed(p), "--"),
                                ("capsize", linear.capsize_speed(p), ":")):
        text = f"{label} speed {speed:.2f} m/s (linear)"
        if vertical:
            ax.axvline(speed, color="black", linestyle=style, label=text)
        else:
            ax.axhline(speed, color="black", linestyle=style, label=text)


def plot_sweep(sweep: Sweep, rows: list[dict[str, Any]], path: Path) -> Path | None:
    """The sweep's picture (None for more than two axes or no rows)."""
    plt = pyplot()
    axes = list(sweep.axes)
    if not rows or len(axes) > 2:
        return None
    metric = sweep.metric
    fig, ax = plt.subplots(figsize=(8, 5.5))
    values = _numbers(rows, metric)
    if len(axes) == 1:
        x = _numbers(rows, axes[0])
        ax.plot(x, values, "o-", label=metric)
        ax.set_xlabel(axes[0])
        ax.set_ylabel(metric)
        if metric != "max_abs_roll":
            twin = ax.twinx()
            twin.plot(x, _numbers(rows, "max_abs_roll"), "s--", color="tab:orange", label="max |roll|")
            twin.set_ylabel("max |roll| [rad]")
        if sweep.lines and axes[0].endswith("speed_start"):
            _speed_lines(ax, vertical=True)
    else:
        x, y = _numbers(rows, axes[0]), _numbers(rows, axes[1])
        gridded = all(v is not None for v in sweep.axes.values())
        if gridded:
            xs, ys = np.unique(x), np.unique(y)
            grid = np.full((len(ys), len(xs)), math.nan)
            for xi, yi, vi in zip(x, y, values):
                grid[np.searchsorted(ys, yi), np.searchsorted(xs, xi)] = vi
            colours = "RdYlGn_r" if metric == "fell" else "viridis"
            mesh = ax.pcolormesh(xs, ys, grid, shading="nearest", cmap=colours)
        else:
            mesh = ax.scatter(x, y, c=values, cmap="viridis")
        bar = fig.colorbar(mesh, ax=ax)
        bar.set_label("fell (1) or stayed up (0)" if metric == "fell" else metric)
        ax.set_xlabel(axes[0])
        ax.set_ylabel(axes[1])
        if sweep.lines:
            if axes[0].endswith("speed_start"):
                _speed_lines(ax, vertical=True)
            elif axes[1].endswith("speed_start"):
                _speed_lines(ax, vertical=False)
    if sweep.lines:
        ax.legend(loc="upper right", fontsize="small")
    ax.set_title(_title(sweep.description or sweep.name))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
