"""Prepare, run and write one scenario: what ``cosim/run.py`` (``stewart-run``) and ``cosim/bench.py`` call.

Data flows one way: scenario file -> :func:`load` (a ``ResolvedScenario``) -> :func:`prepare`
(a :class:`PreparedRun`: plant, controller and master settings built and checked, the
controller FMU built with ``fmu.build.ensure_fmu`` if it is missing or stale; nothing written,
any problem a ``ScenarioError``) -> :func:`run_prepared` (the master with a progress bar, the
kinematic baseline and the metrics, then the run folder: timeseries.csv,
uncontrolled_baseline.csv, controller_log.txt, the Fig. 3-5 PNGs, animation.html,
summary.json; a :class:`RunOutcome`) -> :func:`summary_text` (the one-screen summary).
:func:`run_scenario_file` does all of it for a file, once per plant of ``compare: [rigid,
multibody]`` into sub-folders plus comparison.json / comparison.png (``cosim.comparison``).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.comparison import write_comparison
from cosim.fmu_controller import FMUController
from cosim.master import Controller, ControllerError, LockedLegs, MasterSettings, NoiseLevels, RunResult, run_cosimulation
from cosim.metrics import Baseline, compute_metrics, locked_leg_baseline
from cosim.outputs import library_versions, write_summary, write_tables
from cosim.recorder import Recorder, RunRecord
from cosim.scenario import ResolvedScenario, ScenarioError, load_scenario, resolve
from model.plant import Plant

__all__ = [
    "BASELINE_SPACING",
    "OUTPUT_FILES",
    "PreparedRun",
    "RunOutcome",
    "load",
    "prepare",
    "run_prepared",
    "run_scenario_file",
    "summary_text",
]

BASELINE_SPACING = 0.1  # [s] the kinematic baseline is sampled every 0.1 s (500 points per 50 s window: whole periods, a small CSV)
OUTPUT_FILES = (
    "timeseries.csv",
    "uncontrolled_baseline.csv",
    "summary.json",
    "controller_log.txt",
    "animation.html",
    "fig3_uncontrolled.png",
    "fig4_controlled.png",
    "fig5_leg_forces.png",
    "comparison.json",
    "comparison.png",
)


@dataclass
class PreparedRun:
    """A run with every object built and checked, nothing written yet."""

    spec: ResolvedScenario
    plant: Plant
    controller: Controller
    settings: MasterSettings
    fmu_path: Path | None


@dataclass
class RunOutcome:
    """What a finished (or stopped) run produced."""

    folder: Path
    result: RunResult
    record: RunRecord
    metrics: dict[str, Any]
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)


# ---- preparing (validation and construction; writes nothing) -------------------------------
def _make_plant(spec: ResolvedScenario) -> Plant:
    cfg = spec.scenario.plant
    kwargs = {} if cfg.substep is None else {"substep": cfg.substep}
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
        return LockedLegs(spec.params), None
    path = _fmu_path(spec)
    from fmu.model_description import configuration_start_values  # the FMU's side of the named configurations

    parameters = {**configuration_start_values(spec.params, cfg.configuration), **cfg.parameters}  # explicit values win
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
        ref_p=tuple(spec.params.home_position),
        measurement_delay_steps=sc.realism.measurement_delay_steps,
        noise=NoiseLevels(**noise.model_dump(exclude={"seed"})),
        noise_seed=noise.seed,
        actuator_time_constant=sc.realism.actuator_time_constant,
    )
    plant = _make_plant(spec)
    controller, path = _make_controller(spec)
    return PreparedRun(spec, plant, controller, settings, path)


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


def _clear(folder: Path) -> None:
    for name in OUTPUT_FILES:
        (folder / name).unlink(missing_ok=True)


def _simulate(run: PreparedRun, progress: bool) -> tuple[RunResult, RunRecord]:
    """The master's loop, recorded."""
    recorder = Recorder(run.settings.steps)
    bar = _Progress(run, progress)
    try:
        result = run_cosimulation(run.plant, run.controller, run.settings, observer=recorder, progress=bar)
    finally:
        bar.close()
    return result, recorder.record()


def _evaluate(run: PreparedRun, record: RunRecord, result: RunResult, timings: dict[str, float]) -> tuple[Baseline | None, dict[str, Any]]:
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


def run_prepared(run: PreparedRun, folder: Path, progress: bool = True) -> RunOutcome:
    """Run the master, compute the metrics, write the run folder."""
    started = time.perf_counter()
    folder.mkdir(parents=True, exist_ok=True)
    _clear(folder)
    result, record = _simulate(run, progress)
    timings: dict[str, float] = {f"loop_{k}": v for k, v in result.timings.items()}
    baseline, metrics = _evaluate(run, record, result, timings)
    files = _write_files(run, folder, record, baseline, result, timings)
    summary = _summary(run, result, metrics, timings, files, time.perf_counter() - started)
    files.append(write_summary(folder / "summary.json", summary))
    return RunOutcome(folder, result, record, metrics, summary, files)


# ---- writing the run folder -------------------------------------------------------------------
def _write_files(
    run: PreparedRun, folder: Path, record: RunRecord, baseline: Baseline | None, result: RunResult, timings: dict[str, float]
) -> list[Path]:
    """Everything but summary.json, each part timed into ``timings``."""
    outputs = run.spec.scenario.outputs
    a = time.perf_counter()
    files = write_tables(folder, record, baseline, np.asarray(run.settings.ref_p), result.controller_log)
    timings["write_csv"] = time.perf_counter() - a
    if outputs.plots and len(record):
        a = time.perf_counter()
        files += _write_plots(run, folder, record, baseline)
        timings["plots"] = time.perf_counter() - a
    if outputs.animation and len(record) > 1:
        a = time.perf_counter()
        files += _write_animation(run, folder, record, timings)
        timings["animation"] = time.perf_counter() - a
    return files


def _write_plots(run: PreparedRun, folder: Path, record: RunRecord, baseline: Baseline | None) -> list[Path]:
    from cosim import plots  # matplotlib's import is part of the plotting time

    sc = run.spec.scenario
    title = f"{run.spec.name}: {sc.plant.type} plant"
    return plots.plot_run(record, baseline, np.asarray(run.settings.ref_p), title, sc.controller.type != "uncontrolled", folder)


def _write_animation(run: PreparedRun, folder: Path, record: RunRecord, timings: dict[str, float]) -> list[Path]:
    """animation.html, or a note on stderr (and ``animation_skipped`` in the timings) when meshcat is missing."""
    try:
        from cosim.animation import write_animation
    except ImportError as exc:
        timings["animation_skipped"] = 0.0
        print(f"animation skipped: cosim/animation.py cannot be imported ({exc})", file=sys.stderr)
        return []
    r, fps = record, run.spec.scenario.outputs.fps
    path = write_animation(run.spec.params, r.t, r.base_p, r.base_q, r.top_p, r.top_q, folder / "animation.html", fps=fps)
    return [Path(path)]


def _summary(
    run: PreparedRun, result: RunResult, metrics: dict[str, Any], timings: dict[str, float], files: list[Path], elapsed: float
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
        "files": [f.name for f in files] + ["summary.json"],
    }


# ---- a scenario file ------------------------------------------------------------------------
def run_scenario_file(
    path: str | Path, out: Path | None = None, duration: float | None = None, animation: bool | None = None, progress: bool = True
) -> list[RunOutcome]:
    """Validate and run a scenario file (one outcome, or one per plant with ``compare``)."""
    spec = load(path, duration, animation)
    folder = Path(out) if out is not None else Path("runs") / spec.name
    kinds = spec.scenario.compare
    if not kinds:
        (prepared,) = _prepare_all([spec])
        return [run_prepared(prepared, folder, progress)]
    runs = _prepare_all([spec.for_plant(k) for k in kinds])  # build everything before writing anything
    outcomes = {kind: run_prepared(p, folder / kind, progress) for kind, p in zip(kinds, runs, strict=True)}
    folder.mkdir(parents=True, exist_ok=True)
    records = {k: o.record for k, o in outcomes.items()}
    write_comparison(folder, records, {k: o.metrics for k, o in outcomes.items()}, np.asarray(spec.params.home_position))
    return list(outcomes.values())


# ---- the summary text ------------------------------------------------------------------------
def _fmt(x: Any, scale: float = 1.0, unit: str = "", digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "n/a"
    return f"{x * scale:.{digits}g}{unit}"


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
        f"  translation error: RMS {_fmt(tr['rms_m'], 1e3, ' mm')}, peak {_fmt(tr['peak_m'], 1e3, ' mm')}"
        + (
            f"; at 0 / sigma_p / 2 sigma_p: max {_fmt(tr['internal_model_components_max_m'], 1e3, ' mm')}, "
            f"residual RMS {_fmt(tr['residual_rms_m'], 1e3, ' mm')}"
            if "residual_rms_m" in tr
            else ""
        ),
        f"  rotation: RMS {_fmt(rot['rms_rad'], unit=' rad')}, peak {_fmt(rot['peak_rad'], unit=' rad')}; "
        f"attenuation vs legs locked: rotation {_times(m.get('rotation_attenuation'))}, "
        f"translation {_times(m.get('translation_attenuation'))}",
        (
            "  leg forces: none commanded (legs locked; their reaction forces are not recorded)"
            if s["controller"] == "uncontrolled"
            else f"  leg forces (window): peak {_fmt(lf['peak_N'], unit=' N')}, RMS {_fmt(lf['rms_N'], unit=' N')}; "
            f"whole run peak {_fmt(lf['peak_whole_run_N'], unit=' N')}"
        ),
        f"  end-stop hits {m['end_stop_hits']}; max cond(J_T) {_fmt(m['max_jacobian_cond'])}; "
        f"max closure residual {_fmt(m['max_closure_residual_m'], unit=' m')}",
        f"  outputs: {outcome.folder}",
    ]
    return "\n".join(lines)
