"""The communication points of a run, as exact decimals, and where a disturbance switches between them."""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from decimal import Decimal

from .native import EXACT
from .scenario import Disturbance

__all__ = ["Clock", "communication_points"]


def communication_points(start: float, stop: float, h: float) -> tuple[int, float | None]:
    """``(n, last)``: ``n`` full steps to ``start + n h``, then a shorter ``last`` one to ``stop``, or None.

    The points are ``start + k h``, computed, not accumulated; a stop time
    within 1e-9 steps of a point is that point.
    """
    ratio = (stop - start) / h
    n = round(ratio)
    if abs(ratio - n) <= 1e-9 * max(1.0, ratio):
        return n, None
    n = math.floor(ratio)
    return n, stop - float(Decimal(repr(start)) + n * Decimal(repr(h)))


class Clock:
    """The communication points by their number ``k``.

    ``t_k`` is the decimal ``start + k h`` of the numbers as given (their
    shortest decimal forms), rounded once to the nearest double: with a step
    of 0.1, the points are 0.1, 0.2, 0.3, ..., never 0.30000000000000004.
    """

    def __init__(self, start: float, h: float) -> None:
        # start = s / scale and h = q / scale exactly (integers, scale a power of ten), so that t_k =
        # (s + k q) / scale: Python's integer division is correctly rounded, as float(Decimal) is
        d_start, d_h = Decimal(repr(start)), Decimal(repr(h))
        places = max(0, -int(d_start.as_tuple().exponent), -int(d_h.as_tuple().exponent))
        self.scale = 10**places
        self.s, self.q = int(d_start.scaleb(places)), int(d_h.scaleb(places))

    def t(self, k: int) -> float:
        """``t_k``, rounded once."""
        return (self.s + k * self.q) / self.scale

    def exact_in_doubles(self, n: int) -> bool:
        """Whether the integers of ``t_0 .. t_n`` are doubles exactly (so C rounds ``t_k`` as Python does)."""
        return self.scale < EXACT and max(abs(self.s), abs(self.s + n * self.q)) < EXACT

    def next_switch(self, k: int, n: int, disturbances: Sequence[Disturbance]) -> int | None:
        """The first ``j`` in ``(k, n]`` where a disturbance takes a new time of its table, or None.

        Until then every disturbance keeps its value at ``t_k`` (``Disturbance.value`` is piecewise
        constant: a time ``ti`` counts from the first ``t_j`` with ``ti <= t_j + 1e-9``).
        """
        t_k = self.t(k) + 1e-9
        first = None
        for d in disturbances:
            later = bisect.bisect_right(d.times, t_k)  # the first time of the table after t_k
            for ti in d.times[later:later + 1]:
                low, high = k + 1, n + 1  # bisect: the least j with ti <= t_j + 1e-9 (n + 1: none)
                while low < high:
                    mid = (low + high) // 2
                    if ti <= self.t(mid) + 1e-9:
                        high = mid
                    else:
                        low = mid + 1
                if low <= n and (first is None or low < first):
                    first = low
                break  # the later times of this table come later still
        return first
