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
from typing import Any

import numpy as np

from cosim.metrics.baseline import Baseline, baseline_figures, locked_leg_baseline
from cosim.metrics.online import streamed_metrics
from cosim.metrics.spectral import spectral_components
from cosim.metrics.statistics import peak_of, rms, saturated_count
from cosim.metrics.window import Window, metric_window
from cosim.recorder import RunRecord, RunSeries
from model.kinematics import rotation_angle, to_euler

__all__ = [
    "WINDOW_FIGURES",
    "Baseline",
    "Window",
    "baseline_figures",
    "compute_metrics",
    "locked_leg_baseline",
    "metric_window",
    "spectral_components",
    "withhold_window_figures",
]


def _translation(e: np.ndarray, H: float, sigma_p: float, spectral: bool) -> dict[str, Any]:
    norm = np.linalg.norm(e, axis=1)
    out: dict[str, Any] = {"rms_m": rms(norm), "peak_m": peak_of(norm), "axes": {}}
    del norm
    worst = 0.0
    residual_sq = 0.0
    for k, axis in enumerate("xyz"):
        x = e[:, k]
        entry: dict[str, Any] = {"rms_m": rms(x), "peak_m": peak_of(x)}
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
    root = np.sqrt(sq / n)
    return {
        "rms_rad": float(root[0]),
        "peak_rad": float(pk[0]),
        "euler_rms_rad": [float(v) for v in root[1:]],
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
    *,
    force_limit: float,
) -> dict[str, Any]:
    """All metrics of a run (keys documented in the module docstring and in cosim/report/tables.py's summary).

    ``force_limit`` [N] is the legs' (``parameters.legs.force_limit``): ``saturated_samples`` counts the communication
    points of the whole run at which the commanded forces reach it, out of ``samples``.

    ``record`` is a :class:`RunRecord` (every row in memory: the reference implementation) or the :class:`RunSeries`
    of a streamed run, whose figures were accumulated in one pass during the run (``cosim.metrics.online``: the same
    numbers to rounding); ``baseline`` must then be sampled every ``stride``-th step of the run from its start.
    """
    if isinstance(record, RunSeries):
        return streamed_metrics(record, H, ref_p, sigma_p, window_period, settled_at, baseline, force_limit)
    t = record.t
    win = metric_window(t, H, window_period, settled_at)
    rows = slice(win.start, win.stop)
    e = np.asarray(ref_p)[None, :] - record.top_p[rows]
    rotation = _rotation_stats(record.top_q[rows])
    f = record.f_cmd[rows]
    metrics: dict[str, Any] = {
        "window": win.as_dict(lambda k: float(t[k]), H, settled_at) | {"reason": None},
        "translation_error": _translation(e, H, sigma_p, spectral=win.complete and win.stop > win.start),
        "rotation": rotation,
        "leg_force": {
            "peak_N": peak_of(f),
            "rms_N": max((rms(f[:, i]) for i in range(6)), default=math.nan),
            "rms_per_leg_N": [rms(f[:, i]) for i in range(6)],
            "peak_whole_run_N": peak_of(record.f_cmd),
        },
        "end_stop_hits": record.final_end_stop_hits,
        "max_jacobian_cond": record.max_jacobian_cond,
        "max_closure_residual_m": record.max_closure_residual,
        "saturated_samples": saturated_count(record.f_cmd, force_limit),
        "samples": len(t),
        "governor": record.governor(H),
    }
    metrics |= _attenuation(t, record, rows, ref_p, baseline)
    return metrics


WINDOW_FIGURES = ("translation_error", "rotation", "leg_force", "uncontrolled_baseline", "translation_attenuation", "rotation_attenuation")
"""The metrics over the metric window (``leg_force.peak_whole_run_N`` excepted): null when the window was not reached."""


def _nulled(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _nulled(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nulled(v) for v in value]
    return None


def withhold_window_figures(metrics: dict[str, Any], reason: str) -> dict[str, Any]:
    """``metrics`` of a run whose metric window was not reached (it stopped early): every window figure null (the same keys,
    numbers or null), the reason in ``window.reason``, the window's rows (what there was) kept."""
    out = dict(metrics)
    for key in WINDOW_FIGURES:
        if key in out:
            out[key] = _nulled(out[key])
    if isinstance(out.get("leg_force"), dict):
        out["leg_force"]["peak_whole_run_N"] = metrics["leg_force"]["peak_whole_run_N"]
    out["window"] = {**metrics["window"], "complete": False, "reason": reason}
    return out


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
    tr, rot = rms(np.linalg.norm(e, axis=1)), rms(rotation_angle(record.top_q[at]))
    return baseline_figures(baseline, inside, ref_p, tr, rot)
