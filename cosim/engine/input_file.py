"""``--input-file``: a CSV of input values over time, as FMPy reads one.

The file's header names ``time`` first, then ``component.variable`` columns
of Real inputs that no connection drives (e.g. ``bicycle.steerTorque`` in a
run ``--without rider``); each row gives their values at its time.  Times
must not decrease; a time given twice is a jump (the second row holds from
then on).  Between rows a value is linear in time, before the first row it
is the first row's, after the last the last row's (FMPy's ``Input``).  A
co-simulation FMU takes an input at each communication point and holds it
over the step (this FMU cannot interpolate inputs), so the table becomes,
for the master, the value at each communication point
(:func:`sampled`): one of the scenario's piecewise-constant disturbances.
"""

from __future__ import annotations

import array
import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import ScenarioError

__all__ = ["InputTable", "read_input_file", "sampled"]

MAX_ROWS = 10_000_000  # rows of an input file


@dataclass(frozen=True)
class InputTable:
    """An input file, read: its label for messages, times and one column of values per input."""

    label: str
    times: np.ndarray
    columns: dict[str, np.ndarray]  # component.variable -> values at the times


def read_input_file(path: Path) -> InputTable:
    """Read and check an input file; every problem one line naming the file (and row and column).

    Raises
    ------
    ScenarioError
        (exit status 2) A missing or unreadable file, no ``time`` column first, a column name that
        is not ``component.variable``, a value that is not a finite number, decreasing times.
    """
    label = f"--input-file {path}"
    try:
        with path.open(newline="", encoding="utf-8") as f:
            return _read(csv.reader(f), label)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        msg = f"{label}: cannot be read ({getattr(err, 'strerror', None) or err})"
        raise ScenarioError(msg) from None


def _read(reader: Any, label: str) -> InputTable:
    """The table from the rows of ``reader``, each parsed as it is read (a long file is not kept as text)."""
    header: list[str] | None = None
    problems: list[str] = []
    values = array.array("d")
    lines = array.array("q")  # each row's line in the file
    rows = 0
    for line, row in enumerate(reader, start=1):
        if not any(field.strip() for field in row):
            continue
        if header is None:
            header = [h.strip() for h in row]
            problems += _header_problems(header, label)
            if problems:
                raise ScenarioError("\n".join(problems))
            continue
        rows += 1
        lines.append(line)
        if rows > MAX_ROWS:
            msg = f"{label}: more than the {MAX_ROWS} rows an input file may have"
            raise ScenarioError(msg)
        if len(row) != len(header):
            problems.append(f"{label}, line {line}: {len(row)} fields under a header of {len(header)}")
            values.extend([math.nan] * len(header))
        else:
            for j, text in enumerate(row):
                try:
                    value = float(text)
                except ValueError:
                    value = math.nan
                if not math.isfinite(value):
                    problems.append(f"{label}, line {line}, column {header[j]}: {text.strip()!r} is not a "
                                    "finite number")
                values.append(value)
        if len(problems) >= 20:
            break
    if header is None:
        msg = f"{label}: empty (expected a header: time, then component.variable columns)"
        raise ScenarioError(msg)
    if not rows:
        problems.append(f"{label}: no rows of values after the header")
    if problems:
        raise ScenarioError("\n".join(problems))
    data = np.frombuffer(values, dtype=float).reshape(rows, len(header))
    steps = np.diff(data[:, 0])
    if np.any(steps < 0):
        i = int(np.argmax(steps < 0)) + 1  # the row (from 0) whose time is before the one above
        msg = (f"{label}, line {lines[i]}: time {float(data[i, 0])!r} is before the line above's "
               f"({float(data[i - 1, 0])!r})")
        raise ScenarioError(msg)
    return InputTable(label, data[:, 0].copy(), {name: data[:, j].copy() for j, name in enumerate(header)
                                                 if j > 0})


def _header_problems(header: list[str], label: str) -> list[str]:
    problems = []
    if header[0] != "time":
        problems.append(f"{label}: the first column must be time, not {header[0]!r}")
    for name in header[1:]:
        component, dot, variable = name.partition(".")
        if not dot or not component or not variable:
            problems.append(f"{label}: column {name!r} is not component.variable (e.g. bicycle.steerTorque)")
    if len(set(header)) != len(header):
        problems.append(f"{label}: a column is named twice")
    if len(header) < 2:
        problems.append(f"{label}: no input column after time")
    return problems


def sampled(times: np.ndarray, values: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The table's value at each of ``points`` (linear between rows, held outside; a repeated time: a jump).

    At a time given twice (or more) the last of its rows counts: the value from then on.
    """
    right = np.searchsorted(times, points, side="right")  # rows at or before each point: right
    lo = np.clip(right - 1, 0, len(times) - 1)
    hi = np.clip(right, 0, len(times) - 1)
    t_lo, t_hi = times[lo], times[hi]
    span = t_hi - t_lo
    with np.errstate(invalid="ignore", divide="ignore"):
        weight = np.where(span > 0, (points - t_lo) / np.where(span > 0, span, 1.0), 0.0)
    weight = np.clip(weight, 0.0, 1.0)
    out = values[lo] + weight * (values[hi] - values[lo])
    out[points < times[0]] = values[0]
    out[points >= times[-1]] = values[-1]
    return out
