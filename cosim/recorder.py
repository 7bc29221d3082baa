"""Recording a run: observers of the master loop.

:class:`Recorder` is called by :func:`cosim.master.run_cosimulation` once per
communication point; :meth:`Recorder.record` gives the filled part as a :class:`RunRecord`
(every array has one row per communication point ``t_k`` that was reached). It keeps every
channel in memory: fine for tests and short runs.

:class:`StreamingRecorder` is what a run uses: it writes timeseries.csv in chunks of
``CHUNK_ROWS`` rows while the loop runs (through a temporary name, renamed when the run is
over) and keeps in memory only what the metrics and the figures need (:class:`RunSeries`):
top position and quaternion (float64) and commanded leg forces (float32) per step (80 B a
step, 29 MB per simulated hour at H = 10 ms; ``cosim.scenario.MEMORY_PER_STEP``), running
extremes of the scalar channels, and the animation's frames at a fixed stride.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from cosim.master import StepSample

__all__ = ["CHUNK_ROWS", "Recorder", "RunRecord", "RunSeries", "StreamingRecorder", "chunked", "rotation_angle", "to_euler"]

CHUNK_ROWS = 2048


@dataclass(frozen=True)
class RunRecord:
    """Time series of one run, one row per communication point ``t_k`` [s].

    Poses and velocities as in :class:`model.signals.PlantOutputs` (world frame, scalar-first
    quaternions, ``top_omega`` body frame). ``f_cmd`` is the controller's leg force [N],
    ``f_applied`` what the plant got over ``[t_k, t_k + H]`` (differs only with an actuator lag);
    ``u_F`` [N] (world) and ``u_tau`` [N m] (body) are NaN for a controller that does not report them.
    """

    t: np.ndarray
    base_p: np.ndarray
    base_q: np.ndarray
    top_p: np.ndarray
    top_q: np.ndarray
    top_v: np.ndarray
    top_omega: np.ndarray
    leg_lengths: np.ndarray
    leg_rates: np.ndarray
    f_cmd: np.ndarray
    f_applied: np.ndarray
    u_F: np.ndarray
    u_tau: np.ndarray
    closure_residual: np.ndarray
    jacobian_cond: np.ndarray
    end_stop_hits: np.ndarray
    deck_wrench: np.ndarray
    energy: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def max_jacobian_cond(self) -> float:
        return float(np.nanmax(self.jacobian_cond)) if len(self) else float("nan")

    @property
    def max_closure_residual(self) -> float:
        return float(np.nanmax(self.closure_residual)) if len(self) else float("nan")

    @property
    def final_end_stop_hits(self) -> int:
        return int(self.end_stop_hits[-1]) if len(self) else 0


@dataclass(frozen=True)
class RunSeries:
    """What a streamed run keeps in memory: per step ``t`` (computed, ``t0 + k H``), ``top_p``, ``top_q``, ``f_cmd``;
    the extremes of the scalar channels; the animation frames (``frames``: t, base_p, base_q, top_p, top_q every
    ``frame_stride`` steps). Has the attributes the metrics, the figures and the comparison read from a :class:`RunRecord`.
    """

    t0: float
    H: float
    top_p: np.ndarray
    top_q: np.ndarray
    f_cmd: np.ndarray
    max_jacobian_cond: float
    max_closure_residual: float
    final_end_stop_hits: int
    frames: dict[str, np.ndarray]
    frame_stride: int

    def __len__(self) -> int:
        return int(self.top_p.shape[0])

    @property
    def t(self) -> np.ndarray:
        return self.t0 + np.arange(len(self)) * self.H


class StreamingRecorder:
    """Observer for the master loop that streams every channel to ``path`` (timeseries.csv) in chunks.

    ``write_chunk(fh, record)`` writes a :class:`RunRecord` of up to ``chunk_rows`` rows to the open
    file (``cosim.outputs.write_timeseries_rows``); ``header`` is written first. The file is
    ``<path>`` only after :meth:`finish` (before, a temporary name in the same folder).
    """

    def __init__(
        self,
        path: Path,
        capacity: int,
        t0: float,
        H: float,
        header: str,
        write_chunk: Callable[[object, RunRecord], None],
        frame_stride: int = 1,
        chunk_rows: int = CHUNK_ROWS,
    ) -> None:
        self.path = Path(path)
        self._tmp = self.path.with_name(f".{self.path.stem}.tmp-{os.getpid()}{self.path.suffix}")
        self._fh = self._tmp.open("w", encoding="utf-8", newline="\n")
        self._fh.write(header + "\n")
        self._write_chunk = write_chunk
        self._chunk = Recorder(chunk_rows)
        self._chunk_rows = chunk_rows
        self._t0, self._H = t0, H
        # np.empty: pages become resident only as they are written
        self._top_p = np.empty((capacity, 3))
        self._top_q = np.empty((capacity, 4))
        self._f = np.empty((capacity, 6), dtype=np.float32)
        self._stride = max(1, int(frame_stride))
        n_frames = capacity // self._stride + 1
        self._frames = {"t": np.empty(n_frames), "base_p": np.empty((n_frames, 3)), "base_q": np.empty((n_frames, 4))}
        self._n = 0
        self._cond = -np.inf
        self._residual = -np.inf
        self._hits = 0
        self.rows_written = 0

    def __call__(self, s: StepSample) -> None:
        i, y = self._n, s.plant
        self._chunk(s)
        self._top_p[i] = y.top_p
        self._top_q[i] = y.top_q
        self._f[i] = s.command.f
        if i % self._stride == 0:
            j = i // self._stride
            self._frames["t"][j] = s.t
            self._frames["base_p"][j] = y.base_p
            self._frames["base_q"][j] = y.base_q
        self._n = i + 1
        if self._chunk._n == self._chunk_rows:
            self._flush()

    def _flush(self) -> None:
        rec = self._chunk.record()
        if len(rec):
            self._cond = max(self._cond, float(np.nanmax(rec.jacobian_cond)) if np.any(np.isfinite(rec.jacobian_cond)) else -np.inf)
            finite = rec.closure_residual[np.isfinite(rec.closure_residual)]
            self._residual = max(self._residual, float(finite.max()) if finite.size else -np.inf)
            self._hits = int(rec.end_stop_hits[-1])
            self._write_chunk(self._fh, rec)
            self.rows_written += len(rec)
        self._chunk._n = 0

    def finish(self) -> RunSeries:
        """Write the last chunk, fsync, rename to ``path``; the in-memory series."""
        self._flush()
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        os.replace(self._tmp, self.path)
        return self.series()

    def abandon(self) -> None:
        """Close and remove the temporary file (an error before :meth:`finish`)."""
        if not self._fh.closed:
            self._fh.close()
        self._tmp.unlink(missing_ok=True)

    def series(self) -> RunSeries:
        n = self._n
        nf = (n - 1) // self._stride + 1 if n else 0
        frames = {k: v[:nf] for k, v in self._frames.items()}
        frames["top_p"] = self._top_p[: n : self._stride]
        frames["top_q"] = self._top_q[: n : self._stride]
        nan = float("nan")
        return RunSeries(
            self._t0,
            self._H,
            self._top_p[:n],
            self._top_q[:n],
            self._f[:n],
            self._cond if np.isfinite(self._cond) else nan,
            self._residual if np.isfinite(self._residual) else nan,
            self._hits,
            frames,
            self._stride,
        )


_WIDTHS = {
    "t": 0,
    "base_p": 3,
    "base_q": 4,
    "top_p": 3,
    "top_q": 4,
    "top_v": 3,
    "top_omega": 3,
    "leg_lengths": 6,
    "leg_rates": 6,
    "f_cmd": 6,
    "f_applied": 6,
    "u_F": 3,
    "u_tau": 3,
    "closure_residual": 0,
    "jacobian_cond": 0,
    "end_stop_hits": 0,
    "deck_wrench": 6,
    "energy": 0,
}


class Recorder:
    """Observer for the master loop: stores every :class:`StepSample` (up to ``capacity`` rows)."""

    def __init__(self, capacity: int) -> None:
        self._n = 0
        self._a = {name: np.full((capacity, w) if w else capacity, np.nan) for name, w in _WIDTHS.items()}

    def __call__(self, s: StepSample) -> None:
        a, i, y = self._a, self._n, s.plant
        a["t"][i] = s.t
        a["base_p"][i] = y.base_p
        a["base_q"][i] = y.base_q
        a["top_p"][i] = y.top_p
        a["top_q"][i] = y.top_q
        a["top_v"][i] = y.top_v
        a["top_omega"][i] = y.top_omega
        a["leg_lengths"][i] = y.leg_lengths
        a["leg_rates"][i] = y.leg_rates
        a["f_cmd"][i] = s.command.f
        a["f_applied"][i] = s.applied
        a["u_F"][i] = s.command.u_F
        a["u_tau"][i] = s.command.u_tau
        a["closure_residual"][i] = y.closure_residual
        a["jacobian_cond"][i] = y.jacobian_cond
        a["end_stop_hits"][i] = y.end_stop_hits
        a["deck_wrench"][i] = y.deck_wrench
        a["energy"][i] = y.energy
        self._n = i + 1

    def record(self) -> RunRecord:
        """The rows recorded so far (copies)."""
        return RunRecord(**{f.name: self._a[f.name][: self._n].copy() for f in fields(RunRecord)})


def to_euler(q: np.ndarray) -> np.ndarray:
    """[rad] (N, 3) Euler angles ``[alpha, beta, gamma]`` (R = Rz Ry Rx) of (N, 4) scalar-first quaternions.

    Vectorised :func:`model.kinematics.rot_to_euler` of :func:`model.kinematics.quat_to_rot`,
    with the five matrix entries it needs written out from eq. (6).
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    w, x, y, z = q.T
    r00 = 1.0 - 2.0 * (y * y + z * z)
    r10 = 2.0 * (x * y + w * z)
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return np.column_stack([np.arctan2(r21, r22), -np.arcsin(np.clip(r20, -1.0, 1.0)), np.arctan2(r10, r00)])


def rotation_angle(q: np.ndarray) -> np.ndarray:
    """[rad] (N,) angle of each rotation from the identity, ``2 atan2(|eps|, |eta|)`` (sign-invariant)."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    return 2.0 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), np.abs(q[:, 0]))


def chunked(fn: Callable[[np.ndarray], np.ndarray], q: np.ndarray, width: int, rows: int = 1 << 15) -> np.ndarray:
    """``fn(q)`` (``to_euler``: width 3, ``rotation_angle``: width 0) evaluated in blocks: bounded temporaries on long runs."""
    out = np.empty((len(q), width) if width else len(q))
    for a in range(0, len(q), rows):
        out[a : a + rows] = fn(q[a : a + rows])
    return out
