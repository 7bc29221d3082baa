"""The same scenario on several plants (``compare: [rigid, multibody]``): what differs between the runs.

:func:`compare` takes each run's record and metrics and returns the data of comparison.json:
each run's headline metrics, and for every run after the first its difference from the first
(top position, top orientation and commanded leg forces, RMS and peak over the samples both
runs have, one pass over blocks: a streamed run's are read back from its spill file, so two
long runs need no per-step series in memory). :func:`write_comparison` writes comparison.json
and comparison.png (the runs overlaid, ``cosim.report.plots.plot_comparison``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cosim.recorder import RunRecord, RunSeries
from cosim.report.tables import write_summary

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


def _blocks(record: RunRecord | RunSeries, n: int, rows: int = 1 << 15) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(top_p, top_q, f_cmd) of rows ``[0, n)`` in blocks: a streamed run's read back from its spill file."""
    if isinstance(record, RunSeries):
        for _, p, q, f in record.blocks(n, rows):
            yield p, q, f
        return
    for a in range(0, n, rows):
        b = min(a + rows, n)
        yield record.top_p[a:b], record.top_q[a:b], record.f_cmd[a:b]


def difference(ref: RunRecord | RunSeries, other: RunRecord | RunSeries, n: int) -> dict[str, Any]:
    """RMS and peak of ``other - ref`` over the first ``n`` samples (None for each figure when n = 0), block by block."""
    sq = np.zeros(3)  # position, rotation, leg force: sums of squares
    pk = np.zeros(3)
    for (p0, q0, f0), (p1, q1, f1) in zip(_blocks(ref, n), _blocks(other, n), strict=True):
        de = p1 - p0
        # relative rotation between the two runs' top orientations: angle of q_ref^-1 q_other
        dot = np.abs(np.sum(q0 * q1, axis=1))
        dtheta = 2.0 * np.arccos(np.clip(dot, -1.0, 1.0))
        df = f1 - f0
        sq += [np.sum(np.sum(de**2, axis=1)), np.sum(dtheta**2), np.sum(np.square(df, dtype=float))]
        np.maximum(pk, [np.max(np.linalg.norm(de, axis=1)), np.max(dtheta), np.max(np.abs(df))], out=pk)
    return {
        "samples": int(n),
        "position_rms_m": float(np.sqrt(sq[0] / n)) if n else None,
        "position_peak_m": float(pk[0]) if n else None,
        "rotation_rms_rad": float(np.sqrt(sq[1] / n)) if n else None,
        "rotation_peak_rad": float(pk[1]) if n else None,
        "leg_force_rms_N": float(np.sqrt(sq[2] / (6 * n))) if n else None,
        "leg_force_peak_N": float(pk[2]) if n else None,
    }


def compare(records: Mapping[str, RunRecord | RunSeries], metrics: Mapping[str, dict[str, Any]]) -> dict[str, Any]:
    """comparison.json's data: ``runs`` (headline metrics per run) and ``differences`` (``<other>_minus_<first>``)."""
    names = list(records)
    n = min(len(r) for r in records.values())
    first = names[0]
    return {
        "runs": {k: {h: metrics[k].get(h) for h in HEADLINE_METRICS} for k in names},
        "differences": {f"{other}_minus_{first}": difference(records[first], records[other], n) for other in names[1:]},
    }


def write_comparison(
    folder: Path, records: Mapping[str, RunRecord | RunSeries], metrics: Mapping[str, dict[str, Any]], ref_p: np.ndarray
) -> list[Path]:
    """comparison.json and (when the runs have samples) comparison.png in ``folder``."""
    files = [write_summary(folder / "comparison.json", compare(records, metrics))]
    if min(len(r) for r in records.values()):
        from cosim.report import plots  # matplotlib only when there is something to plot

        files.append(plots.plot_comparison({k: plots.plot_data(r) for k, r in records.items()}, ref_p, folder / "comparison.png"))
    return files
