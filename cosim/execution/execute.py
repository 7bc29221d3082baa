"""Executing a prepared run: the master's loop with a progress bar and the streaming recorder, then the kinematic
baseline (legs locked on the same base motion) and the metrics."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from cosim.compiled_loop import compiled_blocks
from cosim.execution.folder import StopSignals
from cosim.execution.prepare import PreparedRun
from cosim.master import RunResult, run_cosimulation
from cosim.metrics.online import MetricAccumulator, MetricPlan
from cosim.metrics.reference import Baseline, compute_metrics, locked_leg_baseline, withhold_window_figures
from cosim.recorder import RunRecord, RunSeries, StreamingRecorder
from cosim.report.csv_stream import open_rows
from cosim.report.envelope import EnvelopeAccumulator
from cosim.report.tables import TimeseriesTable, timeseries_header

__all__ = ["ANIMATION_MAX_FRAMES", "BASELINE_SPACING", "evaluate", "frame_stride", "simulate"]

BASELINE_SPACING = 0.1  # [s] the kinematic baseline is sampled every 0.1 s (500 points per 50 s window: whole periods, a small CSV)
ANIMATION_MAX_FRAMES = 1800
"""animation.html holds at most this many frames: a long run plays at a lower frame rate, so the file's size is bounded."""


class _Progress:
    """tqdm bar over simulated time with the real-time factor; updated once per simulated second."""

    def __init__(self, run: PreparedRun, enabled: bool) -> None:
        from tqdm import tqdm  # only for a bar that is shown (its import costs ~0.1 s of a run)

        H = run.settings.H
        self._every = max(1, round(1.0 / H))
        self._H, self._shown = H, 0
        self._t0 = time.perf_counter()
        fmt = "{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}<{remaining}{postfix}]"
        self._bar = tqdm(
            total=round(run.settings.steps * H, 6),
            unit="s",
            desc=f"{run.spec.name} [{run.spec.scenario.plant.type}]",
            disable=not enabled,
            bar_format=fmt,
        )

    def __call__(self, k: int, t: float) -> None:
        """After step k (per step, or after a block of steps: the whole seconds since the last call shown at once)."""
        seconds = (k + 1) // self._every
        if seconds > self._shown:
            self._bar.update((seconds - self._shown) * self._every * self._H)
            self._shown = seconds
            wall = time.perf_counter() - self._t0
            self._bar.set_postfix_str(f"{(k + 1) * self._H / wall:.1f}x real time")

    def close(self) -> None:
        self._bar.close()


def frame_stride(run: PreparedRun) -> tuple[int, float]:
    """(steps between animation frames, frame rate): the scenario's fps, lowered so that a run has at most ANIMATION_MAX_FRAMES."""
    H, steps = run.settings.H, max(run.settings.steps, 1)
    fps = min(float(run.spec.scenario.outputs.fps), ANIMATION_MAX_FRAMES / (steps * H))
    stride = max(1, math.ceil(1.0 / (fps * H) - 1e-9))
    return stride, 1.0 / (stride * H)


def simulate(
    run: PreparedRun, folder: Path, progress: bool, stop: StopSignals | None, write: bool = True, wait: bool = True
) -> tuple[RunResult, RunSeries, int]:
    """The master's loop, timeseries.csv streamed into ``folder`` (only its header with ``write=False``); (result, in-memory series,
    rows written). ``wait=False``: the file is completed by the series' ``wait_written()`` (its writer process formats the
    last rows meanwhile), which the caller must call."""
    ref_p = np.asarray(run.settings.ref_p)
    steps, t0, H = run.settings.steps, run.settings.t0, run.settings.H
    plan = MetricPlan(
        steps,
        t0,
        H,
        run.spec.window_period,
        run.spec.settled_at,
        run.settings.ref_p,
        run.spec.sigma_p,
        max(1, round(BASELINE_SPACING / H)),
        float(run.spec.params.legs.force_limit),
    )
    table = TimeseriesTable(ref_p) if write else None
    recorder = StreamingRecorder(
        folder / "timeseries.csv",
        steps,
        t0,
        H,
        # the rows' table computed and formatted by a child process beside the loop (cosim.report.csv_stream); only the
        # header with write=False
        lambda tmp: open_rows(tmp, timeseries_header(), child=None if write else False, table=table.rows if table else None),
        table,
        frame_stride=frame_stride(run)[0],
        sinks=(MetricAccumulator(plan), EnvelopeAccumulator(steps, t0, H)),  # the metrics and the figures, filled as the run goes
    )
    bar = _Progress(run, progress) if progress else None
    try:
        blocks = compiled_blocks(run.plant, run.controller, recorder, run.settings)  # None: the Python loop takes every step
        result = run_cosimulation(run.plant, run.controller, run.settings, recorder, bar, stop, blocks)
        series = recorder.finish(wait)
    except BaseException:
        recorder.abandon()
        raise
    finally:
        if bar is not None:
            bar.close()
    return result, series, recorder.rows_written


def evaluate(
    run: PreparedRun, record: RunRecord | RunSeries, result: RunResult, timings: dict[str, float]
) -> tuple[Baseline | None, dict[str, Any]]:
    """The kinematic baseline (legs locked on the same base motion) and the metrics."""
    spec = run.spec
    a = time.perf_counter()
    stride = max(1, round(BASELINE_SPACING / run.settings.H))
    baseline = locked_leg_baseline(spec.params, spec.base_motion, record.t[::stride]) if len(record) else None
    ref_p = np.asarray(run.settings.ref_p)
    force_limit = float(spec.params.legs.force_limit)
    metrics = compute_metrics(
        record, run.settings.H, ref_p, spec.sigma_p, spec.window_period, spec.settled_at, baseline, force_limit=force_limit
    )
    if not result.completed and not metrics["window"]["count"]:  # stopped before one whole period after settling
        metrics = withhold_window_figures(
            metrics,
            f"the run stopped at t = {result.t_end:.6g} s (stop_reason says why) before its metric window (whole "
            f"{spec.window_period:.6g} s periods after settling at {spec.settled_at:.6g} s) had one whole period",
        )
    metrics["real_time_factor"] = result.real_time_factor
    timings["baseline_and_metrics"] = time.perf_counter() - a
    return baseline, metrics
