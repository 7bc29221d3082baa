"""The run folder's files (timeseries.csv is streamed by the recorder; the tables, the Fig. 3-5 PNGs and
animation.html here) and summary.json's content."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from cosim.execution.execute import frame_stride
from cosim.execution.prepare import PreparedRun
from cosim.master import RunResult
from cosim.metrics.reference import Baseline
from cosim.recorder import RunSeries
from cosim.report.atomic_file import atomic_path
from cosim.report.tables import csv_rows, library_versions, write_tables

__all__ = ["file_table", "summary_content", "write_files"]


def write_files(
    run: PreparedRun, folder: Path, record: RunSeries, baseline: Baseline | None, result: RunResult, timings: dict[str, float]
) -> list[Path]:
    """Everything but summary.json (timeseries.csv is streamed already), each part timed into ``timings``."""
    outputs = run.spec.scenario.outputs
    a = time.perf_counter()
    files = [folder / "timeseries.csv", *write_tables(folder, None, baseline, np.asarray(run.settings.ref_p), result.controller_log)]
    record.wait_written()  # timeseries.csv complete (its last rows formatted meanwhile by the writer process)
    timings["write_csv"] = time.perf_counter() - a
    # the animation before the plots: matplotlib keeps some memory once used, so their peaks do not add up
    if outputs.animation and len(record) > 1:
        a = time.perf_counter()
        files += _write_animation(run, folder, record, timings)
        timings["animation"] = time.perf_counter() - a
    if outputs.plots and len(record):
        a = time.perf_counter()
        files += _write_plots(run, folder, record, baseline)
        timings["plots"] = time.perf_counter() - a
    return files


def file_table(folder: Path, files: list[Path], timeseries_rows: int, baseline: Baseline | None) -> list[dict[str, Any]]:
    """summary.json's ``files``: name, bytes and (CSV) data rows of each file written before it."""
    table = []
    for f in files:
        entry: dict[str, Any] = {"name": f.name, "bytes": f.stat().st_size}
        if f.name == "timeseries.csv":
            entry["rows"] = timeseries_rows
        elif f.name == "uncontrolled_baseline.csv":
            entry["rows"] = len(baseline.t) if baseline is not None else csv_rows(f)
        elif f.suffix == ".txt":
            entry["lines"] = f.read_text(errors="replace").count("\n")
        table.append(entry)
    return table


def _write_plots(run: PreparedRun, folder: Path, record: RunSeries, baseline: Baseline | None) -> list[Path]:
    from cosim.report import plots  # matplotlib's import is part of the plotting time

    sc = run.spec.scenario
    title = f"{run.spec.name}: {sc.plant.type} plant"
    return plots.plot_run(record, baseline, np.asarray(run.settings.ref_p), title, sc.controller.type != "uncontrolled", folder)


def _write_animation(run: PreparedRun, folder: Path, record: RunSeries, timings: dict[str, float]) -> list[Path]:
    """animation.html (at most ANIMATION_MAX_FRAMES frames), or a note on stderr (``animation_skipped``) when meshcat is missing."""
    try:
        from cosim.report.animation import write_animation
    except ImportError as exc:
        timings["animation_skipped"] = 0.0
        print(f"animation skipped: cosim/report/animation.py cannot be imported ({exc})", file=sys.stderr)
        return []
    fr = record.frames
    if len(fr["t"]) < 2:
        return []
    _, fps = frame_stride(run)
    path = folder / "animation.html"
    with atomic_path(path) as tmp:
        write_animation(run.spec.params, fr["t"], fr["base_p"], fr["base_q"], fr["top_p"], fr["top_q"], tmp, fps=fps)
    timings["animation_frames"] = float(len(fr["t"]))
    return [path]


def summary_content(
    run: PreparedRun, result: RunResult, metrics: dict[str, Any], timings: dict[str, float], files: list[dict[str, Any]], elapsed: float
) -> dict[str, Any]:
    """summary.json's content; ``elapsed`` is the whole run's wall time up to (not including) summary.json."""
    spec, sc = run.spec, run.spec.scenario
    rendering = timings.get("plots", 0.0) + timings.get("animation", 0.0)
    return {
        "scenario_name": spec.name,
        "scenario_file": str(spec.source),
        "plant": sc.plant.type,
        "plant_integration": {k: getattr(run.plant, k, None) for k in ("backend", "integrator", "substep")},
        "controller": sc.controller.type,
        "fmu": str(run.fmu_path) if run.fmu_path else None,
        "fmu_sha256": run.fmu_sha256,
        "completed": result.completed,
        "stop_reason": result.stop_reason,
        "steps_done": result.steps_done,
        "t_end_s": result.t_end,
        "wall_time_s": result.wall_time,
        "real_time_factor": result.real_time_factor,
        # the whole run (loop, baseline, metrics, files): what a user waits for, with and without the plots and animation
        "real_time_factor_end_to_end": {
            "rendering_excluded": result.simulated / max(elapsed - rendering, 1e-9),
            "with_rendering": result.simulated / max(elapsed, 1e-9),
        },
        "timings_s": timings,
        "metrics": metrics,
        "scenario": sc.model_dump(mode="json"),
        "parameters": spec.params.model_dump(mode="json"),
        "versions": library_versions(),
        "files": [*files, {"name": "summary.json"}],
    }
