"""A sweep's results on disk: the table (CSV, one row per case), each case's series, and the plots.

* ``<sweep>.csv``: ``case``, the values each case set (axes, then ties),
  ``status``, ``message``, the metrics of :data:`cosim.sweep.METRICS`,
  ``wall_time`` and ``command`` (the command that runs the case alone).
  Empty cells where a metric does not apply.  The table is written as the
  cases finish (:class:`TableStream`: the header at once, then each row
  whole, in the order the cases finish), so that a sweep that is killed
  leaves the rows of every case it finished, a table that can be
  continued; when the sweep ends (completed, interrupted or failed) it is
  put in case order.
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

from .errors import ResultsError
from .plots import _title, pyplot, save
from .results import CsvLines, LineFile, write_text_whole
from .sweep import METRICS, Sweep

__all__ = ["TableStream", "columns", "plot_sweep", "speed_lines", "write_series", "write_table"]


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


class TableStream:
    """The table written as the cases finish: the header at once, then each row whole as it comes.

    Rows go to a :class:`~cosim.results.LineFile`: a killed sweep leaves
    complete rows only, and a full disk cuts the table back to its last
    complete row and raises :class:`~cosim.errors.ResultsError`.
    """

    def __init__(self, sweep: Sweep, path: Path) -> None:
        self.path = path
        self.names = columns(sweep)
        self._line = CsvLines(csv.QUOTE_MINIMAL)
        self._file = LineFile(path)
        self._file.write(self._line(self.names))

    def row(self, row: dict[str, Any]) -> None:
        """One finished case."""
        try:
            self._file.write(self._line([_cell(row.get(n)) for n in self.names]))
        except ResultsError:
            msg = (f"{self.path}: cannot write the row of case {row.get('case')} ({self._file.failure}); "
                   f"it holds the header and {self._file.lines - 1} complete rows")
            raise ResultsError(msg) from None

    def close(self) -> None:
        """Close the file."""
        self._file.close()


def write_table(sweep: Sweep, rows: list[dict[str, Any]], path: Path) -> Path:
    """Write the rows (in case order), whole or not at all; returns ``path``."""
    names, line = columns(sweep), CsvLines(csv.QUOTE_MINIMAL)
    text = "".join([line(names), *(line([_cell(row.get(n)) for n in names]) for row in rows)])
    return write_text_whole(path, text)


def write_series(row: dict[str, Any], folder: Path) -> Path | None:
    """A case's time series (if its row carries one) as ``case-<n>.csv``, whole; the file, else None."""
    if "series" not in row:
        return None
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"case-{row['case']}.csv"
    return write_text_whole(path, row["series"])


def _numbers(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    def number(v: Any) -> float:
        if isinstance(v, bool):
            return float(v)
        return float(v) if isinstance(v, (int, float)) and v is not None else math.nan
    return np.array([number(r.get(key)) for r in rows], dtype=float)


def speed_lines() -> list[tuple[str, float]]:
    """The linear weave and capsize speeds of the benchmark bicycle: ``[(label, speed), ...]``."""
    from bicycle import BenchmarkParameters, linear

    p = BenchmarkParameters.benchmark()
    return [(f"{label} speed {speed:.2f} m/s (linear)", speed)
            for label, speed in (("weave", linear.weave_speed(p)), ("capsize", linear.capsize_speed(p)))]


def _speed_lines(ax: Any, vertical: bool) -> None:
    """The linear weave and capsize speeds of the benchmark bicycle."""
    for (text, speed), style in zip(speed_lines(), ("--", ":")):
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
    save(fig, path, dpi=110)
    plt.close(fig)
    return path
