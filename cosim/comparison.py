"""The same scenario on several plants (``compare: [rigid, multibody]``): what differs between the runs.

:func:`compare` takes each run's record and metrics and returns the data of comparison.json:
each run's headline metrics, and for every run after the first its difference from the first
(top position, top orientation and commanded leg forces, RMS and peak over the samples both
runs have). :func:`write_comparison` writes comparison.json and comparison.png (the runs
overlaid, ``cosim.plots.plot_comparison``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cosim.outputs import write_summary
from cosim.recorder import RunRecord, to_euler

__all__ = ["HEADLINE_METRICS", "compare", "difference", "write_comparison"]

HEADLINE_METRICS = (
    "translation_error",
    "rotation",
    "leg_force",
    "translation_attenuation",
    "rotation_attenuation",
    "end_stop_hits",
    "max_closure_residual_m",
    "real_time_factor",
)


def difference(ref: RunRecord, other: RunRecord, n: int) -> dict[str, Any]:
    """RMS and peak of ``other - ref`` over the first ``n`` samples (None for each figure when n = 0)."""
    de = other.top_p[:n] - ref.top_p[:n]
    # relative rotation between the two runs' top orientations: angle of q_ref^-1 q_other
    dot = np.abs(np.sum(ref.top_q[:n] * other.top_q[:n], axis=1))
    dtheta = 2.0 * np.arccos(np.clip(dot, -1.0, 1.0))
    df = other.f_cmd[:n] - ref.f_cmd[:n]
    return {
        "samples": int(n),
        "position_rms_m": float(np.sqrt(np.mean(np.sum(de**2, axis=1)))) if n else None,
        "position_peak_m": float(np.max(np.linalg.norm(de, axis=1))) if n else None,
        "rotation_rms_rad": float(np.sqrt(np.mean(dtheta**2))) if n else None,
        "rotation_peak_rad": float(np.max(dtheta)) if n else None,
        "leg_force_rms_N": float(np.sqrt(np.mean(df**2))) if n else None,
        "leg_force_peak_N": float(np.max(np.abs(df))) if n else None,
    }


def compare(records: Mapping[str, RunRecord], metrics: Mapping[str, dict[str, Any]]) -> dict[str, Any]:
    """comparison.json's data: ``runs`` (headline metrics per run) and ``differences`` (``<other>_minus_<first>``)."""
    names = list(records)
    n = min(len(r) for r in records.values())
    first = names[0]
    return {
        "runs": {k: {h: metrics[k].get(h) for h in HEADLINE_METRICS} for k in names},
        "differences": {f"{other}_minus_{first}": difference(records[first], records[other], n) for other in names[1:]},
    }


def write_comparison(
    folder: Path, records: Mapping[str, RunRecord], metrics: Mapping[str, dict[str, Any]], ref_p: np.ndarray
) -> list[Path]:
    """comparison.json and (when the runs have samples) comparison.png in ``folder``."""
    files = [write_summary(folder / "comparison.json", compare(records, metrics))]
    if min(len(r) for r in records.values()):
        from cosim import plots  # matplotlib only when there is something to plot

        series = {k: (r.t, ref_p - r.top_p, to_euler(r.top_q), r.f_cmd) for k, r in records.items()}
        files.append(plots.plot_comparison(series, folder / "comparison.png"))
    return files
