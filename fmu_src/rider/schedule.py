"""What the gain table needs before any solving, without numpy: its inputs checked, its refusals worded.

Shared by ``lqr.GainSchedule`` (numpy) and ``native.NativeRider`` (the table
in C), so that both refuse the same inputs with the same messages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ["Matrices", "NoStabilizingGainError", "NoSteadyTurnError", "ScheduleError", "checked_canonical",
           "coupling_problem", "grid_problem", "no_turn_speed"]


class ScheduleError(ValueError):
    """No gain table can be made; the message says why."""


class NoSteadyTurnError(ScheduleError):
    """The linearized bicycle has no steady turn at a grid speed (steer does not hold a lean there)."""


class NoStabilizingGainError(ScheduleError):
    """The Riccati equation has no stabilizing solution at a grid speed."""

# M, C1, K0, K2: each a 2 x 2 tuple of rows of floats
Matrices = tuple[tuple[tuple[float, float], tuple[float, float]], ...]


def checked_canonical(canonical: Sequence[Any]) -> Matrices:
    """The canonical matrices as tuples of floats.

    Raises
    ------
    ValueError
        If they are not four finite 2 x 2 matrices, or M is not positive definite.
    """
    try:
        mats = tuple(tuple(tuple(float(x) for x in row) for row in m) for m in canonical)
    except (TypeError, ValueError):
        mats = ()
    if len(mats) != 4 or any(len(m) != 2 or any(len(row) != 2 for row in m) for m in mats) or \
            not all(math.isfinite(x) for m in mats for row in m for x in row):
        msg = "canonical must be four finite 2 x 2 matrices (M, C1, K0, K2)"
        raise ValueError(msg)
    (m00, m01), (m10, m11) = mats[0]
    if m00 * m11 - m01 * m10 <= 0.0 or m00 <= 0.0:
        msg = "canonical: the mass matrix M must be positive definite"
        raise ValueError(msg)
    return mats  # type: ignore[return-value]


def grid_problem(speeds: Sequence[float]) -> str:
    """Why ``speeds`` is no speed grid ('' if it is one)."""
    if len(speeds) < 2 or any(not b > a for a, b in zip(speeds, speeds[1:])):  # noqa: RUF007 - 3.9 has no pairwise
        return "the speed grid must hold at least two increasing speeds"
    return ""


def coupling_problem(canonical: Sequence[Any], g: float, speeds: Sequence[float]) -> str:
    """Why there is no steady turn somewhere in the grid ('' if there is one at every grid speed).

    The static steer -> roll coupling g K0[0,1] + v^2 K2[0,1] must keep its
    sign over the grid: where it changes sign, steer does not hold a lean.
    """
    k0, k2 = float(canonical[2][0][1]), float(canonical[3][0][1])
    coupling = [g * k0 + v * v * k2 for v in speeds]
    if all(c > 0.0 for c in coupling) or all(c < 0.0 for c in coupling):
        return ""
    v0 = no_turn_speed(canonical, g)
    where = f"about {v0:.4g} m/s" if math.isfinite(v0) else "some speed"
    return (f"the linear model has no steady turn at {where}, within the speed grid "
            f"[{float(speeds[0])!r}, {float(speeds[-1])!r}] m/s (steer does not hold a lean there)")


def no_turn_speed(canonical: Sequence[Any], g: float) -> float:
    """The speed at which the linearized bicycle has no steady turn (nan where there is none)."""
    k0, k2 = float(canonical[2][0][1]), float(canonical[3][0][1])
    ratio = -g * k0 / k2 if k2 != 0.0 else math.inf
    return math.sqrt(ratio) if 0.0 < ratio < math.inf else math.nan
