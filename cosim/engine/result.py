"""What a run recorded and how it ended (:class:`RunResult`): what results files and pictures read."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.errors import CosimError

from .columns import ColumnInfo

__all__ = ["RunResult"]


@dataclass
class RunResult:
    """Recorded time histories and how the run ended.

    Every row recorded (:meth:`record`) updates the running values the
    summary reads (:attr:`n_rows`, :attr:`first_time`, :attr:`last_time`,
    :meth:`final`, :meth:`peak`); the rows themselves are kept only where
    :attr:`kept` (a run whose rows go only to a streamed CSV keeps none: its
    memory does not grow with its length).
    """

    name: str
    algorithm: str
    step: float
    times: list[float] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)
    columns: list[str] = field(default_factory=list)  # "component.variable"
    status: str = "completed"  # completed | terminated | discarded | interrupted | error
    last_step: float | None = None  # a last, shorter step to end exactly at the stop time
    message: str = ""
    fell: bool = False
    fall_time: float | None = None
    wall_time: float = 0.0
    step_time: float = 0.0  # of wall_time, the stepping (after initialization)
    log: list[tuple[str, str, str]] = field(default_factory=list)  # (component, status, text)
    # time, then each column: its type, unit, display unit, description (cosim.engine.columns)
    info: list[ColumnInfo] = field(default_factory=list, repr=False, compare=False)
    # the rows recorded as numpy arrays of rows, in order, in `blocks` instead of in `rows` (a sweep's cases:
    # simulate(..., as_array=True))
    as_array: bool = field(default=False, repr=False, compare=False)
    blocks: list[np.ndarray] = field(default_factory=list, repr=False, compare=False)
    kept: bool = field(default=True, repr=False, compare=False)  # the rows kept in times and rows/blocks
    # the running values: rows recorded, the first and last times, the last row, each column's max |value|
    n_rows: int = field(default=0, repr=False, compare=False)
    first_time: float | None = field(default=None, repr=False, compare=False)
    last_time: float | None = field(default=None, repr=False, compare=False)
    last_row: list[float] = field(default_factory=list, repr=False, compare=False)
    peaks: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.times:  # made with its rows (a sweep's case read back, a test): their running values
            self._run_on(self.times, self.values)

    def record(self, times: list[float], rows: list[list[float]] | np.ndarray) -> None:
        """Rows recorded at ``times``: the running values brought up to date; kept where :attr:`kept`."""
        if not len(times):
            return
        block = self._run_on(times, rows)
        if not self.kept:
            return
        self.times += times
        if self.as_array:
            self.blocks.append(block)
        else:
            self.rows += rows

    def _run_on(self, times: list[float], rows: list[list[float]] | np.ndarray) -> np.ndarray:
        """The running values brought up to date with ``rows``; the rows as an array."""
        block = np.asarray(rows, dtype=float).reshape(len(times), len(self.columns))
        peaks = np.abs(block).max(axis=0)
        self.peaks = peaks if self.peaks is None else np.maximum(self.peaks, peaks)  # a NaN stays
        if self.first_time is None:
            self.first_time = float(times[0])
        self.last_time = float(times[-1])
        self.last_row = block[-1].tolist()
        self.n_rows += len(times)
        return block

    def drop_rows(self) -> None:
        """Keep no rows any more (the running values stay)."""
        self.kept = False
        self.times, self.rows, self.blocks = [], [], []

    def final(self, column: str) -> float | None:
        """The last recorded value of ``column`` (None: no such column, or no row)."""
        return self.last_row[self.columns.index(column)] if column in self.columns and self.n_rows else None

    def peak(self, column: str) -> float | None:
        """The largest magnitude ``column`` took (None: no such column, or no row)."""
        if column not in self.columns or self.peaks is None:
            return None
        return float(self.peaks[self.columns.index(column)])

    @property
    def values(self) -> np.ndarray:
        """Every recorded row, as one array (rows x columns)."""
        self._check_kept()
        if self.blocks:
            return np.concatenate(self.blocks) if len(self.blocks) > 1 else self.blocks[0]
        return np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.columns))

    def series(self, column: str) -> np.ndarray:
        """One recorded variable over time."""
        self._check_kept()
        try:
            j = self.columns.index(column)
        except ValueError:
            msg = f"no recorded variable {column!r}"
            raise CosimError(msg) from None
        if self.blocks:
            return np.array(self.values[:, j], dtype=float)
        return np.array([row[j] for row in self.rows], dtype=float)

    @property
    def t(self) -> np.ndarray:
        """Recorded times."""
        self._check_kept()
        return np.array(self.times, dtype=float)

    def _check_kept(self) -> None:
        if not self.kept and self.n_rows:
            msg = (f"{self.name}: the run's rows were not kept (its CSV has them; "
                   "run_scenario(keep_rows=True) keeps them in the result)")
            raise CosimError(msg)
