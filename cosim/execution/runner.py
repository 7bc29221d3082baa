"""Running a scenario file: what ``cosim/run.py`` (``stewart-run``), ``cosim/bench.py`` and a sweep's case call.

Data flows one way: scenario file -> ``prepare.load`` (a ``ResolvedScenario``) -> ``prepare.prepare``
(a ``PreparedRun``: plant, controller and master settings built and checked; nothing written, any problem a
``ScenarioError``) -> :func:`run_prepared` (``execute``: the master with a progress bar, the kinematic baseline and
the metrics; ``outputs``: the run folder's timeseries.csv, uncontrolled_baseline.csv, controller_log.txt, the
Fig. 3-5 PNGs, animation.html, summary.json; a :class:`RunOutcome`; ``failures``: what a failed write or a bug
leaves) -> ``terminal.summary_text`` (the one-screen summary). :func:`run_scenario_file` does all of it for a
file, once per plant of ``compare: [rigid, multibody]`` into sub-folders plus comparison.json / comparison.png
(``cosim.execution.comparison``).
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.execution.comparison import write_comparison
from cosim.execution.execute import evaluate, simulate
from cosim.execution.failures import StoppedBeforeFirstStepError, guard_staged
from cosim.execution.folder import FolderLock, StagedRun, StopSignals, check_output_location
from cosim.execution.outputs import file_table, summary_content, write_files
from cosim.execution.ownership import check_out_folder, real_folder
from cosim.execution.prepare import PreparedRun, check_memory, estimate, load, prepare, prepare_all
from cosim.execution.reuse import RunReuse
from cosim.fmu_unpacked import remove_stale_extractions
from cosim.master import RunResult
from cosim.recorder import RunRecord, RunSeries
from cosim.report.tables import write_summary
from cosim.scenario.loading import load_scenario
from cosim.scenario.resolve import ResolvedScenario
from cosim.scenario.schema import CsvBaseConfig

__all__ = ["Outcomes", "RunOutcome", "run_in_memory", "run_prepared", "run_scenario_file"]


@dataclass
class RunOutcome:
    """What a finished (or stopped) run produced (``folder`` and ``files``: where they are after the swap)."""

    folder: Path
    result: RunResult
    record: RunRecord | RunSeries
    metrics: dict[str, Any]
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)


class Outcomes(list):
    """The outcomes of a scenario file; ``skipped`` names the plants of a ``compare`` run that a stop request left out."""

    skipped: list[str]

    def __init__(self, items: list[RunOutcome] = (), skipped: list[str] | None = None) -> None:  # type: ignore[assignment]
        super().__init__(items)
        self.skipped = list(skipped or [])


def _run_into(run: PreparedRun, folder: Path, final: Path, progress: bool, stop: StopSignals | None) -> RunOutcome:
    """Run the master and write one run's files into ``folder`` (a staging folder that becomes ``final``)."""
    started = time.perf_counter()
    folder.mkdir(parents=True, exist_ok=True)
    # timeseries.csv's last rows are formatted by its writer process while the baseline, the metrics and the other tables
    # are computed; write_files waits for it before the rendering (and the finally, on an error before)
    result, series, rows = simulate(run, folder, progress, stop, wait=False)
    try:
        timings: dict[str, float] = {f"loop_{k}": v for k, v in result.timings.items()}
        baseline, metrics = evaluate(run, series, result, timings)
        files = write_files(run, folder, series, baseline, result, timings)
    finally:
        series.wait_written()
    summary = summary_content(run, result, metrics, timings, file_table(folder, files, rows, baseline), time.perf_counter() - started)
    files.append(write_summary(folder / "summary.json", summary))
    return RunOutcome(final, result, series, metrics, summary, [final / f.name for f in files])


def run_prepared(run: PreparedRun, folder: Path, progress: bool = True, stop: StopSignals | None = None) -> RunOutcome:
    """Run the master, compute the metrics, write the run folder (staged, swapped in when complete; see ``cosim.execution.folder``)."""
    folder = Path(folder)
    try:
        with StagedRun(folder) as staged:
            outcome = guard_staged(staged, lambda: _run_into(run, staged.staging, folder, progress, stop))
            staged.commit()
    finally:
        run.controller.close()  # idempotent; the loop closes it too
    return outcome


def run_in_memory(
    spec: ResolvedScenario, progress: bool = False, stop: StopSignals | None = None, reuse: RunReuse | None = None
) -> tuple[dict[str, Any], RunSeries]:
    """Prepare and run one resolved scenario without a run folder: (summary.json's content, the in-memory series).

    The same master loop, baseline and metrics as :func:`run_prepared` (so the same ``metrics``), but no time series,
    plots or animation are written (the recorder gets a throw-away folder for its CSV header only); what a sweep's
    case (``cosim.campaign.worker``) calls, with the worker's ``reuse`` (``cosim.execution.reuse``). ``summary["files"]`` is
    empty. Raises :class:`ScenarioError` like :func:`prepare`.
    """
    run = prepare(spec, reuse)
    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="stewart-case-") as tmp:
            result, series, _ = simulate(run, Path(tmp), progress, stop, write=False)
    finally:
        run.controller.close()
    timings: dict[str, float] = {f"loop_{k}": v for k, v in result.timings.items()}
    _, metrics = evaluate(run, series, result, timings)
    summary = summary_content(run, result, metrics, timings, [], time.perf_counter() - started)
    summary["files"] = []
    return summary, series


def run_scenario_file(
    path: str | Path,
    out: Path | None = None,
    duration: float | None = None,
    animation: bool | None = None,
    progress: bool = True,
    force: bool = False,
) -> Outcomes:
    """Validate and run a scenario file (one outcome, or one per plant with ``compare``) into a staged folder.

    Order: take the folder's lock (``<out>`` with its links followed), validate (``ScenarioError``: nothing written),
    check what ``<out>`` holds (``cosim.execution.ownership``; ``force`` keeps foreign files instead of refusing), that it
    can be written and the disk has room, build and probe every run, then run with SIGINT / SIGTERM / SIGHUP turned
    into a stop request (a ``compare`` run stops as a whole: the plants not started are ``skipped``; a request before
    the first step raises :class:`StoppedBeforeFirstStepError`, nothing swapped in), write everything into the staging
    folder and swap it in (``cosim.execution.folder``).
    """
    with StopSignals() as stop:
        requested = Path(out) if out is not None else _default_folder(path)
        folder = real_folder(requested)
        with FolderLock(folder) as lock:
            spec = load(path, duration, animation)
            check_out_folder(requested, _inputs(spec), force)
            kinds = spec.scenario.compare
            specs = [spec.for_plant(k) for k in kinds] if kinds else [spec]
            memory, disk = estimate(specs)
            check_memory(specs, memory)
            check_output_location(folder, disk)
            remove_stale_extractions()
            if stop():  # a signal while validating: no FMU built, no plant compiled
                raise StoppedBeforeFirstStepError(str(stop()), folder)
            runs = prepare_all(specs)  # build everything before writing anything
            try:
                if stop():
                    raise StoppedBeforeFirstStepError(str(stop()), folder)
                with StagedRun(folder, lock) as staged:
                    outcomes = guard_staged(staged, lambda: _run_all(runs, kinds, staged, folder, progress, stop))
                    if stop() and not any(o.result.steps_done for o in outcomes):
                        raise StoppedBeforeFirstStepError(str(stop()), folder)
                    staged.commit()
            finally:
                for r in runs:
                    r.controller.close()
    return outcomes


def _inputs(spec: ResolvedScenario) -> list[Path]:
    """The files a run reads: the scenario, its base-motion CSV, its FMU (an output folder must not hold them)."""
    files = [spec.source]
    cfg = spec.scenario.base_motion
    if isinstance(cfg, CsvBaseConfig):
        files.append(spec.source.parent / cfg.path)
    if spec.fmu_path is not None:
        files.append(spec.fmu_path)
    return files


def _default_folder(path: str | Path) -> Path:
    """``runs/<scenario name>`` (the lock on the folder comes before the rest of the validation)."""
    return Path("runs") / (load_scenario(path).name or Path(path).stem)


def _run_all(
    runs: list[PreparedRun], kinds: Sequence[str] | None, staged: StagedRun, folder: Path, progress: bool, stop: StopSignals
) -> Outcomes:
    if not kinds:
        return Outcomes([_run_into(runs[0], staged.staging, folder, progress, stop)])
    done: dict[str, RunOutcome] = {}
    skipped: list[str] = []
    for kind, p in zip(kinds, runs, strict=True):
        if stop() and done:
            skipped.append(kind)
            continue
        done[kind] = _run_into(p, staged.staging / kind, folder / kind, progress, stop)
    if not skipped:
        records = {k: o.record for k, o in done.items()}
        home = np.asarray(runs[0].spec.params.home_position)
        write_comparison(staged.staging, records, {k: o.metrics for k, o in done.items()}, home)
    return Outcomes(list(done.values()), skipped)
