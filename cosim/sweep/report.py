"""A sweep's results on disk: the table (CSV, one row per case), each case's series, and the plots.

* ``<sweep>.csv``: ``case``, the values each case set (axes, then ties),
  ``status``, ``message``, the metrics of :data:`cosim.sweep.file.METRICS`,
  ``wall_time`` and ``command`` (the command that runs the case alone).
  Empty cells where a metric does not apply.  The table is written as the
  cases finish (:class:`TableStream`: the header at once, then each row
  whole, in the order the cases finish), so that a sweep that is killed
  leaves the rows of every case it finished, a table that can be
  continued; when the sweep ends (completed, interrupted or failed) it is
  put in case order.
* ``<sweep>.parquet``: the same table as Parquet (:func:`write_table_parquet`),
  typed columns, each with its unit in the field's metadata (``unit``) and all
  of them in the schema's (``units``, JSON); written with the CSV in case
  order when the sweep ends.
* ``<sweep>/series-<n>.parquet`` with ``--keep-series``: the time histories
  of a batch of cases (``n`` the first of them), one row per case and
  communication point: ``case``, ``time``, then every recorded
  ``component.variable``, units as in the table (:class:`SeriesParts`).  Read
  them all with ``pandas.read_parquet("<sweep>/")``.
* ``<sweep>.png``: for two axes a heat map of the sweep's metric (grid
  axes) or a scatter coloured by it (random axes); for one axis a line plot
  of the metric and of max |roll|.  With ``lines = "weave-capsize"`` the
  linear weave and capsize speeds of the bicycle are drawn on the speed axis.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from bicycle import BenchmarkParameters, linear

from cosim.errors import CosimError, ResultsError
from cosim.pictures.caption import wrap
from cosim.pictures.plots import pyplot, save
from cosim.results.files import CsvLines, LineFile, write_text_whole, write_whole

from .file import METRICS, Sweep

# pyarrow and matplotlib are imported where a table or a picture is written (start-up time: a sweep that
# stops at bad input writes neither)

__all__ = ["METRIC_UNITS", "SIGNED", "SeriesParts", "TableStream", "columns", "numbers", "plot_sweep",
           "read_table_rows", "speed_lines", "write_table", "write_table_parquet"]

# the units of the metrics (cosim.sweep.file.METRICS; fell and recovered are true or false)
METRIC_UNITS = {"fall_time": "s", "max_abs_roll": "rad", "final_abs_roll": "rad", "final_lateral_error": "m",
                "settling_time": "s", "steer_torque_peak": "N.m", "steer_torque_rms": "N.m", "wall_time": "s"}
_BOOLEANS = ("fell", "recovered")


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

    Rows go to a :class:`~cosim.results.files.LineFile`: a killed sweep leaves
    complete rows only, and a full disk cuts the table back to its last
    complete row and raises :class:`~cosim.errors.ResultsError`.
    """

    def __init__(self, sweep: Sweep, path: Path, *, append: bool = False) -> None:
        self.path = path
        self.names = columns(sweep)
        self._line = CsvLines(csv.QUOTE_MINIMAL)
        self._file = LineFile(path, append=append)
        if append:  # --resume: the table read already (read_table_rows) holds the header and its rows
            with path.open(encoding="utf-8") as lines:
                self._file.lines = sum(1 for _ in lines)
        else:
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


def _schema(names: list[str], types: dict[str, Any], units: dict[str, str], meta: dict[str, str]) -> Any:
    """A pyarrow schema: each field its type and, where it has one, its unit; every unit in the metadata."""
    import pyarrow as pa

    fields = [pa.field(n, types[n], metadata={"unit": units[n]} if units.get(n) else None) for n in names]
    kept = {n: units[n] for n in names if units.get(n)}
    return pa.schema(fields, metadata={"units": json.dumps(kept), **meta})


def _arrow_type(values: list[Any]) -> Any:
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def write_table_parquet(sweep: Sweep, rows: list[dict[str, Any]], path: Path, units: dict[str, str]) -> Path:
    """The table as Parquet, whole or not at all (:func:`~cosim.results.files.write_whole`); returns ``path``.

    ``units``: ``component.variable`` -> unit, for the columns of the values the cases set.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = columns(sweep)
    data = {n: [row.get(n) for row in rows] for n in names}
    for n in names:  # every cell of a column of one type (a value given as text stays text)
        if _arrow_type(data[n]) == pa.string():
            data[n] = [None if v is None else str(v) for v in data[n]]
        elif _arrow_type(data[n]) == pa.float64():
            data[n] = [None if v is None else float(v) for v in data[n]]
    types = {n: _arrow_type(data[n]) for n in names}
    types["case"] = pa.int64()
    for n in ("status", "message", "command"):
        types[n] = pa.string()
    for n in METRICS:
        types[n] = pa.bool_() if n in _BOOLEANS else pa.float64()
    types["wall_time"] = pa.float64()
    schema = _schema(names, types, {**units, **METRIC_UNITS}, {"sweep": sweep.name})
    table = pa.Table.from_pydict(data, schema=schema)
    return write_whole(path, lambda file: pq.write_table(table, file))


class SeriesParts:
    """A sweep's series, written as Parquet parts of at least ``batch`` cases each, whole.

    ``add(row)`` takes a finished case's row with its ``series``
    (:func:`cosim.sweep.cases.series_of`) and returns the rows whose series are
    written, to be put in the table after their part is: so every row in the
    table has its series on disk (``--resume`` checks, :meth:`cases_in`).
    """

    def __init__(self, folder: Path, units: dict[str, str], batch: int = 64) -> None:
        self.folder = folder
        self.units = units
        self.batch = batch
        self.files: list[Path] = []
        self._rows: list[dict[str, Any]] = []

    def add(self, row: dict[str, Any]) -> list[dict[str, Any]]:
        """One finished row; the rows written with a part (empty until ``batch`` are buffered)."""
        if "series" not in row:
            return [row]
        self._rows.append(row)
        return self.flush() if len(self._rows) >= self.batch else []

    def flush(self) -> list[dict[str, Any]]:
        """Write the buffered series as one part; their rows (without the series)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows, self._rows = self._rows, []
        if not rows:
            return []
        names = ["case", "time", *rows[0]["series"]["columns"]]
        declared = rows[0]["series"].get("types") or ()  # the columns' FMI types (cases.series_of)
        parts = []
        for row in rows:
            series = row.pop("series")
            if series["columns"] != names[2:]:
                msg = f"case {row['case']} recorded other columns than case {rows[0]['case']}"
                raise ResultsError(msg)
            n = len(series["times"])
            parts.append(np.column_stack([np.full(n, float(row["case"])), series["times"],
                                          series["values"].reshape(n, len(names) - 2)]))
        data = np.concatenate(parts) if parts else np.zeros((0, len(names)))
        # each column typed as its variable (Boolean true/false, Integer int32), as in run --format parquet
        kinds = dict(zip(names[2:], declared))
        arrow = {"Boolean": pa.bool_(), "Integer": pa.int32()}
        types = dict.fromkeys(names, pa.float64()) | {"case": pa.int64()}
        types |= {n: arrow[k] for n, k in kinds.items() if k in arrow}
        schema = _schema(names, types, {"time": "s", **self.units}, {})
        arrays = [pa.array(data[:, 0].astype(np.int64))]
        for j, name in enumerate(names[1:], start=1):
            column = data[:, j]
            kind = kinds.get(name)
            if kind == "Boolean":
                column = column != 0.0
            elif kind == "Integer":
                column = column.astype(np.int32)
            arrays.append(pa.array(column, type=types[name]))
        table = pa.Table.from_arrays(arrays, schema=schema)
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"series-{min(r['case'] for r in rows)}.parquet"
        write_whole(path, lambda file: pq.write_table(table, file))
        self.files.append(path)
        return rows

    @staticmethod
    def cases_in(folder: Path) -> dict[Path, set[int]]:
        """The cases of each part in ``folder`` (read from their ``case`` columns)."""
        import pyarrow.parquet as pq

        out = {}
        for path in sorted(folder.glob("series-*.parquet")) if folder.is_dir() else ():
            try:
                out[path] = set(pq.read_table(path, columns=["case"]).column("case").to_pylist())
            except (OSError, ValueError):  # not a Parquet file (a part cut short): its cases again
                out[path] = set()
        return out


def _typed(name: str, text: str) -> Any:
    """A table cell read back: the value the row held (metrics and times typed, the rest text)."""
    if text == "":
        return None
    if name in _BOOLEANS:
        return text == "true"
    if name in METRICS or name == "wall_time":
        return float(text)
    return text


def read_table_rows(sweep: Sweep, path: Path) -> dict[int, dict[str, Any]]:
    """The rows of an earlier run's table of this sweep, by case (``--resume``).

    The table must be this sweep's: its header, and for each row the values
    its case sets, as the sweep makes them now.  A last line cut short (no
    newline) is dropped from the file, so its case runs again.

    Raises
    ------
    CosimError
        (exit status 2) No table there, or not this sweep's (one line saying what differs).
    """
    label = f"--resume: {path}"
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        msg = f"{label}: no table to continue (run the sweep without --resume first)"
        raise CosimError(msg) from None
    except (OSError, UnicodeDecodeError) as err:
        msg = f"{label}: cannot read it ({getattr(err, 'strerror', None) or err})"
        raise CosimError(msg) from None
    if text and not text.endswith("\n"):  # a row cut short: its case again
        text = text[:text.rfind("\n") + 1]
        with path.open("r+b") as f:
            f.truncate(len(text.encode("utf-8")))
    names = columns(sweep)
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if header != names:
        msg = f"{label}: not this sweep's table (its columns differ from {sweep.name}'s)"
        raise CosimError(msg)
    cases = {}
    wanted = {c.index: c for c in sweep.iter_cases()}  # at most MAX_CASES
    for line, cells in enumerate(reader, start=2):
        if len(cells) != len(names) or not cells[0].isdigit() or int(cells[0]) not in wanted:
            msg = f"{label}, line {line}: not a row of this sweep's cases"
            raise CosimError(msg)
        case = wanted[int(cells[0])]
        given = dict(zip(names, cells))
        for key, value in case.values.items():
            if key in given and given[key] != str(_cell(value)):
                msg = (f"{label}, line {line}: case {case.index} has {key} = {given[key]}, but the sweep "
                       f"gives it {_cell(value)} (the sweep file changed? give another --out)")
                raise CosimError(msg)
        if case.index in cases:
            continue
        row: dict[str, Any] = {"case": case.index, **case.values}
        row |= {n: _typed(n, given[n]) for n in ("status", "message", *METRICS, "wall_time", "command")}
        cases[case.index] = row
    return cases


def numbers(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    """A column of the rows as floats (a Boolean as 0 or 1; NaN where a row has no number)."""
    def number(v: Any) -> float:
        if isinstance(v, bool):
            return float(v)
        return float(v) if isinstance(v, (int, float)) and v is not None else math.nan
    return np.array([number(r.get(key)) for r in rows], dtype=float)


def speed_lines() -> list[tuple[str, float]]:
    """The linear weave and capsize speeds of the benchmark bicycle: ``[(label, speed), ...]``."""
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


SIGNED = ("final_lateral_error",)  # metrics with a sign: a diverging map about 0
# the two colours and names of a Boolean metric's map, for false then true
_TWO = {"fell": (("stayed up", "tab:green"), ("fell", "tab:red")),
        "recovered": (("did not recover", "tab:red"), ("recovered", "tab:green"))}


def label(key: str, units: dict[str, str] | None = None) -> str:
    """A table column as an axis names it: with its unit (``N.m`` shown ``N m``) where it has one."""
    unit = METRIC_UNITS.get(key) or (units or {}).get(key)
    return f"{key} [{unit.replace('.', ' ')}]" if unit else key


def plot_sweep(sweep: Sweep, rows: list[dict[str, Any]], path: Path,
               units: dict[str, str] | None = None) -> Path | None:
    """The sweep's picture (None for more than two axes or no rows).

    ``units``: ``component.variable`` -> unit (the FMUs' model descriptions), for the axes; the
    metrics' are :data:`METRIC_UNITS`.  A Boolean metric (``fell``, ``recovered``) is drawn in two
    colours with a two-entry colour bar, a signed one (:data:`SIGNED`) in a diverging map centred on
    0, any other in viridis; on the maps of metrics other than ``fell`` the fallen cases are marked x.
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize

    plt = pyplot()
    axes = list(sweep.axes)
    if not rows or len(axes) > 2:
        return None
    metric = sweep.metric
    width = 8.0
    fig, ax = plt.subplots(figsize=(width, 5.5))
    values = numbers(rows, metric)
    fell = numbers(rows, "fell") == 1.0
    marked = metric != "fell" and bool(fell.any())
    if len(axes) == 1:
        x = numbers(rows, axes[0])
        ax.plot(x, values, "o-", label=metric)
        if marked:
            ax.plot(x[fell], values[fell], "x", color="black", markersize=9, label="fell")
        ax.set_xlabel(label(axes[0], units))
        ax.set_ylabel(label(metric, units))
        if metric in _TWO:
            ax.set_yticks([0.0, 1.0], [name for name, _ in _TWO[metric]])
        if metric != "max_abs_roll":
            twin = ax.twinx()
            twin.plot(x, numbers(rows, "max_abs_roll"), "s--", color="tab:orange", label="max |roll|")
            twin.set_ylabel(label("max_abs_roll"))
        if sweep.lines and axes[0].endswith("speed_start"):
            _speed_lines(ax, vertical=True)
    else:
        x, y = numbers(rows, axes[0]), numbers(rows, axes[1])
        if metric in _TWO:
            colours: Any = ListedColormap([colour for _, colour in _TWO[metric]])
            norm: Any = BoundaryNorm([-0.5, 0.5, 1.5], 2)
        elif metric in SIGNED:
            reach = float(np.nanmax(np.abs(values))) if np.isfinite(values).any() else 1.0
            colours, norm = "RdBu_r", Normalize(-(reach or 1.0), reach or 1.0)
        else:
            colours, norm = "viridis", None
        gridded = all(v is not None for v in sweep.axes.values())
        if gridded:
            xs, ys = np.unique(x), np.unique(y)
            grid = np.full((len(ys), len(xs)), math.nan)
            for xi, yi, vi in zip(x, y, values):
                grid[np.searchsorted(ys, yi), np.searchsorted(xs, xi)] = vi
            mesh = ax.pcolormesh(xs, ys, grid, shading="nearest", cmap=colours, norm=norm)
            if len(xs) <= 12:  # the cases' own values at the cells' middles
                ax.set_xticks(xs, [f"{v:g}" for v in xs])
            if len(ys) <= 12:
                ax.set_yticks(ys, [f"{v:g}" for v in ys])
        else:
            mesh = ax.scatter(x, y, c=values, cmap=colours, norm=norm)
        if metric in _TWO:
            bar = fig.colorbar(mesh, ax=ax, ticks=[0.0, 1.0])
            bar.set_ticklabels([name for name, _ in _TWO[metric]])
        else:
            bar = fig.colorbar(mesh, ax=ax)
        bar.set_label(label(metric, units))
        if marked:
            ax.scatter(x[fell], y[fell], marker="x", color="black", s=40, label="fell", zorder=3)
        ax.set_xlabel(label(axes[0], units))
        ax.set_ylabel(label(axes[1], units))
        if sweep.lines:
            if axes[0].endswith("speed_start"):
                _speed_lines(ax, vertical=True)
            elif axes[1].endswith("speed_start"):
                _speed_lines(ax, vertical=False)
    if sweep.lines or marked:
        ax.legend(loc="upper right", fontsize="small")
    ax.set_title(wrap(sweep.description or sweep.name, int(width * 72 / (0.62 * 11))), fontsize=11)
    fig.tight_layout()
    save(fig, path, dpi=110)
    plt.close(fig)
    return path
