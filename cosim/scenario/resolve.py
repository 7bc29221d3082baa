"""Resolving a validated scenario into what a run needs (:class:`ResolvedScenario`): parameters with the plant
overrides applied, the base motion, the FMU path, the metric window, the step count within the run's limits.
Writes nothing; every problem is a ``ScenarioError`` naming the file, the field and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from cosim.scenario.base_csv import read_base_csv
from cosim.scenario.design_fields import design_field_problems
from cosim.scenario.schema import CsvBaseConfig, PaperWavesConfig, PlantType, Scenario, ScenarioError, SeaStateConfig
from model.base_motion import BaseMotion, PaperWaves, StillBase
from model.parameters import ParameterError, StewartParameters
from model.sea_state import SeaStateError, sea_state_motion

__all__ = ["DISK_PER_STEP", "MAX_STEPS", "MEMORY_PER_STEP", "ResolvedScenario", "resolve", "window_period"]

MAX_STEPS = 20_000_000
"""Most communication steps a run may have (limits time and memory, see ``cosim.execution.prepare.estimate``): 55 h of
simulated time at H = 10 ms."""
MEMORY_PER_STEP = 8
"""[B] memory a run keeps per step: only the kinematic baseline (time and top pose, 64 B a sample every 0.1 s, one
sample per 10 steps at H = 10 ms); the metrics and the figures are accumulated in fixed-size state (``cosim.metrics.online``)."""
DISK_PER_STEP = 1100
"""[B] disk per step: timeseries.csv (70 columns of ``%.10g``, measured ~925 B) and the run's 80 B spill file (``cosim.recorder``)."""


@dataclass(frozen=True)
class ResolvedScenario:
    """A validated scenario with everything derived from it that a run needs.

    ``fmu_path`` is the FMU the scenario names (``controller.fmu``: it runs its own start values), None when the
    project builds it from its own gains. ``params`` has the plant overrides applied (the FMU gets the same object: the payload
    stays unknown to the controller because the controller only uses the design mass).
    ``window_period`` [s] is the length of one metric window: the base-motion period
    (lcm of its component periods) made a multiple of 2 pi / sigma_p so that 0, sigma_p and
    2 sigma_p fall on exact DFT bins. ``settled_at`` [s] is where the first window may start.
    """

    scenario: Scenario
    source: Path
    name: str
    params: StewartParameters
    base_motion: BaseMotion
    sigma_p: float
    window_period: float
    settled_at: float
    steps: int
    fmu_path: Path | None
    built_fmu: Path | None = None
    """a copy of the FMU the project builds for ``params`` (a sweep's worker gets one): run as if built here."""

    def for_plant(self, plant_type: PlantType) -> ResolvedScenario:
        """The same scenario on another plant (used by ``compare``)."""
        plant = self.scenario.plant.model_copy(update={"type": plant_type})
        scenario = self.scenario.model_copy(update={"plant": plant, "compare": None})
        return ResolvedScenario(**{**self.__dict__, "scenario": scenario})


def resolve(scenario: Scenario, source: str | Path) -> ResolvedScenario:
    """Check everything that needs files or parameters and build the run's objects (writes nothing)."""
    source = Path(source)
    here = source.parent
    params = _parameters(scenario, source)
    base_motion, sigma_p, period, waves_settled = _base_motion(scenario, source, params, here)
    H = scenario.master.communication_step
    _check_timing(scenario, source, params, H)
    fmu_path = None
    if scenario.controller.type == "fmu" and scenario.controller.fmu is not None:
        fmu_path = (here / scenario.controller.fmu).resolve()
        if not fmu_path.is_file():
            raise ScenarioError(f"{source}: controller.fmu = '{scenario.controller.fmu}': file not found (looked for {fmu_path})")
    if scenario.controller.type == "uncontrolled" and scenario.controller.parameters:
        raise ScenarioError(
            f"{source}: controller.parameters = {scenario.controller.parameters!r}: only meaningful with controller.type = 'fmu'"
        )
    settled_at = max(waves_settled, params.payload.ramp_time) + scenario.metrics.settling_time
    return ResolvedScenario(
        scenario=scenario,
        source=source,
        name=scenario.name or source.stem,
        params=params,
        base_motion=base_motion,
        sigma_p=sigma_p,
        window_period=period,
        settled_at=settled_at,
        steps=round(scenario.duration / H),
        fmu_path=fmu_path,
    )


def _parameters(scenario: Scenario, source: Path) -> StewartParameters:
    cfg = scenario.controller
    names_fmu = cfg.type == "fmu" and cfg.fmu is not None
    problems = design_field_problems(scenario.plant.parameters, names_fmu, "configuration" in cfg.model_fields_set)
    if problems:
        raise ScenarioError("\n".join(f"{source}: {p}" for p in problems))
    try:
        params = StewartParameters().with_updates(scenario.plant.parameters)
    except ParameterError as exc:
        detail = str(exc).split("\n", 1)[-1]
        lines = [f"{source}: plant.parameters.{line.strip()}" for line in detail.splitlines()]
        raise ScenarioError("\n".join(lines)) from None
    name = scenario.controller.configuration
    known = params.controller.configurations
    if name not in known:
        raise ScenarioError(f"{source}: controller.configuration = {name!r}: unknown configuration (one of {', '.join(sorted(known))})")
    return params.with_updates({"controller": {"configuration": name}})


_AXES = ("x", "y", "z", "alpha", "beta", "gamma")


def _base_motion(scenario: Scenario, source: Path, params: StewartParameters, here: Path) -> tuple[BaseMotion, float, float, float]:
    """(motion, sigma_p [rad/s], metric window [s], time the waves are fully in [s])."""
    cfg = scenario.base_motion
    if isinstance(cfg, PaperWavesConfig):
        sigma = cfg.sigma_p if cfg.sigma_p is not None else params.sigma_p
        ax, ay, az = cfg.translation_amplitude_mm
        motion: BaseMotion = PaperWaves(
            sigma_p=sigma,
            translation_amplitude=(ax * 1e-3, ay * 1e-3, az * 1e-3),
            translation_ratio=cfg.translation_ratio,
            rotation_amplitude=cfg.rotation_amplitude_rad,
            rotation_ratio=cfg.rotation_ratio,
            start=cfg.start,
            ramp_time=cfg.ramp_time,
            frequency_drift=cfg.frequency_drift,
            drift_time=max(scenario.duration - cfg.start, 1e-9),
            tones=tuple((_AXES.index(t.axis), t.amplitude, 2 * math.pi / t.period_s / sigma) for t in cfg.tones),
        )
        amplitudes = cfg.translation_amplitude_mm + cfg.rotation_amplitude_rad
        ratios = [r for a, r in zip(amplitudes, cfg.translation_ratio + cfg.rotation_ratio, strict=True) if a != 0.0]
        ratios += [2 * math.pi / t.period_s / sigma for t in cfg.tones if t.amplitude != 0.0]
        try:
            period = window_period(sigma, ratios)
        except ValueError as exc:
            raise ScenarioError(f"{source}: base_motion.*_ratio = {ratios}: {exc}") from None
        return motion, sigma, period, cfg.start + cfg.ramp_time
    if isinstance(cfg, SeaStateConfig):
        try:
            motion = sea_state_motion(
                cfg.seed,
                hs=cfg.hs_m,
                tp=cfg.tp_s,
                gamma=cfg.gamma,
                heading_deg=cfg.heading_deg,
                duration=scenario.duration,
                start=cfg.start,
                ramp_time=cfg.ramp_time,
                max_excursion=cfg.max_leg_excursion_mm * 1e-3,
                params=params,
            )
        except SeaStateError as exc:
            raise ScenarioError(f"{source}: base_motion: {exc}") from None
        return motion, params.sigma_p, window_period(params.sigma_p, []), cfg.start + cfg.ramp_time
    if isinstance(cfg, CsvBaseConfig):
        try:
            motion = read_base_csv(here / cfg.path, scenario.duration, cfg.scale)  # the rows the run needs
        except ValueError as exc:
            raise ScenarioError(f"{source}: base_motion.path = '{cfg.path}': {exc}") from None
        return motion, params.sigma_p, window_period(params.sigma_p, []), 0.0
    return StillBase(), params.sigma_p, window_period(params.sigma_p, []), 0.0


def window_period(sigma_p: float, ratios: list[float]) -> float:
    """[s] Smallest time that is a whole number of periods of 2 pi / sigma_p and of every component ``c sigma_p``.

    The ratios must be (close to) rational with small denominators: ``c = a / b`` has
    period ``(2 pi / sigma_p) b / a``; the lcm of such numbers is ``lcm(b) / gcd(a)`` times
    ``2 pi / sigma_p`` (1 is always included so that sigma_p has an exact DFT bin).
    """
    fractions = [Fraction(1)]
    for c in ratios:
        if c <= 0:
            raise ValueError(f"frequency ratio {c} must be positive")
        f = Fraction(c).limit_denominator(100)
        if abs(float(f) - c) > 1e-9 * c:
            raise ValueError(f"frequency ratio {c} is not a ratio of small integers: the motion has no period to build windows on")
        fractions.append(f)
    num_gcd = 0
    den_lcm = 1
    for f in fractions:
        num_gcd = math.gcd(num_gcd, f.numerator)
        den_lcm = math.lcm(den_lcm, f.denominator)
    return 2 * math.pi / sigma_p * den_lcm / num_gcd


def _check_timing(scenario: Scenario, source: Path, params: StewartParameters, H: float) -> None:
    steps = scenario.duration / H
    if abs(steps - round(steps)) > 1e-9 * max(steps, 1.0):
        raise ScenarioError(f"{source}: duration = {scenario.duration!r}: must be a whole number of communication steps H = {H} s")
    if round(steps) > MAX_STEPS:
        raise ScenarioError(
            f"{source}: duration = {scenario.duration!r}: {round(steps):.4g} communication steps of H = {H} s; "
            f"at most {MAX_STEPS:.4g} (cosim.scenario.resolve.MAX_STEPS: ~{MAX_STEPS * MEMORY_PER_STEP / 2**30:.1f} GiB of memory, "
            f"~{MAX_STEPS * DISK_PER_STEP / 2**30:.0f} GiB of timeseries.csv)"
        )
    delay = scenario.realism.measurement_delay_steps
    if delay > max(round(steps), 1):
        raise ScenarioError(
            f"{source}: realism.measurement_delay_steps = {delay!r}: longer than the run ({round(steps)} steps); "
            "the controller would never see a measurement"
        )
    substep = scenario.plant.substep
    if substep is not None and substep > H * (1 + 1e-12):
        raise ScenarioError(f"{source}: plant.substep = {substep!r}: must not exceed master.communication_step = {H} s")
