"""Preparing a run: the plant, the controller FMU (built with ``fmu.build.ensure_fmu`` if missing or stale, checked,
probed) and the master settings, every problem a ``ScenarioError``; nothing is written. With a
:class:`cosim.execution.reuse.RunReuse` (a sweep's worker) the FMU is unpacked once per content and the plant reset
instead of rebuilt where the plant key allows."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.execution.reuse import RunReuse
from cosim.fmu_check import FmuFileError, fmu_check, sha256
from cosim.fmu_controller import FMUController
from cosim.fmu_unpacked import UnpackedFMU
from cosim.master import CommunicationStepError, Controller, ControllerError, MasterSettings, NoiseLevels, ZeroForces
from cosim.scenario.loading import load_scenario
from cosim.scenario.resolve import DISK_PER_STEP, MEMORY_PER_STEP, ResolvedScenario, resolve
from cosim.scenario.schema import ScenarioError
from model.plant import Plant, PlantInputError

__all__ = ["PreparedRun", "check_memory", "controller_fmu_path", "estimate", "load", "prepare", "prepare_all"]


@dataclass
class PreparedRun:
    """A run with every object built and checked, nothing written yet."""

    spec: ResolvedScenario
    plant: Plant
    controller: Controller
    settings: MasterSettings
    fmu_path: Path | None
    fmu_sha256: str | None = None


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


def controller_fmu_path(spec: ResolvedScenario) -> Path:
    if spec.fmu_path is not None:
        return spec.fmu_path
    if spec.built_fmu is not None:
        return spec.built_fmu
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


def _make_controller(spec: ResolvedScenario, reuse: RunReuse | None) -> tuple[Controller, Path | None, str | None]:
    cfg = spec.scenario.controller
    if cfg.type == "uncontrolled":
        return ZeroForces(), None, None
    path = controller_fmu_path(spec)
    from fmu.configuration_values import configuration_start_values  # the FMU's side of the named configurations

    parameters = dict(cfg.parameters)  # a named FMU runs its own start values, under the explicit ones only
    if spec.fmu_path is None:  # the FMU the project builds from its own gains: the configuration's values, explicit ones win
        parameters = {**configuration_start_values(spec.params, cfg.configuration), **cfg.parameters}
    where = f"controller.fmu = '{cfg.fmu}'" if cfg.fmu is not None else "the built controller FMU"
    sha = sha256(path)
    unpacked: UnpackedFMU | None = None
    if reuse is None:
        problems = fmu_check(path, cfg.parameters)
    else:  # the file checked once, when first unpacked; the parameters every time
        try:
            unpacked = reuse.unpacked(path, sha)
        except FmuFileError as exc:
            raise ScenarioError(f"{spec.source}: {where}: {'; '.join(exc.problems)}") from None
        problems = unpacked.check(cfg.parameters)
    if problems:
        raise ScenarioError(f"{spec.source}: {where}: {'; '.join(problems)}")
    try:
        controller = FMUController(path, parameters, instance_name=spec.name, unpacked=unpacked)
    except (FmuFileError, ValueError) as exc:
        raise ScenarioError(f"{spec.source}: {exc}") from None
    try:
        controller.probe(0.0, spec.scenario.master.communication_step)  # the run starts at t = 0 (MasterSettings.t0)
    except CommunicationStepError as exc:
        controller.close()
        raise ScenarioError(f"{spec.source}: {exc}") from None
    except ControllerError as exc:
        controller.close()
        raise ScenarioError(f"{spec.source}: controller.parameters = {cfg.parameters!r}: the FMU refused them: {exc}") from None
    return controller, path, sha


def prepare(spec: ResolvedScenario, reuse: RunReuse | None = None) -> PreparedRun:
    """Build plant, controller and master settings for one run (raises :class:`ScenarioError`); with ``reuse``, on the FMUs
    and the plant it keeps (the same bits as a fresh run)."""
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
    plant = _make_plant(spec) if reuse is None else reuse.plant(spec, _make_plant)
    _lock_for_baseline(spec, plant)
    controller, path, sha = _make_controller(spec, reuse)
    return PreparedRun(spec, plant, controller, settings, path, sha)


def prepare_all(specs: list[ResolvedScenario]) -> list[PreparedRun]:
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


def estimate(specs: list[ResolvedScenario]) -> tuple[int, int]:
    """([B] memory, [B] disk) the runs need beyond the libraries (``cosim.scenario.resolve.MEMORY_PER_STEP``, ``DISK_PER_STEP``)."""
    steps = sum(s.steps for s in specs)
    extra = sum(12 * 2**20 if s.scenario.outputs.animation else 2 * 2**20 for s in specs)  # figures, animation, small files
    return steps * MEMORY_PER_STEP, steps * DISK_PER_STEP + extra


def check_memory(specs: list[ResolvedScenario], need: int) -> None:
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return
    if need > available // 2:
        raise ScenarioError(
            f"{specs[0].source}: duration = {specs[0].scenario.duration!r}: the run keeps ~{need / 2**20:.0f} MiB of time series in memory "
            f"(cosim.scenario.resolve.MEMORY_PER_STEP = {MEMORY_PER_STEP} B a step), "
            f"more than half of the {available / 2**20:.0f} MiB available"
        )
