"""The rows a figure plots of a long run, accumulated while it runs: a min/max envelope of fixed size.

The figures (``cosim.report.plots``) draw at most ``MAX_PLOT_POINTS`` points per line: the n rows of a run are cut into
buckets of ``b = ceil(2 n / MAX_PLOT_POINTS)`` rows and each bucket keeps the rows where one of the plotted columns
(top position, Euler angles, leg forces) has its minimum or its maximum, so every peak survives; the last ``n mod b``
rows are all kept. :class:`EnvelopeAccumulator` collects those rows block by block during the run (one of the sinks
``cosim.recorder.StreamingRecorder`` hands each chunk; n is known before it: the planned steps), so the figures need no
per-step series in memory; the result, :class:`PlotData`, is what ``cosim.report.plots.decimated_rows`` selects from the
full record, and :meth:`PlotData.line` the per-line envelope ``cosim.report.plots.envelope`` draws of the full record
(each bucket's extreme rows of a line are among the kept rows).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.recorder import RunSeries
from model.kinematics import to_euler

__all__ = ["MAX_PLOT_POINTS", "EnvelopeAccumulator", "PlotData", "plot_data_of", "series_plot_data"]

MAX_PLOT_POINTS = 3000
"""Points per plotted line at most (a 960-pixel-wide axis: its min/max envelope at about 1.5 buckets per pixel column)."""

_COLS = 12  # top_p (3), Euler angles (3), leg forces (6)


@dataclass(frozen=True)
class PlotData:
    """The kept rows of an ``n``-row run (``rows``, increasing) with their top position [m], Euler angles [rad] and leg forces [N]
    (in the record's dtype: float32 for a streamed run); ``bucket`` rows per envelope bucket (0: n <= cap, every row kept)."""

    n: int
    bucket: int
    t0: float
    H: float
    rows: np.ndarray
    top_p: np.ndarray
    euler: np.ndarray
    f_cmd: np.ndarray

    @property
    def t(self) -> np.ndarray:
        return self.t0 + self.rows * self.H

    def line(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``cosim.report.plots.envelope(t, y_full)`` of the full record, from ``y`` on the kept rows: per bucket the rows of its
        minimum and maximum (the first of equal values, in time order), then the last ``n mod b`` rows."""
        t = self.t
        if not self.bucket:
            return t, y
        b = self.bucket
        nb = self.n // b
        body = int(np.searchsorted(self.rows, nb * b))
        ids = self.rows[:body] // b  # bucket of each kept row (every bucket has at least one)
        counts = np.bincount(ids, minlength=nb)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        width = int(counts.max()) if nb else 0
        pos = np.minimum(starts[:, None] + np.arange(width)[None, :], (starts + counts - 1)[:, None])  # pad with the bucket's last row
        yy = y[:body][pos]
        lo, hi = np.argmin(yy, axis=1), np.argmax(yy, axis=1)
        first = np.arange(nb)
        idx = np.column_stack([pos[first, np.minimum(lo, hi)], pos[first, np.maximum(lo, hi)]]).ravel()
        idx = np.concatenate([idx, np.arange(body, len(self.rows))])
        return t[idx], y[idx]


class EnvelopeAccumulator:
    """Keeps, block by block, the rows :class:`PlotData` describes of a run of ``n`` rows (module docstring)."""

    def __init__(self, n: int, t0: float, H: float, cap: int = MAX_PLOT_POINTS) -> None:
        self.n, self.t0, self.H = n, t0, H
        self.bucket = 0 if n <= cap else -(-2 * n // cap)
        self._body = n // self.bucket * self.bucket if self.bucket else 0  # rows in whole buckets
        self._rows: list[np.ndarray] = []
        self._vals: list[np.ndarray] = []
        self._pending = np.empty((0, _COLS))  # rows of a bucket not complete yet
        self._pending_k0 = 0
        self.added = 0
        self._f_dtype = np.dtype(np.float32)

    def add(self, k0: int, top_p: np.ndarray, top_q: np.ndarray, f_cmd: np.ndarray) -> None:
        """Rows ``k0 ...`` (in order) of top position, quaternion and commanded forces."""
        if k0 != self.added:
            raise ValueError(f"EnvelopeAccumulator.add: rows must come in order: expected row {self.added}, got {k0}")
        if len(top_p) == 0:
            return
        self.added += len(top_p)
        self._f_dtype = np.asarray(f_cmd).dtype
        block = np.hstack([top_p, to_euler(top_q), f_cmd])
        if not self.bucket:
            self._keep(np.arange(k0, k0 + len(block)), block)
            return
        if len(self._pending):
            block = np.vstack([self._pending, block])
            k0 = self._pending_k0
        b = self.bucket
        whole = max(min(k0 + len(block), self._body) - k0, 0) // b * b  # rows of complete buckets in this block
        if whole:
            r = block[:whole].reshape(whole // b, b, _COLS)
            off = k0 + (np.arange(whole // b) * b)[:, None]
            keep = np.unique(np.concatenate([(np.argmin(r, axis=1) + off).ravel(), (np.argmax(r, axis=1) + off).ravel()]))
            self._keep(keep, block[keep - k0])
        rest, k_rest = block[whole:], k0 + whole
        tail = max(k_rest, self._body) - k_rest  # rows still in an incomplete bucket; the rest is the kept tail
        tail = min(tail, len(rest))
        self._pending, self._pending_k0 = rest[:tail].copy(), k_rest
        if len(rest) > tail:
            self._keep(np.arange(k_rest + tail, k_rest + len(rest)), rest[tail:])

    def _keep(self, rows: np.ndarray, values: np.ndarray) -> None:
        self._rows.append(rows)
        self._vals.append(values)

    def result(self) -> PlotData:
        if self.added != self.n:
            raise ValueError(f"EnvelopeAccumulator.result: {self.added} rows added of the {self.n} planned")
        rows = np.concatenate(self._rows) if self._rows else np.empty(0, dtype=np.int64)
        v = np.vstack(self._vals) if self._vals else np.empty((0, _COLS))
        self._rows, self._vals = [rows], [v]  # one copy kept, not the blocks and their concatenation
        return PlotData(self.n, self.bucket, self.t0, self.H, rows, v[:, 0:3], v[:, 3:6], v[:, 6:12].astype(self._f_dtype))


def plot_data_of(t0: float, H: float, top_p: np.ndarray, top_q: np.ndarray, f_cmd: np.ndarray, cap: int = MAX_PLOT_POINTS) -> PlotData:
    """:class:`PlotData` of a whole record in memory (a :class:`cosim.recorder.RunRecord`'s arrays)."""
    acc, step = EnvelopeAccumulator(len(top_p), t0, H, cap), 1 << 15
    for a in range(0, len(top_p), step):
        acc.add(a, top_p[a : a + step], top_q[a : a + step], f_cmd[a : a + step])
    return acc.result()


def series_plot_data(series: RunSeries) -> PlotData:
    """:class:`PlotData` of a streamed run: from the envelope it was recorded into, or (a run stopped early, no envelope)
    by one pass over the run's spill file."""
    acc = series.sink(EnvelopeAccumulator)
    if acc is None or acc.n != len(series) or acc.added != len(series):
        acc = EnvelopeAccumulator(len(series), series.t0, series.H)
        for block in series.blocks():
            acc.add(*block)
    return acc.result()
