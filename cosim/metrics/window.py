"""The metric window: the last whole periods of the base motion that start at or after the settling time.

One rule for the reference evaluation (the record's times, :func:`metric_window`) and the streamed one (times known
only as ``t0 + k H`` before the run, :func:`planned_window`); one dict for summary.json (:meth:`Window.as_dict`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Window", "metric_window", "planned_window"]


@dataclass(frozen=True)
class Window:
    """Rows ``[start, stop)`` of a record; ``count`` whole periods of ``period`` [s] (0: not enough time, ``complete`` False)."""

    start: int
    stop: int
    count: int
    period: float
    complete: bool

    @property
    def rows(self) -> int:
        return max(self.stop - self.start, 0)

    def as_dict(self, time_of: Callable[[int], float], H: float, settled_at: float) -> dict[str, Any]:
        """summary.json's ``metrics.window``: ``time_of(k)`` [s] is the time of row k (the record's or the planned one)."""
        if self.stop <= self.start:
            return {"complete": False, "count": 0, "period_s": self.period, "samples": 0, "settled_at_s": settled_at}
        return {
            "complete": self.complete,
            "count": self.count,
            "period_s": self.period,
            "samples": self.stop - self.start,
            "start_s": float(time_of(self.start)),
            "end_s": float(time_of(self.stop - 1) + H),
            "settled_at_s": settled_at,
        }


def _whole_periods(n_rows: int, t_end: float, H: float, period: float, settled_at: float) -> Window | None:
    """The last whole periods ending at ``t_end`` and starting at or after ``settled_at``; None if not one fits."""
    count = math.floor((t_end - settled_at) / period + 1e-9) if t_end > settled_at else 0
    if count < 1:
        return None
    rows = round(count * period / H)
    return Window(n_rows - rows, n_rows, count, period, abs(count * period / H - rows) < 1e-6)


def metric_window(t: np.ndarray, H: float, period: float, settled_at: float) -> Window:
    """The last whole periods that start at or after ``settled_at``; or, if none fits, everything after it."""
    n_rows = len(t)
    if n_rows == 0:
        return Window(0, 0, 0, period, False)
    whole = _whole_periods(n_rows, float(t[-1]) + H, H, period, settled_at)
    if whole is not None:
        return whole
    start = int(np.searchsorted(t, settled_at - 1e-9 * H))
    return Window(0 if start >= n_rows else start, n_rows, 0, period, False)


def planned_window(steps: int, t0: float, H: float, period: float, settled_at: float) -> Window:
    """:func:`metric_window` of the times ``t0 + k H``, k < steps, without building them."""
    if steps == 0:
        return Window(0, 0, 0, period, False)
    whole = _whole_periods(steps, (t0 + (steps - 1) * H) + H, H, period, settled_at)
    if whole is not None:
        return whole
    x = settled_at - 1e-9 * H  # np.searchsorted(t, x): the first k with t_k >= x
    k = min(max(math.ceil((x - t0) / H), 0), steps)
    while k > 0 and t0 + (k - 1) * H >= x:
        k -= 1
    while k < steps and t0 + k * H < x:
        k += 1
    return Window(0 if k >= steps else k, steps, 0, period, False)
