"""Prepare, run and write one scenario: what ``cosim/run.py`` (``stewart-run``) and ``cosim/bench.py`` call.

Data flows one way: scenario file -> :func:`load` (a ``ResolvedScenario``) -> :func:`prepare`
(a :class:`PreparedRun`: plant, controller and master settings built and checked, the
controller FMU built with ``fmu.build.ensure_fmu`` if it is missing or stale; nothing written,
any problem a ``ScenarioError``) -> :func:`run_prepared` (the master with a progress bar, the
kinematic baseline and the metrics, then the run folder: timeseries.csv,
uncontrolled_baseline.csv, controller_log.txt, the Fig. 3-5 PNGs, animation.html,
summary.json; a :class:`RunOutcome`) -> :func:`summary_text` (the one-screen summary).
:func:`run_scenario_file` does all of it for a file, once per plant of ``compare: [rigid,
multibody]`` into sub-folders plus comparison.json / comparison.png (``cosim.execution.comparison``).
"""

from __future__ import annotations

import errno
import math
import os
import sys
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.execution.comparison import write_comparison
from cosim.execution.folder import CRASH_LOG, OutputLocationError, StagedRun, StopSignals, atomic_path, check_output_location
from cosim.fmu_check import FmuFileError, check_fmu_file, check_parameter_types, check_sample_period, sha256
from cosim.fmu_controller import FMUController, remove_stale_extractions
from cosim.master import Controller, ControllerError, MasterSettings, NoiseLevels, RunResult, ZeroForces, run_cosimulation
from cosim.metrics.online import MetricPlan
from cosim.metrics.reference import Baseline, compute_metrics, locked_leg_baseline
from cosim.recorder import RunRecord, RunSeries, StreamingRecorder
from cosim.report.tables import csv_rows, library_versions, timeseries_header, write_summary, write_tables, write_timeseries_rows
from cosim.report.units import FORCE, LENGTH, with_prefix
from cosim.scenario.schema import DISK_PER_STEP, MEMORY_PER_STEP, ResolvedScenario, ScenarioError, load_scenario, resolve
from model.plant import Plant, PlantInputError

__all__ = [
    "ANIMATION_MAX_FRAMES",
    "BASELINE_SPACING",
    "InternalError",
    "Outcomes",
    "PreparedRun",
    "RunOutcome",
    "load",
    "prepare",
    "run_in_memory",
    "run_prepared",
    "run_scenario_file",
    "summary_text",
]

BASELINE_SPACING = 0.1  # [s] the kinematic baseline is sampled every 0.1 s (500 points per 50 s window: whole periods, a small CSV)
ANIMATION_MAX_FRAMES = 1800
"""animation.html holds at most this many frames: a long run plays at a lower frame rate, so the file's size is bounded."""


@dataclass
class PreparedRun:
    """A run with every object built and checked, nothing written yet."""

    spec: ResolvedScenario
    plant: Plant
    controller: Controller
    settings: MasterSettings
    fmu_path: Path | None
    fmu_sha256: str | None = None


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


class InternalError(RuntimeError):
    """A bug (not a bad input): the traceback is in ``crash_log``."""

    def __init__(self, message: str, crash_log: Path) -> None:
        super().__init__(message)
        self.crash_log = crash_log


# ---- preparing (validation and construction; writes nothing) -------------------------------
def _make_plant(spec: ResolvedScenario) -> Plant:
    cfg = spec.scenario.plant
    kwargs: dict[str, Any] = {} if cfg.substep is None else {"substep": cfg.substep}  # the two plants' optional settings
    if cfg.type == "rigid":
        from model.rigid import RigidPlant

        return RigidPlant(spec.params, spec.base_motion, **kwargs)
    try:
        from model.multibody import MultibodyPlant
    except ImportError as exc:
        raise ScenarioError(
            f"{spec.source}: plant.type = 'multibody': the multibody plant (model/multibody.py) cannot be imported: {exc}; "
            "use plant.type: rigid"
        ) from None
    if cfg.integrator is not None:
        kwargs["integrator"] = cfg.integrator
    return MultibodyPlant(spec.params, spec.base_motion, backend=cfg.backend, **kwargs)


def _lock_for_baseline(spec: ResolvedScenario, plant: Plant) -> None:
    """The uncontrolled run (the paper's Fig. 3) is a plant mode: the legs held at their home length."""
    if spec.scenario.controller.type != "uncontrolled":
        return
    try:
        plant.lock_legs(spec.params.home_leg_lengths)
    except PlantInputError as exc:
        raise ScenarioError(f"{spec.source}: controller.type = 'uncontrolled': {exc}") from None


def _fmu_path(spec: ResolvedScenario) -> Path:
    if spec.fmu_path is not None:
        return spec.fmu_path
    try:
        from fmu.build import ensure_fmu
    except ImportError as exc:
        raise ScenarioError(
            f"{spec.source}: controller.fmu is not set and the FMU builder (fmu/build.py) cannot be imported: {exc}; "
            "give controller.fmu the path of a built StewartController.fmu"
        ) from None
    try:
        return Path(ensure_fmu(spec.params))
    except Exception as exc:  # the builder's own error (no compiler, missing gains.json, ...) is the message
        raise ScenarioError(f"{spec.source}: building the controller FMU failed: {type(exc).__name__}: {exc}") from None


def _make_controller(spec: ResolvedScenario) -> tuple[Controller, Path | None]:
    cfg = spec.scenario.controller
    if cfg.type == "uncontrolled":
        return ZeroForces(), None
    path = _fmu_path(spec)
    from fmu.model_description import configuration_start_values  # the FMU's side of the named configurations

    # the named configuration's values go only into the FMU the project builds from its own gains: an FMU the scenario
    # names (e.g. one stewart-design wrote for another platform) runs its own start values; explicit values win in both
    named = configuration_start_values(spec.params, cfg.configuration) if cfg.fmu is None else {}
    parameters = {**named, **cfg.parameters}
    try:
        root = check_fmu_file(path)
        check_parameter_types(root, cfg.parameters)
        check_sample_period(root, cfg.parameters, spec.scenario.master.communication_step)
    except FmuFileError as exc:
        where = f"controller.fmu = '{cfg.fmu}'" if cfg.fmu is not None else "the built controller FMU"
        raise ScenarioError(f"{spec.source}: {where}: {exc}") from None
    try:
        controller = FMUController(path, parameters, instance_name=spec.name)
    except ValueError as exc:
        raise ScenarioError(f"{spec.source}: {exc}") from None
    try:
        controller.probe()
    except ControllerError as exc:
        controller.close()
        raise ScenarioError(f"{spec.source}: controller.parameters = {cfg.parameters!r}: the FMU refused them: {exc}") from None
    return controller, path


def prepare(spec: ResolvedScenario) -> PreparedRun:
    """Build plant, controller and master settings for one run (raises :class:`ScenarioError`)."""
    sc = spec.scenario
    noise = sc.realism.noise
    settings = MasterSettings(
        H=sc.master.communication_step,
        steps=spec.steps,
        ref_p=spec.params.home_position,
        measurement_delay_steps=sc.realism.measurement_delay_steps,
        noise=NoiseLevels(**noise.model_dump(exclude={"seed"})),
        noise_seed=noise.seed,
        actuator_time_constant=sc.realism.actuator_time_constant,
    )
    plant = _make_plant(spec)
    _lock_for_baseline(spec, plant)
    controller, path = _make_controller(spec)
    return PreparedRun(spec, plant, controller, settings, path, sha256(path) if path is not None else None)


def _prepare_all(specs: list[ResolvedScenario]) -> list[PreparedRun]:
    """Prepare every run before any is started (and close the controllers already built if one fails)."""
    prepared: list[PreparedRun] = []
    try:
        for s in specs:
            prepared.append(prepare(s))
    except BaseException:
        for p in prepared:
            p.controller.close()
        raise
    return prepared


def load(path: str | Path, duration: float | None = None, animation: bool | None = None) -> ResolvedScenario:
    """Load, override (``--duration``, ``--no-animation``) and resolve a scenario file."""
    scenario = load_scenario(path, {"duration": duration} if duration is not None else None)
    if animation is False:
        scenario = scenario.model_copy(update={"outputs": scenario.outputs.model_copy(update={"animation": False})})
    return resolve(scenario, path)


# ---- running ----------------------------------------------------------------------------
class _Progress:
    """tqdm bar over simulated time with the real-time factor; updated once per simulated second."""

    def __init__(self, run: PreparedRun, enabled: bool) -> None:
        from tqdm import tqdm

        H = run.settings.H
        self._every = max(1, round(1.0 / H))
        self._H = H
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
        if (k + 1) % self._every == 0:
            self._bar.update(self._every * self._H)
            wall = time.perf_counter() - self._t0
            self._bar.set_postfix_str(f"{(k + 1) * self._H / wall:.1f}x real time")

    def close(self) -> None:
        self._bar.close()


def _frame_stride(run: PreparedRun) -> tuple[int, float]:
    """(steps between animation frames, frame rate): the scenario's fps, lowered so that a run has at most ANIMATION_MAX_FRAMES."""
    H, steps = run.settings.H, max(run.settings.steps, 1)
    fps = min(float(run.spec.scenario.outputs.fps), ANIMATION_MAX_FRAMES / (steps * H))
    stride = max(1, math.ceil(1.0 / (fps * H) - 1e-9))
    return stride, 1.0 / (stride * H)


def _simulate(
    run: PreparedRun, folder: Path, progress: bool, stop: StopSignals | None, write: bool = True
) -> tuple[RunResult, RunSeries, int]:
    """The master's loop, timeseries.csv streamed into ``folder`` (only its header with ``write=False``); (result, in-memory series,
    rows written)."""
    ref_p = np.asarray(run.settings.ref_p)
    recorder = StreamingRecorder(
        folder / "timeseries.csv",
        run.settings.steps,
        run.settings.t0,
        run.settings.H,
        timeseries_header(ref_p),
        (lambda fh, rec: write_timeseries_rows(fh, rec, ref_p)) if write else (lambda fh, rec: None),
        frame_stride=_frame_stride(run)[0],
        plan=MetricPlan(
            run.settings.steps,
            run.settings.t0,
            run.settings.H,
            run.spec.window_period,
            run.spec.settled_at,
            run.settings.ref_p,
            run.spec.sigma_p,
            max(1, round(BASELINE_SPACING / run.settings.H)),
        ),
    )
    bar = _Progress(run, progress)
    try:
        result = run_cosimulation(run.plant, run.controller, run.settings, observer=recorder, progress=bar, should_stop=stop)
        series = recorder.finish()
    except BaseException:
        recorder.abandon()
        raise
    finally:
        bar.close()
    return result, series, recorder.rows_written


def _evaluate(
    run: PreparedRun, record: RunRecord | RunSeries, result: RunResult, timings: dict[str, float]
) -> tuple[Baseline | None, dict[str, Any]]:
    """The kinematic baseline (legs locked on the same base motion) and the metrics."""
    spec = run.spec
    a = time.perf_counter()
    stride = max(1, round(BASELINE_SPACING / run.settings.H))
    baseline = locked_leg_baseline(spec.params, spec.base_motion, record.t[::stride]) if len(record) else None
    ref_p = np.asarray(run.settings.ref_p)
    metrics = compute_metrics(record, run.settings.H, ref_p, spec.sigma_p, spec.window_period, spec.settled_at, baseline)
    metrics["real_time_factor"] = result.real_time_factor
    timings["baseline_and_metrics"] = time.perf_counter() - a
    return baseline, metrics


def _run_into(run: PreparedRun, folder: Path, final: Path, progress: bool, stop: StopSignals | None) -> RunOutcome:
    """Run the master and write one run's files into ``folder`` (a staging folder that becomes ``final``)."""
    started = time.perf_counter()
    folder.mkdir(parents=True, exist_ok=True)
    result, series, rows = _simulate(run, folder, progress, stop)
    timings: dict[str, float] = {f"loop_{k}": v for k, v in result.timings.items()}
    baseline, metrics = _evaluate(run, series, result, timings)
    files = _write_files(run, folder, series, baseline, result, timings)
    summary = _summary(run, result, metrics, timings, _file_table(folder, files, rows, baseline), time.perf_counter() - started)
    files.append(write_summary(folder / "summary.json", summary))
    return RunOutcome(final, result, series, metrics, summary, [final / f.name for f in files])


def run_prepared(run: PreparedRun, folder: Path, progress: bool = True, stop: StopSignals | None = None) -> RunOutcome:
    """Run the master, compute the metrics, write the run folder (staged, swapped in when complete; see ``cosim.execution.folder``)."""
    folder = Path(folder)
    try:
        with StagedRun(folder) as staged:
            outcome = _staged(staged, lambda: _run_into(run, staged.staging, folder, progress, stop))
            staged.commit()
    finally:
        run.controller.close()  # idempotent; the loop closes it too
    return outcome


def run_in_memory(spec: ResolvedScenario, progress: bool = False, stop: StopSignals | None = None) -> tuple[dict[str, Any], RunSeries]:
    """Prepare and run one resolved scenario without a run folder: (summary.json's content, the in-memory series).

    The same master loop, baseline and metrics as :func:`run_prepared` (so the same ``metrics``), but no time series,
    plots or animation are written (the recorder gets a throw-away folder for its CSV header only); what a sweep's
    case (``cosim.campaign.worker``) calls. ``summary["files"]`` is empty. Raises :class:`ScenarioError` like :func:`prepare`.
    """
    import tempfile

    run = prepare(spec)
    started = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="stewart-case-") as tmp:
            result, series, _ = _simulate(run, Path(tmp), progress, stop, write=False)
    finally:
        run.controller.close()
    timings: dict[str, float] = {f"loop_{k}": v for k, v in result.timings.items()}
    _, metrics = _evaluate(run, series, result, timings)
    summary = _summary(run, result, metrics, timings, [], time.perf_counter() - started)
    summary["files"] = []
    return summary, series


def _staged(staged: StagedRun, body: Any) -> Any:
    """``body()`` inside a staged run: a failed write becomes an :class:`OutputLocationError` (nothing swapped in), any
    other exception an :class:`InternalError` with its traceback in the staging folder's crash.log (kept)."""
    try:
        return body()
    except ScenarioError:
        raise
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO):
            raise OutputLocationError(
                f"--out {staged.target}: writing the outputs failed: {exc.strerror} ({exc.filename or 'a file'}); "
                "nothing was swapped in, the previous results (if any) are unchanged"
            ) from None
        raise InternalError(f"{type(exc).__name__}: {exc}", staged.crash_log(traceback.format_exc())) from exc
    except Exception as exc:
        raise InternalError(f"{type(exc).__name__}: {exc}", staged.crash_log(traceback.format_exc())) from exc


# ---- writing the run folder -------------------------------------------------------------------
def _write_files(
    run: PreparedRun, folder: Path, record: RunSeries, baseline: Baseline | None, result: RunResult, timings: dict[str, float]
) -> list[Path]:
    """Everything but summary.json (timeseries.csv is streamed already), each part timed into ``timings``."""
    outputs = run.spec.scenario.outputs
    a = time.perf_counter()
    files = [folder / "timeseries.csv", *write_tables(folder, None, baseline, np.asarray(run.settings.ref_p), result.controller_log)]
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


def _file_table(folder: Path, files: list[Path], timeseries_rows: int, baseline: Baseline | None) -> list[dict[str, Any]]:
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
    _, fps = _frame_stride(run)
    path = folder / "animation.html"
    with atomic_path(path) as tmp:
        write_animation(run.spec.params, fr["t"], fr["base_p"], fr["base_q"], fr["top_p"], fr["top_q"], tmp, fps=fps)
    timings["animation_frames"] = float(len(fr["t"]))
    return [path]


def _summary(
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


# ---- a scenario file ------------------------------------------------------------------------
def estimate(specs: list[ResolvedScenario]) -> tuple[int, int]:
    """([B] memory, [B] disk) the runs need beyond the libraries (``cosim.scenario.schema.MEMORY_PER_STEP``, ``DISK_PER_STEP``)."""
    steps = sum(s.steps for s in specs)
    extra = sum(12 * 2**20 if s.scenario.outputs.animation else 2 * 2**20 for s in specs)  # figures, animation, small files
    return steps * MEMORY_PER_STEP, steps * DISK_PER_STEP + extra


def _check_memory(specs: list[ResolvedScenario], need: int) -> None:
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return
    if need > available // 2:
        raise ScenarioError(
            f"{specs[0].source}: duration = {specs[0].scenario.duration!r}: the run keeps ~{need / 2**20:.0f} MiB of time series in memory "
            f"(cosim.scenario.schema.MEMORY_PER_STEP = {MEMORY_PER_STEP} B a step), "
            f"more than half of the {available / 2**20:.0f} MiB available"
        )


def run_scenario_file(
    path: str | Path,
    out: Path | None = None,
    duration: float | None = None,
    animation: bool | None = None,
    progress: bool = True,
) -> Outcomes:
    """Validate and run a scenario file (one outcome, or one per plant with ``compare``) into a staged folder.

    Order: validate (``ScenarioError``: nothing written), check ``--out`` (writable, room on the disk),
    build and probe every run, take the folder's lock, then run with SIGINT / SIGTERM / SIGHUP
    turned into a stop request (a ``compare`` run stops as a whole: the plants not started are
    ``skipped``), write everything into the staging folder and swap it in (``cosim.execution.folder``).
    """
    spec = load(path, duration, animation)
    folder = Path(out) if out is not None else Path("runs") / spec.name
    kinds = spec.scenario.compare
    specs = [spec.for_plant(k) for k in kinds] if kinds else [spec]
    memory, disk = estimate(specs)
    _check_memory(specs, memory)
    check_output_location(folder, disk)
    remove_stale_extractions()
    with StopSignals() as stop:
        runs = _prepare_all(specs)  # build everything before writing anything
        try:
            with StagedRun(folder) as staged:
                outcomes = _staged(staged, lambda: _run_all(runs, kinds, staged, folder, progress, stop))
                staged.commit()
        finally:
            for r in runs:
                r.controller.close()
    return outcomes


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


def crash_report(exc: BaseException) -> Path:
    """Write the traceback of an error outside a staged run (validation, building) to a temporary file; its path."""
    import tempfile

    fd, name = tempfile.mkstemp(prefix=f"stewart-run-{os.getpid()}-", suffix=f"-{CRASH_LOG}")
    with os.fdopen(fd, "w") as fh:
        fh.write("".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))
    return Path(name)


# ---- the summary text ------------------------------------------------------------------------
def _fmt(x: Any, unit: str = "", digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}{unit}"


def _times(ratio: float | None) -> str:
    """An attenuation ratio as '135x', or 'n/a' when there was nothing to attenuate."""
    return "n/a" if ratio is None else f"{_fmt(ratio)}x"


def summary_text(outcome: RunOutcome) -> str:
    """The one-screen summary printed at the end of a run."""
    s, m = outcome.summary, outcome.metrics
    tm = s["timings_s"]
    loop = sum(v for k, v in tm.items() if k.startswith("loop_")) or 1.0
    w, tr, rot, lf = m["window"], m["translation_error"], m["rotation"], m["leg_force"]
    lines = [
        f"{s['scenario_name']}: {s['plant']} plant, controller {s['controller']}: "
        + ("completed" if s["completed"] else f"STOPPED EARLY ({s['stop_reason']})"),
        f"  simulated {s['t_end_s']:.2f} s in {s['wall_time_s']:.1f} s: {_fmt(s['real_time_factor'], digits=3)}x real time "
        f"(plant {100 * tm['loop_plant'] / loop:.0f}%, controller {100 * tm['loop_controller'] / loop:.0f}%, "
        f"recording {100 * tm['loop_recording'] / loop:.0f}%); end to end {s['real_time_factor_end_to_end']['rendering_excluded']:.1f}x, "
        f"{s['real_time_factor_end_to_end']['with_rendering']:.1f}x with plots and animation",
        (
            f"  metric window: {w['count']} x {w['period_s']:.4g} s from t = {w['start_s']:.2f} s"
            if w["complete"]
            else f"  metric window: no whole {w['period_s']:.4g} s period after settling at {w['settled_at_s']:.1f} s: "
            "time-domain figures over what there is, no spectral split"
        ),
        f"  translation error: RMS {with_prefix(tr['rms_m'], LENGTH)}, peak {with_prefix(tr['peak_m'], LENGTH)}"
        + (
            f"; at 0 / sigma_p / 2 sigma_p: max {with_prefix(tr['internal_model_components_max_m'], LENGTH)}, "
            f"residual RMS {with_prefix(tr['residual_rms_m'], LENGTH)}"
            if "residual_rms_m" in tr
            else ""
        ),
        f"  rotation: RMS {_fmt(rot['rms_rad'], unit=' rad')}, peak {_fmt(rot['peak_rad'], unit=' rad')}; "
        f"attenuation vs legs locked: rotation {_times(m.get('rotation_attenuation'))}, "
        f"translation {_times(m.get('translation_attenuation'))}",
        (
            "  leg forces: none commanded (legs locked; their reaction forces are not recorded)"
            if s["controller"] == "uncontrolled"
            else f"  leg forces (window): peak {with_prefix(lf['peak_N'], FORCE)}, RMS {with_prefix(lf['rms_N'], FORCE)}; "
            f"whole run peak {with_prefix(lf['peak_whole_run_N'], FORCE)}"
        ),
        f"  end-stop hits {m['end_stop_hits']}; max cond(J_T) {_fmt(m['max_jacobian_cond'])}; "
        f"max closure residual {with_prefix(m['max_closure_residual_m'], LENGTH)}",
        f"  outputs: {outcome.folder}",
    ]
    return "\n".join(lines)
