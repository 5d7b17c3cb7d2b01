"""What a run recorded and how it ended (:class:`RunResult`): what results files and pictures read."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.errors import CosimError

from .columns import ColumnInfo

__all__ = ["RunResult"]


@dataclass
class RunResult:
    """Recorded time histories and how the run ended."""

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

    @property
    def n_rows(self) -> int:
        """How many rows were recorded (in ``rows`` or in ``blocks``)."""
        return len(self.rows) + sum(len(b) for b in self.blocks)

    @property
    def values(self) -> np.ndarray:
        """Every recorded row, as one array (rows x columns)."""
        if self.blocks:
            return np.concatenate(self.blocks) if len(self.blocks) > 1 else self.blocks[0]
        return np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.columns))

    def series(self, column: str) -> np.ndarray:
        """One recorded variable over time."""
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
        return np.array(self.times, dtype=float)
