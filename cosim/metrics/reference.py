"""Metrics of a run over whole periods of the base motion after settling.

The base motion of eq. (25) repeats every 50 s (lcm of its 5, 10 and 25 s components);
metrics use the last whole windows of that length (``ResolvedScenario.window_period``)
that start after ``settled_at``. Over a whole number of periods the DFT puts 0, sigma_p and
2 sigma_p on exact bins, so the translation error splits exactly into those three
components (which the internal model of eq. 14-16 should remove) and a broadband residual.

The uncontrolled baseline is pure kinematics (DESIGN.md: legs locked at home length): the
top carried rigidly by the deck at its home pose, which is the forward kinematics of the home
leg lengths on the same base motion (:func:`locked_leg_baseline`); rotation and translation attenuation are the baseline's RMS
over the run's RMS on the same windows. All values SI (m, rad, N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.recorder import RunRecord, RunSeries, rotation_angle, to_euler
from model.base_motion import BaseMotion, sample
from model.parameters import StewartParameters

__all__ = ["Baseline", "Window", "baseline_figures", "compute_metrics", "locked_leg_baseline", "metric_window", "spectral_components"]


@dataclass(frozen=True)
class Window:
    """Rows ``[start, stop)`` of a record; ``count`` whole periods of ``period`` [s] (0: not enough time, ``complete`` False)."""

    start: int
    stop: int
    count: int
    period: float
    complete: bool

    def as_dict(self, t: np.ndarray, H: float) -> dict[str, Any]:
        if self.stop <= self.start:
            return {"complete": False, "count": 0, "period_s": self.period, "samples": 0}
        return {
            "complete": self.complete,
            "count": self.count,
            "period_s": self.period,
            "samples": self.stop - self.start,
            "start_s": float(t[self.start]),
            "end_s": float(t[self.stop - 1] + H),
        }


@dataclass(frozen=True)
class Baseline:
    """Locked-leg top pose at times ``t`` [s] (a subset of the record's times): position [m], scalar-first quaternion."""

    t: np.ndarray
    top_p: np.ndarray
    top_q: np.ndarray


def metric_window(t: np.ndarray, H: float, period: float, settled_at: float) -> Window:
    """The last whole periods that start at or after ``settled_at``; or, if none fits, everything after it."""
    n_rows = len(t)
    if n_rows == 0:
        return Window(0, 0, 0, period, False)
    t_end = float(t[-1]) + H
    count = math.floor((t_end - settled_at) / period + 1e-9) if t_end > settled_at else 0
    if count >= 1:
        rows = round(count * period / H)
        return Window(n_rows - rows, n_rows, count, period, abs(count * period / H - rows) < 1e-6)
    start = int(np.searchsorted(t, settled_at - 1e-9 * H))
    if start >= n_rows:
        start = 0
    return Window(start, n_rows, 0, period, False)


def spectral_components(x: np.ndarray, H: float, omegas: list[float]) -> tuple[list[float], float]:
    """Amplitudes of ``x`` at the angular frequencies ``omegas`` [rad/s] and the RMS of the rest.

    ``x`` must span whole periods of every omega (its length N H a multiple of 2 pi / omega):
    then each omega is an exact DFT bin ``j = omega N H / 2 pi``. For omega = 0 the
    "amplitude" is the mean (signed); otherwise ``2 |X_j| / N``. The residual is the RMS of
    ``x`` with those bins removed (inverse real FFT).
    """
    x = np.asarray(x, dtype=float)
    N = x.size
    X = np.fft.rfft(x)
    amps = []
    for w in omegas:
        j_float = w * N * H / (2 * math.pi)
        j = round(j_float)
        if abs(j_float - j) > 1e-6 or j > N // 2:
            raise ValueError(f"omega = {w} rad/s is not on a DFT bin of {N} samples at H = {H} s (bin {j_float:.6f})")
        amps.append(float(X[0].real / N) if j == 0 else float(2 * abs(X[j]) / N))
        X[j] = 0.0
    residual = np.fft.irfft(X, n=N)
    return amps, float(np.sqrt(np.mean(residual**2)))


def locked_leg_baseline(params: StewartParameters, base_motion: BaseMotion, t: np.ndarray) -> Baseline:
    """Top pose with the legs locked at home length at the times ``t``.

    Constant leg lengths fix the top's pose relative to the base (forward kinematics in the base frame gets the same
    input at every instant), and at the home lengths that pose is the home pose (p0, level): the top moves rigidly with
    the deck, ``p = p_B + R_B p0``, ``q = q_B``. That is what forward kinematics of the home lengths on the moving base
    gives (``tests/test_metrics.py`` compares the two), without a Newton solve per sample.
    """
    t = np.array(t, dtype=float)  # a copy: a strided view of the run's times would keep all of them alive
    rows = sample(base_motion, t)
    p_B, q_B = rows[:, 0:3], rows[:, 3:7]
    w, u = q_B[:, :1], q_B[:, 1:]
    p0 = np.broadcast_to(np.asarray(params.home_position, dtype=float), p_B.shape)
    u_p0 = np.cross(u, p0)  # R_B p0 = p0 + 2 w (u x p0) + 2 u x (u x p0) for the unit quaternion (w, u)
    return Baseline(t, p_B + p0 + 2.0 * (w * u_p0 + np.cross(u, u_p0)), q_B.copy())


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x, dtype=float)))) if x.size else math.nan


def _peak(x: np.ndarray) -> float:
    """max |x| (column by column for a 2-D array: no temporary of the whole window)."""
    if not x.size:
        return math.nan
    if x.ndim == 2:
        return max(max(float(np.max(x[:, k])), -float(np.min(x[:, k]))) for k in range(x.shape[1]))
    return float(np.max(np.abs(x)))


def _translation(e: np.ndarray, H: float, sigma_p: float, spectral: bool) -> dict[str, Any]:
    norm = np.linalg.norm(e, axis=1)
    out: dict[str, Any] = {"rms_m": _rms(norm), "peak_m": _peak(norm), "axes": {}}
    del norm
    worst = 0.0
    residual_sq = 0.0
    for k, axis in enumerate("xyz"):
        x = e[:, k]
        entry: dict[str, Any] = {"rms_m": _rms(x), "peak_m": _peak(x)}
        if spectral:
            (dc, a1, a2), rest = spectral_components(x, H, [0.0, sigma_p, 2 * sigma_p])
            entry.update({"dc_m": dc, "sigma_p_m": a1, "two_sigma_p_m": a2, "residual_rms_m": rest})
            worst = max(worst, abs(dc), a1, a2)
            residual_sq += rest**2
        out["axes"][axis] = entry
    if spectral:
        out["internal_model_components_max_m"] = worst
        out["residual_rms_m"] = math.sqrt(residual_sq)
    return out


def _rotation_stats(q: np.ndarray, rows: int = 1 << 15) -> dict[str, Any]:
    """RMS and peak of the rotation angle and of each Euler angle of the quaternions ``q``, block by block (bounded memory)."""
    n = len(q)
    if n == 0:
        return {"rms_rad": math.nan, "peak_rad": math.nan, "euler_rms_rad": [math.nan] * 3, "euler_peak_rad": [math.nan] * 3}
    sq, pk = np.zeros(4), np.zeros(4)
    for a in range(0, n, rows):
        block = q[a : a + rows]
        x = np.column_stack([rotation_angle(block), to_euler(block)])
        sq += np.sum(np.square(x), axis=0)
        pk = np.maximum(pk, np.max(np.abs(x), axis=0))
    rms = np.sqrt(sq / n)
    return {
        "rms_rad": float(rms[0]),
        "peak_rad": float(pk[0]),
        "euler_rms_rad": [float(v) for v in rms[1:]],
        "euler_peak_rad": [float(v) for v in pk[1:]],
    }


def compute_metrics(
    record: RunRecord | RunSeries,
    H: float,
    ref_p: np.ndarray,
    sigma_p: float,
    window_period: float,
    settled_at: float,
    baseline: Baseline | None,
) -> dict[str, Any]:
    """All metrics of a run (keys documented in the module docstring and in cosim/report/tables.py's summary).

    ``record`` is a :class:`RunRecord` (every row in memory: the reference implementation) or the :class:`RunSeries`
    of a streamed run, whose figures were accumulated in one pass during the run (``cosim.metrics.online``: the same
    numbers to rounding); ``baseline`` must then be sampled every ``stride``-th step of the run from its start.
    """
    if isinstance(record, RunSeries):
        return record.metrics(H, ref_p, sigma_p, window_period, settled_at, baseline)
    t = record.t
    win = metric_window(t, H, window_period, settled_at)
    rows = slice(win.start, win.stop)
    e = np.asarray(ref_p)[None, :] - record.top_p[rows]
    rotation = _rotation_stats(record.top_q[rows])
    f = record.f_cmd[rows]
    metrics: dict[str, Any] = {
        "window": win.as_dict(t, H) | {"settled_at_s": settled_at},
        "translation_error": _translation(e, H, sigma_p, spectral=win.complete and win.stop > win.start),
        "rotation": rotation,
        "leg_force": {
            "peak_N": _peak(f),
            "rms_N": max((_rms(f[:, i]) for i in range(6)), default=math.nan),
            "rms_per_leg_N": [_rms(f[:, i]) for i in range(6)],
            "peak_whole_run_N": _peak(record.f_cmd),
        },
        "end_stop_hits": record.final_end_stop_hits,
        "max_jacobian_cond": record.max_jacobian_cond,
        "max_closure_residual_m": record.max_closure_residual,
    }
    metrics |= _attenuation(t, record, rows, ref_p, baseline)
    return metrics


NO_DISTURBANCE = 1e-9
"""[m] or [rad]: a baseline RMS below this means there was nothing to attenuate."""


def _attenuation(t: np.ndarray, record: RunRecord, rows: slice, ref_p: np.ndarray, baseline: Baseline | None) -> dict[str, Any]:
    """Baseline RMS over run RMS, both on the baseline's sample times inside the window (the same instants)."""
    if baseline is None or rows.stop <= rows.start:
        return {"translation_attenuation": None, "rotation_attenuation": None}
    t0, t1 = t[rows.start], t[rows.stop - 1]
    inside = (baseline.t >= t0 - 1e-9) & (baseline.t <= t1 + 1e-9)
    at = np.searchsorted(t, baseline.t[inside] - 1e-9)
    if not np.allclose(t[at], baseline.t[inside], rtol=0, atol=1e-9):
        raise ValueError("the baseline's times must be a subset of the record's times")
    e = np.asarray(ref_p)[None, :] - record.top_p[at]
    tr, rot = _rms(np.linalg.norm(e, axis=1)), _rms(rotation_angle(record.top_q[at]))
    return baseline_figures(baseline, inside, ref_p, tr, rot)


def baseline_figures(
    baseline: Baseline, inside: np.ndarray, ref_p: np.ndarray, run_translation_rms: float, run_rotation_rms: float
) -> dict[str, Any]:
    """The baseline's RMS and peaks on its samples ``inside`` the window; the attenuations against the run's RMS there."""
    e_b = np.asarray(ref_p)[None, :] - baseline.top_p[inside]
    theta_b = rotation_angle(baseline.top_q[inside])
    tr_b, rot_b = _rms(np.linalg.norm(e_b, axis=1)), _rms(theta_b)
    return {
        "uncontrolled_baseline": {
            "translation_rms_m": tr_b,
            "translation_peak_m": _peak(np.linalg.norm(e_b, axis=1)),
            "rotation_rms_rad": rot_b,
            "rotation_peak_rad": _peak(theta_b),
            "samples": int(inside.sum()),
        },
        "translation_attenuation": _ratio(tr_b, run_translation_rms),
        "rotation_attenuation": _ratio(rot_b, run_rotation_rms),
    }


def _ratio(baseline_rms: float, run_rms: float) -> float | None:
    """Attenuation baseline / run; None when the baseline saw no disturbance (before the waves start)."""
    if baseline_rms <= NO_DISTURBANCE:
        return None
    return baseline_rms / run_rms if run_rms > 0 else math.inf
