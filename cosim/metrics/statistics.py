"""RMS, peaks and the saturation count: the rules both evaluations of the metrics (reference and streamed) apply.

A peak is ``max |x|`` over every row and column, taken from each column's maximum and minimum so that the streamed
evaluation keeps two numbers per column and no temporary of ``|x|`` is built. A communication point is saturated
when its largest commanded leg force reaches the force limit (the FMU scales the forces down to it exactly, so
"reaches" is to within :data:`SATURATION_TOLERANCE`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["SATURATION_TOLERANCE", "column_extremes", "peak", "peak_of", "rms", "saturated_count"]

SATURATION_TOLERANCE = 1e-6
"""relative: a communication point is saturated when max_i |f_i_cmd| >= (1 - this) force_limit."""


def rms(x: np.ndarray) -> float:
    """Root mean square of all of ``x`` (NaN if it is empty)."""
    return float(np.sqrt(np.mean(np.square(x, dtype=float)))) if x.size else math.nan


def column_extremes(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column maxima and minima of a 1-D (one column) or 2-D array with rows (NaN propagates, as np.max does)."""
    x2 = x.reshape(len(x), -1)
    return np.max(x2, axis=0), np.min(x2, axis=0)


def peak(hi: np.ndarray, lo: np.ndarray) -> float:
    """``max |x|`` from the column maxima ``hi`` and minima ``lo``."""
    return max(max(float(hi[k]), -float(lo[k])) for k in range(hi.size))


def peak_of(x: np.ndarray) -> float:
    """``max |x|`` of an array (NaN if it is empty)."""
    return peak(*column_extremes(x)) if x.size else math.nan


def saturated_count(f_cmd: np.ndarray, force_limit: float) -> int:
    """Rows of the commanded leg forces ``f_cmd`` [N] (rows x 6) at which ``max_i |f_i| >= (1 - tol) force_limit``."""
    if not f_cmd.size:
        return 0
    largest = np.fmax.reduce(np.abs(np.asarray(f_cmd, dtype=float)), axis=1)  # fmax: a NaN force does not count
    return int(np.sum(largest >= (1.0 - SATURATION_TOLERANCE) * force_limit))
