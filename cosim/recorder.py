"""Recording a run: observers of the master loop.

:class:`Recorder` is called by :func:`cosim.master.run_cosimulation` once per
communication point; :meth:`Recorder.record` gives the filled part as a :class:`RunRecord`
(every array has one row per communication point ``t_k`` that was reached). It keeps every
channel in memory: fine for tests and short runs.

:class:`StreamingRecorder` is what a run uses: it writes timeseries.csv in chunks of
``CHUNK_ROWS`` rows while the loop runs (through a temporary name, renamed when the run is
over) and hands each chunk to the sinks it is given (:class:`ChunkSink`; a run's are the metrics'
accumulator, ``cosim.metrics.online``, and the figures' envelope, ``cosim.report.envelope``, built
by ``cosim.execution.execute``). It keeps no per-step series in memory, only fixed-size state:
those sinks, running extremes of the scalar channels and the animation's frames at a stride that
caps their number. Top position, quaternion and leg forces of every step also go to an unnamed
spill file on disk (:class:`RunSeries`), read back in blocks for what the sinks were not planned
for (a run stopped early, a comparison).
"""

from __future__ import annotations

import os
import tempfile
import weakref
from collections.abc import Callable, Iterator
from dataclasses import fields
from pathlib import Path
from typing import BinaryIO, Protocol, TypeVar

import numpy as np

from cosim.master import Command, StepSample
from cosim.run_record import RunRecord, governor_figures
from model.signals import PlantOutputs

__all__ = [
    "CHANNEL_WIDTHS",
    "CHUNK_ROWS",
    "ROW_COLUMNS",
    "SPILL_DTYPE",
    "TABLE_ROWS",
    "ChunkSink",
    "Recorder",
    "RunRecord",
    "RunSeries",
    "StreamingRecorder",
    "governor_figures",
    "row_columns",
]

CHUNK_ROWS = 2048
"""rows a streamed run hands its sinks at once (their sums run chunk by chunk: the size is part of their rounding)."""
TABLE_ROWS = 256
"""rows a streamed run hands its table (timeseries.csv) at once: what its writer process has left to format after the
loop (the run waits for it) is about one such block; the bytes do not depend on it."""


class ChunkSink(Protocol):
    """What a streamed run hands each chunk to: rows ``k0 ...`` (in order) of top position [m], quaternion and commanded
    leg forces [N] (float32, as the spill file keeps them)."""

    def add(self, k0: int, top_p: np.ndarray, top_q: np.ndarray, f_cmd: np.ndarray) -> None: ...


SinkT = TypeVar("SinkT", bound=ChunkSink)


SPILL_DTYPE = np.dtype([("p", "<f8", (3,)), ("q", "<f8", (4,)), ("f", "<f4", (6,))])
"""A row of a streamed run's spill file: top position, quaternion (float64), commanded leg forces (float32): 80 B."""


class RunSeries:
    """What a streamed run keeps: its size (``t0 + k H``, k < ``len``), the extremes of the scalar channels, the
    animation frames (``frames``: t, base_p, base_q, top_p, top_q every ``frame_stride`` steps), the sinks the recorder
    filled during the run (:meth:`sink`), and an unnamed spill file (deleted when closed) with top position,
    quaternion and leg forces of every step, read back in blocks (:meth:`blocks`) for what the accumulators were not
    planned for (a run that stopped early, another baseline, the comparison of two runs). Bounded memory.
    """

    def __init__(
        self,
        t0: float,
        H: float,
        n: int,
        extremes: tuple[float, float, int],
        frames: dict[str, np.ndarray],
        frame_stride: int,
        spill: BinaryIO,
        sinks: tuple[ChunkSink, ...] = (),
    ) -> None:
        self.t0, self.H, self._n = t0, H, n
        self.max_jacobian_cond, self.max_closure_residual, self.final_end_stop_hits = extremes
        self.frames, self.frame_stride = frames, frame_stride
        self._spill, self._sinks = spill, sinks
        self._finalizer = weakref.finalize(self, spill.close)
        self.governor = governor_figures(0, np.full(2, np.nan), np.nan, H)  # the streaming recorder sets the run's

    def __len__(self) -> int:
        return self._n

    @property
    def t(self) -> np.ndarray:
        """[s] ``t0 + k H`` of every row (built on each call: 8 B a row, one array without temporaries)."""
        t = np.arange(self._n, dtype=float)
        t *= self.H
        t += self.t0
        return t

    def wait_written(self) -> None:
        """The run's timeseries.csv complete on disk (``StreamingRecorder.finish(wait=False)`` left it to this; else nothing)."""

    def close(self) -> None:
        """Delete the spill file (:meth:`blocks` then fails)."""
        self._finalizer()

    def blocks(self, stop: int | None = None, rows: int = 1 << 15) -> Iterator[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
        """(k0, top_p, top_q, f_cmd) of rows ``[0, stop)`` in blocks of ``rows``."""
        stop = self._n if stop is None else min(stop, self._n)
        fd, size = self._spill.fileno(), SPILL_DTYPE.itemsize
        for k0 in range(0, stop, rows):
            count = min(rows, stop - k0)
            data = np.frombuffer(os.pread(fd, count * size, k0 * size), dtype=SPILL_DTYPE)
            if len(data) != count:
                raise OSError(f"the run's spill file is short: {len(data)} rows at row {k0}, expected {count}")
            yield k0, data["p"], data["q"], data["f"]

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every row's top position, quaternion and (float32) leg forces, in memory (tests, short runs)."""
        parts = list(self.blocks())
        if not parts:
            return np.empty((0, 3)), np.empty((0, 4)), np.empty((0, 6), dtype=np.float32)
        return tuple(np.concatenate([b[i] for b in parts]) for i in (1, 2, 3))  # type: ignore[return-value]

    def sink(self, kind: type[SinkT]) -> SinkT | None:
        """The sink of type ``kind`` the run was recorded into (None if it had none): it has seen every row if the run
        completed, the rows up to the stop if not."""
        return next((s for s in self._sinks if isinstance(s, kind)), None)


class RowSink(Protocol):
    """Where a streamed run's table rows go (timeseries.csv, ``cosim.report.csv_stream``): blocks of rows (N x columns),
    then :meth:`end` (no more blocks: a writer process goes on formatting), :meth:`finish` (everything written and on
    disk) or :meth:`abort`. A sink whose ``takes_rows`` is true computes the table itself: it is handed the recorder's
    rows (:data:`ROW_COLUMNS`)."""

    def write(self, data: np.ndarray) -> None: ...

    def end(self) -> None: ...

    def finish(self) -> None: ...

    def abort(self) -> None: ...


class StreamingRecorder:
    """Observer for the master loop that streams every channel to ``path`` (timeseries.csv) in chunks.

    ``open_rows(tmp)`` opens the file's :class:`RowSink` at a temporary name in the same folder (its header written);
    ``table(record)`` turns a :class:`RunRecord` of up to ``table_rows`` rows into the rows written (``table`` None:
    nothing but the header; ``cosim.report.tables.timeseries_table``); a table with an ``of_rows(rows)`` method is
    handed the chunk's rows themselves instead (:data:`ROW_COLUMNS`; ``cosim.report.tables.TimeseriesTable``). The file
    is ``<path>`` only after :meth:`finish`. Each chunk of ``chunk_rows`` also goes to each of ``sinks``
    (:class:`ChunkSink`) and to the spill file of :class:`RunSeries`.
    """

    def __init__(
        self,
        path: Path,
        capacity: int,
        t0: float,
        H: float,
        open_rows: Callable[[Path], RowSink],
        table: Callable[[RunRecord], np.ndarray] | None,
        frame_stride: int = 1,
        chunk_rows: int = CHUNK_ROWS,
        sinks: tuple[ChunkSink, ...] = (),
        table_rows: int = TABLE_ROWS,
    ) -> None:
        self.path = Path(path)
        self._tmp = self.path.with_name(f".{self.path.stem}.tmp-{os.getpid()}{self.path.suffix}")
        self._spill = tempfile.TemporaryFile(dir=self.path.parent)  # unnamed where the OS allows: gone when closed
        self._rows, self._open, self._table = open_rows(self._tmp), True, table
        self._table_rows, self._tabled = max(1, int(table_rows)), 0  # rows of the chunk already handed to the table
        self._chunk, self._chunk_rows = Recorder(chunk_rows), chunk_rows
        self._t0, self._H = t0, H
        self._sinks = tuple(sinks)
        self._stride = max(1, int(frame_stride))
        n_frames = capacity // self._stride + 1
        self._frames = {
            k: np.empty((n_frames, w) if w else n_frames) for k, w in (("t", 0), ("base_p", 3), ("base_q", 4), ("top_p", 3), ("top_q", 4))
        }
        self._n = self._hits = self._governed = self.rows_written = 0
        self._cond = self._residual = -np.inf
        self._ride_peak, self._workspace_peak = np.full(2, np.nan), np.nan

    def __call__(self, s: StepSample) -> None:
        self._chunk(s)
        self._added(1)

    def rows_ahead(self) -> tuple[np.ndarray, int]:
        """Where the next rows go (a view of the chunk's rows, :data:`ROW_COLUMNS`) and how many may be written there before
        :meth:`commit` must act on them (the chunk full, or a table block): for a loop that writes rows itself."""
        rows, room = self._chunk.rows_ahead()
        return rows, min(room, self._tabled + self._table_rows - self._chunk._n)

    def commit(self, n: int) -> None:
        """The next ``n`` rows (at most :meth:`rows_ahead`'s room) written into its view: recorded as ``n`` calls would."""
        self._chunk.commit(n)
        self._added(n)

    def _added(self, n: int) -> None:
        self._n += n
        filled = self._chunk._n
        if filled == self._chunk_rows:
            self._flush()
        elif filled - self._tabled == self._table_rows:
            self._write_table()

    def _write_table(self) -> None:
        """The chunk's rows not yet in the table, to it (more often than the sinks: what is left to write after the
        loop, in a writer process, is at most that many rows)."""
        filled = self._chunk._n
        if filled > self._tabled and self._table is not None:
            rows = self._chunk._rows[self._tabled : filled]
            of_rows = getattr(self._table, "of_rows", None)  # a table of the rows themselves, without a record of views
            if getattr(self._rows, "takes_rows", False):  # the sink computes the table (its writer process, beside the loop)
                self._rows.write(rows)
            elif of_rows is not None:
                self._rows.write(of_rows(rows))
            else:
                self._rows.write(self._table(self._chunk.record(self._tabled, filled, copy=False)))  # the table: new arrays
        self._tabled = filled

    def _flush(self) -> None:
        rec = self._chunk.record(copy=False)  # views: read before the chunk's rows are written again
        if len(rec):
            self._cond = max(self._cond, float(np.nanmax(rec.jacobian_cond)) if np.any(np.isfinite(rec.jacobian_cond)) else -np.inf)
            finite = rec.closure_residual[np.isfinite(rec.closure_residual)]
            self._residual = max(self._residual, float(finite.max()) if finite.size else -np.inf)
            self._hits = int(rec.end_stop_hits[-1])
            governed, ride_peak, workspace_peak = rec.governor_extremes()
            self._governed += governed
            self._ride_peak = np.fmax(self._ride_peak, ride_peak)
            self._workspace_peak = float(np.fmax(self._workspace_peak, workspace_peak))
            self._write_table()
            k0 = self.rows_written
            self._take_frames(k0, len(rec))
            rows = np.empty(len(rec), dtype=SPILL_DTYPE)
            rows["p"], rows["q"], rows["f"] = rec.top_p, rec.top_q, rec.f_cmd
            self._spill.write(rows.tobytes())
            for sink in self._sinks:
                sink.add(k0, rows["p"], rows["q"], rows["f"])
            self.rows_written += len(rec)
        self._chunk._n = self._tabled = 0

    def _take_frames(self, k0: int, n: int) -> None:
        """The animation's frames among the chunk's ``n`` rows (run rows ``k0 ...``): every ``frame_stride``-th row's
        t, deck pose and top pose, copied from the chunk as it is flushed."""
        first = -k0 % self._stride  # the chunk's first row on the stride
        rows = self._chunk._rows[first : n : self._stride]
        j0 = (k0 + first) // self._stride
        fr = self._frames
        fr["t"][j0 : j0 + len(rows)] = rows[:, 0]
        for name in ("base_p", "base_q", "top_p", "top_q"):
            fr[name][j0 : j0 + len(rows)] = rows[:, _COLUMNS[name]]

    def finish(self, wait: bool = True) -> RunSeries:
        """Write the last chunk, fsync, rename to ``path``; the run's :class:`RunSeries`. ``wait=False``: the last rows are
        handed over and the file completed later, by the series' :meth:`RunSeries.wait_written` (a writer process formats
        its last block meanwhile); until then ``path`` does not exist."""
        self._flush()
        self._rows.end()
        self._spill.flush()
        series = self.series()
        if wait:
            self.written()
        else:
            series.wait_written = self.written  # type: ignore[method-assign]
        return series

    def written(self) -> None:
        """timeseries.csv complete: every row written, flushed and fsynced, renamed to ``path`` (once; then nothing)."""
        if self._open:
            self._open = False
            self._rows.finish()
            os.replace(self._tmp, self.path)

    def abandon(self) -> None:
        """Close and remove the temporary files (an error before :meth:`finish`)."""
        if self._open:
            self._open = False
            self._rows.abort()
        self._tmp.unlink(missing_ok=True)
        self._spill.close()

    def series(self) -> RunSeries:
        n = self._n
        nf = (n - 1) // self._stride + 1 if n else 0
        frames = {k: v[:nf] for k, v in self._frames.items()}
        nan = float("nan")
        extremes = (self._cond if np.isfinite(self._cond) else nan, self._residual if np.isfinite(self._residual) else nan, self._hits)
        out = RunSeries(self._t0, self._H, n, extremes, frames, self._stride, self._spill, self._sinks)
        out.governor = governor_figures(self._governed, self._ride_peak, self._workspace_peak, self._H)
        return out


# fmt: off
CHANNEL_WIDTHS = {
    "t": 0, "base_p": 3, "base_q": 4, "top_p": 3, "top_q": 4, "top_v": 3, "top_omega": 3, "leg_lengths": 6, "leg_rates": 6,
    "f_cmd": 6, "f_applied": 6, "u_F": 3, "u_tau": 3, "closure_residual": 0, "jacobian_cond": 0, "end_stop_hits": 0,
    "deck_wrench": 6, "energy": 0, "ref_used_p": 3, "ref_used_q": 4, "ride": 2, "workspace": 0,
}
# fmt: on
"""Columns of each :class:`RunRecord` channel (0: a scalar per row)."""


_PLANT = slice(1, 1 + PlantOutputs.SIZE)
_COMMAND = slice(_PLANT.stop, _PLANT.stop + Command.SIZE)
_APPLIED = slice(_COMMAND.stop, _COMMAND.stop + 6)
_ROW_SIZE = _APPLIED.stop
"""a :class:`Recorder` row: the master's t, the plant's vector (:data:`model.signals.PLANT_FIELDS`), the command's
(:data:`model.signals.OUTPUTS`), the applied forces."""
ROW_COLUMNS = {"t": slice(0, 1), "plant": _PLANT, "command": _COMMAND, "applied": _APPLIED}
"""where a :class:`Recorder` row holds each part (:meth:`Recorder.rows_ahead`)."""


def _columns() -> dict[str, int | slice]:
    """Where each :class:`RunRecord` channel sits in a :class:`Recorder` row (an index for a scalar channel)."""
    out: dict[str, int | slice] = {"t": 0, "f_applied": _APPLIED}
    for name, width in ((n, w) for n, w in CHANNEL_WIDTHS.items() if n not in out):
        plant = name in PlantOutputs.LAYOUT  # else the command's (a KeyError for a channel of neither)
        part = PlantOutputs.LAYOUT[name] if plant else Command.LAYOUT["f" if name == "f_cmd" else name]
        at = _PLANT.start if plant else _COMMAND.start
        out[name] = part.start + at if width == 0 else slice(part.start + at, part.stop + at)
    return out


_COLUMNS = _columns()
_RECORD_COLUMNS = tuple((f.name, _COLUMNS[f.name]) for f in fields(RunRecord))


def row_columns(channel: str) -> list[int]:
    """The columns of a :class:`Recorder` row that hold a :class:`RunRecord` channel."""
    at = _COLUMNS[channel]
    return [at] if isinstance(at, int) else list(range(at.start, at.stop))


class Recorder:
    """Observer for the master loop: stores every :class:`StepSample` (up to ``capacity`` rows) as one row of a
    preallocated array (the plant's, the command's and the applied forces' vectors copied in: a few slice copies a step)."""

    def __init__(self, capacity: int) -> None:
        self._n = 0
        self._rows = np.full((capacity, _ROW_SIZE), np.nan)

    def __call__(self, s: StepSample) -> None:
        row = self._rows[self._n]
        row[0] = s.t
        row[_PLANT] = s.plant.vector()
        row[_COMMAND] = s.command.vector()
        row[_APPLIED] = s.applied
        self._n += 1

    def rows_ahead(self) -> tuple[np.ndarray, int]:
        """The rows not yet written (a view, :data:`ROW_COLUMNS`) and how many there are (for a loop that writes them)."""
        return self._rows[self._n :], len(self._rows) - self._n

    def commit(self, n: int) -> None:
        """The next ``n`` rows written into :meth:`rows_ahead`'s view: recorded."""
        self._n += n

    def record(self, start: int = 0, stop: int | None = None, copy: bool = True) -> RunRecord:
        """The rows recorded so far (rows ``start`` to ``stop`` of them if given): copies, or with ``copy=False`` views of
        the rows, valid until the recorder's rows are written again (what a streamed run's chunk reads at once)."""
        rows = self._rows[start : self._n if stop is None else min(stop, self._n)]
        if not copy:
            return RunRecord(**{name: rows[:, at] for name, at in _RECORD_COLUMNS})
        return RunRecord(**{name: rows[:, at].copy() for name, at in _RECORD_COLUMNS})
