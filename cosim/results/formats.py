"""A run's time histories in the other formats of ``--format``: Parquet and MAT.

Both carry what each column is (:mod:`cosim.engine.columns`), as the CSV's JSON
summary does:

- **Parquet** (pyarrow): ``time`` and one typed field per column (Real
  ``float64``, Integer ``int32``, Boolean ``bool``), each field's metadata its
  ``unit``, ``displayUnit``, ``type`` and ``description``; the schema's
  metadata ``units`` (JSON, column -> unit, as the sweep's Parquet files) and
  ``columns`` (the JSON summary's list).  ``pandas.read_parquet`` reads it.
- **MAT**: the result format of Dymola and OpenModelica (MATLAB v4,
  ``Aclass = Atrajectory 1.1 binTrans``, written with ``scipy.io.savemat``),
  which Modelica tools, DyMat and OMPython read: ``name``, ``description``
  (``description [unit|displayUnit]``, or ``[unit]``, as Dymola writes
  them), ``dataInfo``, ``data_1`` (time at start and end) and ``data_2``
  (every row: time first, then the columns; Booleans 0 or 1).

Each file is written whole or not at all (:func:`cosim.results.files.write_whole`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cosim.engine.columns import ColumnInfo, column_info
from cosim.errors import CosimError

from .files import write_whole

if TYPE_CHECKING:
    from cosim.engine.result import RunResult

# pyarrow and scipy.io are imported where a file of theirs is written (start-up time: most runs write CSV)

__all__ = ["FORMATS", "mat_problems", "parse_formats", "write_mat", "write_parquet"]

FORMATS = ("csv", "parquet", "mat")  # --format: the time histories' files, <scenario>.<format>


def parse_formats(items: list[str] | tuple[str, ...] | None) -> tuple[str, ...]:
    """``["csv,parquet", "mat"]`` -> ``("csv", "parquet", "mat")`` (default: csv); one line for an unknown."""
    chosen: list[str] = []
    for item in items or ("csv",):
        for name in item.split(","):
            name = name.strip().lower()  # noqa: PLW2901 - the cleaned name
            if name not in FORMATS:
                msg = f"--format {name!r}: not a results format (formats: {', '.join(FORMATS)})"
                raise CosimError(msg)
            if name not in chosen:
                chosen.append(name)
    return tuple(chosen)


def _table(result: RunResult, columns: list[str] | None) -> tuple[list[ColumnInfo], np.ndarray]:
    """The columns' info (time first) and the rows (time first), of ``columns`` (None: every column)."""
    info = result.info or column_info({}, result.columns)
    values = result.values if result.n_rows else np.zeros((0, len(result.columns)))
    data = np.column_stack([np.asarray(result.times, dtype=float), values]) if len(values) else \
        np.zeros((0, 1 + len(result.columns)))
    if columns is not None:
        keep = [0, *(1 + result.columns.index(c) for c in columns)]
        info, data = [info[j] for j in keep], data[:, keep]
    return info, data + 0.0  # + 0.0: no -0.0


def write_parquet(result: RunResult, path: Path, columns: list[str] | None = None) -> Path:
    """Write the time histories as Parquet (see the module docstring); returns ``path``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    info, data = _table(result, columns)
    arrow = {"Real": pa.float64(), "Integer": pa.int32(), "Boolean": pa.bool_()}
    arrays, fields = [], []
    for j, c in enumerate(info):
        kind = arrow.get(c.type, pa.float64())
        column = data[:, j]
        if c.type in ("Integer", "Boolean"):
            column = column.astype(np.int32) if c.type == "Integer" else column != 0.0
        arrays.append(pa.array(column, type=kind))
        meta = {"unit": c.unit, "displayUnit": c.display_unit, "type": c.type, "description": c.description}
        fields.append(pa.field(c.name, kind, metadata={k: v for k, v in meta.items() if v}))
    units = {c.name: c.unit for c in info if c.unit}
    schema = pa.schema(fields, metadata={"units": json.dumps(units),
                                         "columns": json.dumps([c.as_dict() for c in info]),
                                         "scenario": result.name})
    table = pa.Table.from_arrays(arrays, schema=schema)
    return write_whole(path, lambda file: pq.write_table(table, file))


def mat_problems(names: list[str]) -> list[str]:
    """Why a MAT file cannot hold the columns ``names`` (one line per column), before the run.

    Dymola's format holds each name as 8-bit characters (MATLAB v4), which scipy writes in Latin-1;
    a name beyond it (``日本``, ``🚲``) cannot be written as given.
    """
    problems = []
    for name in names:
        try:
            name.encode("latin-1")
        except UnicodeEncodeError as err:
            problems.append(f"--format mat: column {name!r}: {name[err.start]!r} is not a Latin-1 character, "
                            "and a MAT result file holds its names in Latin-1 only (leave the column out "
                            "with --outputs, or write it as csv or parquet)")
    return problems


def _latin1(text: str) -> str:
    """A description as a MAT file can hold it: what is beyond Latin-1 as '?'."""
    return text.encode("latin-1", "replace").decode("latin-1")


def _char_matrix(texts: list[str]) -> np.ndarray:
    """The transposed character matrix of ``binTrans`` files: one column per text, padded with blanks."""
    width = max(1, *(len(t) for t in texts))
    padded = [t.ljust(width) for t in texts]
    return np.array(["".join(p[i] for p in padded) for i in range(width)])


def _mat_description(c: ColumnInfo) -> str:
    if not c.unit:
        return c.description
    unit = c.unit if c.display_unit in ("", c.unit) else f"{c.unit}|{c.display_unit}"
    return f"{c.description} [{unit}]".strip()


def write_mat(result: RunResult, path: Path, columns: list[str] | None = None) -> Path:
    """Write the time histories in Dymola's MAT result format (see the module docstring); returns ``path``."""
    import scipy.io

    info, data = _table(result, columns)
    if not len(data):
        msg = f"{path}: no rows to write"
        raise CosimError(msg)
    problems = mat_problems([c.name for c in info])
    if problems:
        raise CosimError("\n".join(problems))
    n = len(info)
    data_info = np.zeros((4, n), dtype=np.int32)
    data_info[:, 0] = (0, 1, 0, -1)  # time: the abscissa
    for j in range(1, n):
        data_info[:, j] = (2, j + 1, 0, -1)  # data_2, row j + 1 (1-based; time row 1), linear, none outside
    content = {
        "Aclass": np.array(["Atrajectory", "1.1        ", "           ", "binTrans   "]),
        "name": _char_matrix([c.name for c in info]),
        "description": _char_matrix([_latin1(_mat_description(c)) for c in info]),
        "dataInfo": data_info,
        "data_1": np.array([[data[0, 0], data[-1, 0]]]),
        "data_2": np.ascontiguousarray(data.T),
    }
    return write_whole(path, lambda file: scipy.io.savemat(file, content, format="4"))
