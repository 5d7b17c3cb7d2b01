"""The three fall events as one event function for scipy's ``solve_ivp`` (docs/falls.md), written anew."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from bicycle.eom import PitchError, Whipple
from bicycle.simulator import SINGULARITY_LIMIT, STEER_LIMIT


def fall_event(wh: Whipple, roll_limit: float) -> Callable[[float, Sequence[float]], float]:
    """The least of rollLimit - |roll|, pi/2 - |steer| and the singularity measure less its limit; terminal."""
    def event(_t: float, y: Sequence[float]) -> float:
        g = min(roll_limit - abs(y[3]), STEER_LIMIT - abs(y[4]))
        try:
            return min(g, wh.singularity_measure(y[3], y[4]) - SINGULARITY_LIMIT)
        except PitchError:
            return g
    event.terminal = True
    return event
