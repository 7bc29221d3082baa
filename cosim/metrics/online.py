"""The metrics of :mod:`cosim.metrics.reference` accumulated in one pass while the run goes: memory independent of the run's length.

The metric window is known before the run (``ResolvedScenario``: ``settled_at``, ``window_period``, H and the number of
steps: :func:`planned_window`), so every figure of :func:`cosim.metrics.reference.compute_metrics` is a running sum or a running
extreme over the rows of that window, fed block by block (:meth:`MetricAccumulator.add`: the accumulator is one of the
sinks ``cosim.recorder.StreamingRecorder`` hands each chunk it writes; :func:`streamed_metrics` reads its result):

* RMS and peaks: sums of squares and extremes of ``|e|``, ``e_x, e_y, e_z`` (``e = ref - p``), the rotation angle and the
  Euler angles, and the leg forces;
* the DFT components at 0, sigma_p and 2 sigma_p (the internal model of eq. 14-16): over the window's N samples each is
  an exact bin j, accumulated as ``X_j = sum_n x_n exp(-2 pi i j n / N)`` with the phase index ``j n mod N`` in integers
  (no drift of ``omega t`` over an hour). The residual (what the inverse FFT of :func:`cosim.metrics.spectral.spectral_components`
  leaves) comes from the window folded onto M = N / gcd(N, j) rows, the common period of the removed bins: with
  ``mu_m`` the mean of the samples n = m mod M (each of the g = N / M periods) and their spread kept by Welford's
  update, ``N residual^2 = sum of the spreads + g * sum_m (mu - bins of mu)_m^2`` (orthogonal parts), the second
  term the inverse FFT of the fold. Subtracting the bins' energy from the sum of squares (Parseval) would lose
  digits when the residual is far below the components (an uncontrolled run).
* the attenuation: the run's ``|e|`` and rotation angle at the kinematic baseline's sample times (every ``stride``-th
  step), the same instants :func:`cosim.metrics.baseline.locked_leg_baseline` is evaluated at.

Leg forces enter as float32, as the run has always kept them (summary.json unchanged). :func:`cosim.metrics.reference.compute_metrics`
on the full record stays the reference implementation; ``tests/test_online_metrics.py`` compares the two on a real run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.metrics.baseline import Baseline, baseline_figures
from cosim.metrics.spectral import bin_amplitude, dft_bins, spectral_components
from cosim.metrics.statistics import column_extremes, peak, saturated_count
from cosim.metrics.window import planned_window
from cosim.recorder import RunSeries
from model.kinematics import rotation_angle, to_euler

__all__ = ["MAX_FOLD", "MetricAccumulator", "MetricPlan", "planned_window", "streamed_metrics"]

MAX_FOLD = 1 << 17
"""Rows of the folded window at most (72 B each): beyond, the residual comes from Parseval alone."""


@dataclass(frozen=True)
class MetricPlan:
    """What the metrics of a run depend on, known before it starts: ``steps`` rows from ``t0`` every ``H`` [s], the metric
    window (``period`` [s], ``settled_at`` [s]), ``ref_p`` [m], ``sigma_p`` [rad/s], baseline every ``stride`` steps, the
    legs' ``force_limit`` [N] (the saturation count)."""

    steps: int
    t0: float
    H: float
    period: float
    settled_at: float
    ref_p: tuple[float, float, float]
    sigma_p: float
    stride: int
    force_limit: float

    def __post_init__(self) -> None:
        if self.steps < 0 or self.stride < 1:
            raise ValueError(f"MetricPlan: steps must be >= 0 and stride >= 1, got steps = {self.steps}, stride = {self.stride}")


def _extremes(x: np.ndarray, hi: np.ndarray, lo: np.ndarray) -> None:
    """Running column maxima into ``hi`` and minima into ``lo`` (the chunk's by :func:`column_extremes`)."""
    chunk_hi, chunk_lo = column_extremes(x)
    np.maximum(hi, chunk_hi, out=hi)
    np.minimum(lo, chunk_lo, out=lo)


class MetricAccumulator:
    """Running sums and extremes of one run's metric window (module docstring); :meth:`result` gives compute_metrics' dict."""

    def __init__(self, plan: MetricPlan) -> None:
        self.plan = plan
        self.window = w = planned_window(plan.steps, plan.t0, plan.H, plan.period, plan.settled_at)
        self._ref = np.asarray(plan.ref_p, dtype=float)
        self._N = w.stop - w.start
        self.spectral = w.complete and self._N > 0
        self._omegas = [0.0, plan.sigma_p, 2 * plan.sigma_p]
        self._bins: list[int] = []
        self._bin_error: str | None = None
        if self.spectral:
            try:
                self._bins = dft_bins(self._omegas, self._N, plan.H)
            except ValueError as exc:  # raised by result(), as the reference raises it when it evaluates the window
                self._bin_error = str(exc)
        self._X = np.zeros((3, 3), dtype=complex)  # [bin, axis]
        # the residual: fold the window onto the period M of its removed bins (module docstring)
        self._fold = 0
        if self.spectral and self._bin_error is None:
            g = math.gcd(self._N, *self._bins)
            if self._N // g <= MAX_FOLD:
                self._fold = self._N // g
                self._fold_n = np.zeros(self._fold)
                self._fold_mean = np.zeros((self._fold, 3))
                self._fold_m2 = np.zeros((self._fold, 3))
        self._e_sq, self._e_hi, self._e_lo = np.zeros(3), np.full(3, -np.inf), np.full(3, np.inf)
        self._norm_sq, self._norm_pk = 0.0, np.zeros(1)
        self._rot_sq, self._rot_pk = np.zeros(4), np.zeros(4)
        self._f_sq, self._f_hi, self._f_lo = np.zeros(6), np.full(6, -np.inf), np.full(6, np.inf)
        self._fw_hi, self._fw_lo = np.full(6, -np.inf), np.full(6, np.inf)  # whole run
        self._att_e, self._att_rot, self._att_n = 0.0, 0.0, 0
        self._saturated = 0
        self.rows = 0

    def add(self, k0: int, top_p: np.ndarray, top_q: np.ndarray, f_cmd: np.ndarray) -> None:
        """Rows ``k0 ...`` of the run (in order): top position [m], quaternion, commanded leg forces [N] (float32)."""
        if k0 != self.rows:
            raise ValueError(f"MetricAccumulator.add: rows must come in order: expected row {self.rows}, got {k0}")
        L = len(top_p)
        self.rows += L
        if L == 0:
            return
        _extremes(f_cmd, self._fw_hi, self._fw_lo)  # whole run: every chunk, inside the window or not
        self._saturated += saturated_count(f_cmd, self.plan.force_limit)
        a, b = max(self.window.start, k0), min(self.window.stop, k0 + L)
        if a >= b:
            return
        rows = slice(a - k0, b - k0)
        p, q, f = top_p[rows], top_q[rows], f_cmd[rows]
        e = self._ref[None, :] - p
        norm = np.linalg.norm(e, axis=1)
        self._norm_sq += float(np.sum(np.square(norm)))
        np.maximum(self._norm_pk, np.max(np.abs(norm), keepdims=True), out=self._norm_pk)
        self._e_sq += np.sum(np.square(e), axis=0)
        _extremes(e, self._e_hi, self._e_lo)
        if self.spectral:
            n = np.arange(a - self.window.start, b - self.window.start, dtype=np.int64)
            for i, j in enumerate(self._bins):
                if j == 0:
                    self._X[i] += np.sum(e, axis=0)
                else:
                    phase = (j * n) % self._N
                    self._X[i] += np.exp(-2j * np.pi * phase / self._N) @ e
        if self._fold:
            M = self._fold
            for c in range(0, len(e), M):  # pieces of at most M rows: each residue at most once, Welford's update vectorised
                piece = e[c : c + M]
                m = (a + c - self.window.start + np.arange(len(piece))) % M
                self._fold_n[m] += 1.0
                d = piece - self._fold_mean[m]
                self._fold_mean[m] += d / self._fold_n[m][:, None]
                self._fold_m2[m] += d * (piece - self._fold_mean[m])
        x = np.column_stack([rotation_angle(q), to_euler(q)])
        self._rot_sq += np.sum(np.square(x), axis=0)
        np.maximum(self._rot_pk, np.max(np.abs(x), axis=0), out=self._rot_pk)
        self._f_sq += np.sum(np.square(f, dtype=float), axis=0)
        _extremes(f, self._f_hi, self._f_lo)
        s = self.plan.stride
        first = a + (-a) % s  # the baseline's instants k = 0, s, 2 s, ... inside [a, b)
        if first < b:
            at = slice(first - k0, b - k0, s)
            self._att_e += float(np.sum(np.square(np.linalg.norm(self._ref[None, :] - top_p[at], axis=1))))
            self._att_rot += float(np.sum(np.square(rotation_angle(top_q[at]))))
            self._att_n += len(range(first, b, s))

    # ---- the metrics ------------------------------------------------------------------------------------------------
    def _rms(self, sq: float, n: int) -> float:
        return math.sqrt(sq / n) if n else math.nan

    def _translation(self) -> dict[str, Any]:
        N = self._N
        out: dict[str, Any] = {
            "rms_m": self._rms(self._norm_sq, N),
            "peak_m": float(self._norm_pk[0]) if N else math.nan,
            "axes": {},
        }
        worst, residual_sq = 0.0, 0.0
        for k, axis in enumerate("xyz"):
            entry: dict[str, Any] = {
                "rms_m": self._rms(float(self._e_sq[k]), N),
                "peak_m": peak(self._e_hi[k : k + 1], self._e_lo[k : k + 1]),
            }
            if not N:
                entry["peak_m"] = math.nan
            if self.spectral:
                if self._bin_error is not None:
                    raise ValueError(self._bin_error)
                amps, removed = [], 0.0
                for i, j in enumerate(self._bins):
                    X = self._X[i, k]
                    amps.append(bin_amplitude(complex(X), j, N))
                    removed += (X.real**2 if j == 0 else (2.0 if 2 * j != N else 1.0) * abs(X) ** 2) / N
                dc, a1, a2 = amps
                if self._fold:  # within-residue spread + the fold's own residual (inverse FFT, as spectral_components)
                    _, fold_rest = spectral_components(self._fold_mean[:, k], self.plan.H, self._omegas)
                    rest = math.sqrt(float(np.sum(self._fold_m2[:, k])) / N + fold_rest**2)
                else:  # Parseval (loses digits when the residual is far below the components)
                    rest = math.sqrt(max(float(self._e_sq[k]) - removed, 0.0) / N)
                entry.update({"dc_m": dc, "sigma_p_m": a1, "two_sigma_p_m": a2, "residual_rms_m": rest})
                worst = max(worst, abs(dc), a1, a2)
                residual_sq += rest**2
            out["axes"][axis] = entry
        if self.spectral:
            out["internal_model_components_max_m"] = worst
            out["residual_rms_m"] = math.sqrt(residual_sq)
        return out

    def _rotation(self) -> dict[str, Any]:
        N = self._N
        if N == 0:
            return {"rms_rad": math.nan, "peak_rad": math.nan, "euler_rms_rad": [math.nan] * 3, "euler_peak_rad": [math.nan] * 3}
        rms = np.sqrt(self._rot_sq / N)
        return {
            "rms_rad": float(rms[0]),
            "peak_rad": float(self._rot_pk[0]),
            "euler_rms_rad": [float(v) for v in rms[1:]],
            "euler_peak_rad": [float(v) for v in self._rot_pk[1:]],
        }

    def _leg_force(self) -> dict[str, Any]:
        N = self._N
        per_leg = [self._rms(float(self._f_sq[i]), N) for i in range(6)]
        return {
            "peak_N": peak(self._f_hi, self._f_lo) if N else math.nan,
            "rms_N": max(per_leg, default=math.nan),
            "rms_per_leg_N": per_leg,
            "peak_whole_run_N": peak(self._fw_hi, self._fw_lo) if self.rows else math.nan,
        }

    def result(self, baseline: Baseline | None, extras: dict[str, Any]) -> dict[str, Any]:
        """compute_metrics' dict: ``baseline`` a :class:`cosim.metrics.baseline.Baseline` on this plan's instants (or None);
        ``extras``: end_stop_hits, max_jacobian_cond, max_closure_residual_m of the run."""
        if self.rows != self.plan.steps:
            raise ValueError(f"MetricAccumulator.result: {self.rows} rows added, the plan has {self.plan.steps}")
        plan, w = self.plan, self.window
        metrics: dict[str, Any] = {
            "window": w.as_dict(lambda k: plan.t0 + k * plan.H, plan.H, plan.settled_at) | {"reason": None},
            "translation_error": self._translation(),
            "rotation": self._rotation(),
            "leg_force": self._leg_force(),
            **extras,
            "saturated_samples": self._saturated,
            "samples": self.rows,
        }
        if baseline is None or w.stop <= w.start:
            return metrics | {"translation_attenuation": None, "rotation_attenuation": None}
        t0, t1 = plan.t0 + w.start * plan.H, plan.t0 + (w.stop - 1) * plan.H
        inside = (baseline.t >= t0 - 1e-9) & (baseline.t <= t1 + 1e-9)
        k = np.arange(w.start + (-w.start) % plan.stride, w.stop, plan.stride)
        if int(inside.sum()) != len(k) or not np.allclose(plan.t0 + k * plan.H, baseline.t[inside], rtol=0, atol=1e-9):
            raise ValueError(f"the baseline's times must be those of every {plan.stride}-th step of the run (the plan's)")
        tr, rot = self._rms(self._att_e, self._att_n), self._rms(self._att_rot, self._att_n)
        return metrics | baseline_figures(baseline, inside, np.asarray(plan.ref_p), tr, rot)


def streamed_metrics(
    series: RunSeries,
    H: float,
    ref_p: np.ndarray,
    sigma_p: float,
    period: float,
    settled_at: float,
    baseline: Baseline | None,
    force_limit: float,
) -> dict[str, Any]:
    """``cosim.metrics.reference.compute_metrics`` of a streamed run: from the accumulator the run was recorded into if it
    was planned with these settings and saw every row, else by one pass over the run's spill file."""
    acc = series.sink(MetricAccumulator)
    stride = acc.plan.stride if acc is not None else 1
    if baseline is not None and len(baseline.t) > 1:
        stride = max(1, round(float(baseline.t[1] - baseline.t[0]) / H))
    ref = (float(ref_p[0]), float(ref_p[1]), float(ref_p[2]))
    plan = MetricPlan(len(series), series.t0, H, period, settled_at, ref, sigma_p, stride, force_limit)
    if acc is None or acc.plan != plan or acc.rows != len(series):
        acc = MetricAccumulator(plan)
        for block in series.blocks():
            acc.add(*block)
    extras = {
        "end_stop_hits": series.final_end_stop_hits,
        "max_jacobian_cond": series.max_jacobian_cond,
        "max_closure_residual_m": series.max_closure_residual,
        "governor": series.governor,
    }
    return acc.result(baseline, extras)
