"""The scenario file: what one co-simulation run is, validated before anything runs.

A scenario is a YAML mapping (schema below, unknown keys rejected). :func:`load_scenario`
reads and validates it; :func:`resolve` turns it into the objects a run needs
(:class:`ResolvedScenario`: parameters with the plant overrides applied, the base motion,
the FMU path, the metric window). Every error is a :class:`ScenarioError` whose message
names the file, the field and the value, e.g.
``scenarios/x.yaml: plant.type = 'rigd': Input should be 'multibody' or 'rigid'``.
Nothing is written before validation passes.

Units: SI everywhere (s, m, rad, N) except where the field name carries the unit
(``translation_amplitude_mm``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from model.base_motion import BaseMotion, PaperWaves, StillBase, TabulatedBaseMotion
from model.parameters import DEFAULT_CONFIGURATION, ParameterError, StewartParameters

__all__ = [
    "BaseMotionConfig",
    "ControllerConfig",
    "MasterConfig",
    "MetricsConfig",
    "NoiseConfig",
    "OutputsConfig",
    "PlantConfig",
    "RealismConfig",
    "ResolvedScenario",
    "Scenario",
    "ScenarioError",
    "format_validation",
    "load_scenario",
    "resolve",
]

MAX_STEPS = 20_000_000
"""Most communication steps a run may have (limits time and memory, see :func:`run_estimate`): 55 h of simulated time at H = 10 ms."""
MEMORY_PER_STEP = 8
"""[B] memory a run keeps per step: only the kinematic baseline (time and top pose, 64 B a sample every 0.1 s, one
sample per 10 steps at H = 10 ms); the metrics and the figures are accumulated in fixed-size state (``cosim.metrics.online``)."""
DISK_PER_STEP = 1100
"""[B] disk per step: timeseries.csv (70 columns of ``%.10g``, measured ~925 B) and the run's 80 B spill file (``cosim.recorder``)."""


def _no_bool(value: Any) -> Any:
    """Booleans are not numbers here (``duration: true`` would otherwise be 1 s)."""
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    return value


# every number of the schema: finite (no inf / nan, also not as the strings 'inf', 'nan') and not a boolean
FiniteFloat = Annotated[float, BeforeValidator(_no_bool), Field(allow_inf_nan=False)]
StrictInt = Annotated[int, BeforeValidator(_no_bool)]
PlantType = Literal["multibody", "rigid"]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]


class ScenarioError(ValueError):
    """A scenario that cannot run; the message names the file, the field and the value."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PlantConfig(_Strict):
    """Which plant, its integration substep, and parameter overrides (``StewartParameters.with_updates``)."""

    type: PlantType = "multibody"
    substep: FiniteFloat | None = Field(None, gt=0, description="[s] plant integration substep inside H; None = the plant's default")
    integrator: Literal["rk4", "rk3", "rk2", "euler"] | None = Field(
        None, description="multibody plant only: Runge-Kutta method per substep; None = the plant's default (rk3)"
    )
    backend: Literal["auto", "compiled", "python"] = Field(
        "auto", description="multibody plant only: integration loop in C++ (compiled), in Python, or compiled when it can be built"
    )
    parameters: dict[str, Any] = Field(default_factory=dict, description="nested overrides, e.g. {payload: {mass: 6.5}}")

    @model_validator(mode="after")
    def _finite_overrides(self) -> PlantConfig:
        def walk(value: Any, where: str) -> None:
            if isinstance(value, dict):
                for k, v in value.items():
                    walk(v, f"{where}.{k}")
            elif isinstance(value, list | tuple):
                for i, v in enumerate(value):
                    walk(v, f"{where}[{i}]")
            elif isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"{where} = {value!r}: must be a finite number")
            elif isinstance(value, str) and value.strip().lower().lstrip("+-") in ("inf", "infinity", "nan"):
                raise ValueError(f"{where} = {value!r}: must be a finite number")

        walk(self.parameters, "parameters")
        return self

    @model_validator(mode="after")
    def _multibody_options(self) -> PlantConfig:
        if self.type == "rigid" and (self.integrator is not None or self.backend != "auto"):
            raise ValueError(
                "integrator and backend are options of the multibody plant (the rigid plant integrates eq. 3 with RK4 in Python)"
            )
        return self


class PaperWavesConfig(_Strict):
    """Paper eq. (25) on the base (defaults are the paper's amplitudes and frequency ratios)."""

    type: Literal["paper"] = "paper"
    translation_amplitude_mm: Vec3 = (0.0, 0.0, 5.0)
    translation_ratio: Vec3 = Field((1.0, 1.0, 1.0), description="frequency multiples of sigma_p for x, y, z")
    rotation_amplitude_rad: Vec3 = (0.125, 0.25, 0.1)
    rotation_ratio: Vec3 = Field((0.5, 1.0, 0.2), description="frequency multiples of sigma_p for alpha, beta, gamma")
    sigma_p: FiniteFloat | None = Field(None, gt=0, description="[rad/s] fundamental; None = the parameters' sigma_p")
    start: FiniteFloat = Field(0.0, ge=0, description="[s] time the waves start")
    ramp_time: FiniteFloat = Field(0.0, ge=0, description="[s] smooth ramp-in of the wave amplitude")


class CsvBaseConfig(_Strict):
    """Tabulated base poses (columns t, x, y, z, alpha, beta, gamma in s, m, rad); path relative to the scenario file."""

    type: Literal["csv"]
    path: Path


class StillBaseConfig(_Strict):
    """The base at rest at the origin."""

    type: Literal["still"]


BaseMotionConfig = Annotated[PaperWavesConfig | CsvBaseConfig | StillBaseConfig, Field(discriminator="type")]


class ControllerConfig(_Strict):
    """The controller FMU (built with ``fmu.build.ensure_fmu`` unless ``fmu`` names a file), or legs locked at home."""

    type: Literal["fmu", "uncontrolled"] = "fmu"
    configuration: str = Field(
        DEFAULT_CONFIGURATION,
        description="named controller configuration (model.parameters.CONFIGURATIONS): its parameter values are set in the FMU, "
        "under any explicit controller.parameters",
    )
    fmu: Path | None = Field(None, description="path to a .fmu (relative to the scenario file); None = build the project's FMU")
    parameters: dict[str, Annotated[float, Field(allow_inf_nan=False)] | bool] = Field(
        default_factory=dict, description="FMU parameter start values by variable name (booleans only for Boolean variables)"
    )


class MasterConfig(_Strict):
    """Communication step of the master."""

    communication_step: FiniteFloat = Field(0.01, gt=0, description="[s] H; the FMU samples at T = params.controller.sample_period")


class NoiseConfig(_Strict):
    """Gaussian measurement noise (standard deviations) on the controller's inputs; seeded."""

    seed: StrictInt = Field(0, ge=0, description="seed of the noise generator (numpy needs it >= 0)")
    top_position_m: FiniteFloat = Field(0.0, ge=0)
    top_rotation_rad: FiniteFloat = Field(0.0, ge=0, description="small rotation per axis, applied in the body frame")
    top_velocity_m_s: FiniteFloat = Field(0.0, ge=0)
    top_angular_velocity_rad_s: FiniteFloat = Field(0.0, ge=0)
    base_position_m: FiniteFloat = Field(0.0, ge=0)
    base_rotation_rad: FiniteFloat = Field(0.0, ge=0)


class RealismConfig(_Strict):
    """Imperfections between plant and controller; all off by default."""

    measurement_delay_steps: StrictInt = Field(0, ge=0, description="whole communication steps of delay on the controller's inputs")
    noise: NoiseConfig = NoiseConfig()
    actuator_time_constant: FiniteFloat = Field(0.0, ge=0, description="[s] first-order lag between FMU force and plant force; 0 = none")


class MetricsConfig(_Strict):
    """Where the metric windows start: ``settling_time`` after the waves are fully ramped in."""

    settling_time: FiniteFloat = Field(25.0, ge=0, description="[s] after wave start + ramp (and payload ramp) before the first window")


class OutputsConfig(_Strict):
    """What the run folder gets besides timeseries.csv and summary.json."""

    plots: bool = True
    animation: bool = True
    fps: StrictInt = Field(15, gt=0, le=120, description="[1/s] animation frame rate")


class Scenario(_Strict):
    """One co-simulation run (or, with ``compare``, the same run on several plants)."""

    name: str | None = Field(None, description="default: the file name without .yaml")
    description: str = ""
    duration: FiniteFloat = Field(gt=0, description="[s] simulated time")
    plant: PlantConfig = PlantConfig()
    base_motion: BaseMotionConfig = PaperWavesConfig()
    controller: ControllerConfig = ControllerConfig()
    master: MasterConfig = MasterConfig()
    realism: RealismConfig = RealismConfig()
    metrics: MetricsConfig = MetricsConfig()
    outputs: OutputsConfig = OutputsConfig()
    compare: list[PlantType] | None = Field(None, min_length=2, description="run once per plant type and compare")


@dataclass(frozen=True)
class ResolvedScenario:
    """A validated scenario with everything derived from it that a run needs.

    ``params`` has the plant overrides applied (the FMU gets the same object: the payload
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

    def for_plant(self, plant_type: PlantType) -> ResolvedScenario:
        """The same scenario on another plant (used by ``compare``)."""
        plant = self.scenario.plant.model_copy(update={"type": plant_type})
        scenario = self.scenario.model_copy(update={"plant": plant, "compare": None})
        return ResolvedScenario(**{**self.__dict__, "scenario": scenario})


# ---- loading -------------------------------------------------------------------------
def _field_path(loc: tuple[Any, ...]) -> str:
    parts: list[str] = []
    for i, item in enumerate(loc):
        # pydantic puts the discriminator tag of a tagged union into the location: drop it
        if i > 0 and loc[i - 1] == "base_motion" and item in ("paper", "csv", "still"):
            continue
        parts.append(f"[{item}]" if isinstance(item, int) else ("." if parts else "") + str(item))
    return "".join(parts) or "(root)"


def format_validation(
    source: Path, exc: ValidationError, schema: str = "scenario", field_path: Callable[[tuple[Any, ...]], str] = _field_path
) -> str:
    """One line per error, naming the file, the field (``field_path`` of pydantic's location) and the value."""
    lines = []
    for err in exc.errors():
        field = field_path(err["loc"])
        if err["type"] == "missing":
            lines.append(f"{source}: {field}: required field is missing")
        elif err["type"] == "extra_forbidden":
            lines.append(f"{source}: {field} = {err.get('input')!r}: unknown key (not part of the {schema} schema)")
        else:
            lines.append(f"{source}: {field} = {err.get('input')!r}: {err['msg']}")
    return "\n".join(lines)


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a mapping with the same key twice (PyYAML keeps the last one silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:
                continue  # unhashable key: the base constructor reports it
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, f"found duplicate key {key!r}", key_node.start_mark
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file; ``overrides`` replace top-level keys (e.g. ``{"duration": 2.0}``).

    The file must be UTF-8 YAML without duplicate keys.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file (byte {exc.start}: {raw[exc.start : exc.start + 1]!r})") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a mapping of scenario fields, got {type(data).__name__}")
    data = {**data, **(overrides or {})}
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation(path, exc)) from None


# ---- resolving -----------------------------------------------------------------------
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
        )
        amplitudes = cfg.translation_amplitude_mm + cfg.rotation_amplitude_rad
        ratios = [r for a, r in zip(amplitudes, cfg.translation_ratio + cfg.rotation_ratio, strict=True) if a != 0.0]
        try:
            period = window_period(sigma, ratios)
        except ValueError as exc:
            raise ScenarioError(f"{source}: base_motion.*_ratio = {ratios}: {exc}") from None
        return motion, sigma, period, cfg.start + cfg.ramp_time
    if isinstance(cfg, CsvBaseConfig):
        try:
            motion = _csv_motion(here / cfg.path)
        except ValueError as exc:
            raise ScenarioError(f"{source}: base_motion.path = '{cfg.path}': {exc}") from None
        return motion, params.sigma_p, window_period(params.sigma_p, []), 0.0
    return StillBase(), params.sigma_p, window_period(params.sigma_p, []), 0.0


def _csv_motion(path: Path) -> TabulatedBaseMotion:
    """TabulatedBaseMotion.from_csv with the checks it leaves to numpy: at least two rows, every value finite."""
    import warnings

    import numpy as np

    try:
        with path.open(encoding="utf-8") as fh:
            fh.readline()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # numpy warns on an empty file; the row count below says it
                data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except (OSError, ValueError) as exc:  # UnicodeDecodeError is a ValueError
        raise ValueError(f"cannot read base-motion CSV {path}: {exc}") from None
    if data.shape[0] < 2:
        raise ValueError(f"base-motion CSV {path}: {data.shape[0]} data row(s) under the header; need at least 2")
    if not np.all(np.isfinite(data)):
        row = int(np.argwhere(~np.isfinite(data))[0][0])
        raise ValueError(f"base-motion CSV {path}: data row {row + 1} has a value that is not finite")
    try:
        return TabulatedBaseMotion.from_csv(path)
    except (IndexError, TypeError) as exc:
        raise ValueError(f"base-motion CSV {path}: {exc}") from None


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
            f"at most {MAX_STEPS:.4g} (cosim.scenario.schema.MAX_STEPS: ~{MAX_STEPS * MEMORY_PER_STEP / 2**30:.1f} GiB of memory, "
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
    if scenario.controller.type == "fmu":
        T = params.controller.sample_period
        ratio = max(H, T) / min(H, T)
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ScenarioError(
                f"{source}: master.communication_step = {H!r}: the controller samples every T = {T} s; H must be T / N or N T"
            )
