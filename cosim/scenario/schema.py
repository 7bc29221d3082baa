"""The scenario file's schema: what one co-simulation run is (pydantic models, unknown keys rejected).

A scenario is a YAML mapping of these fields; ``cosim.scenario.loading`` reads and validates a file
against them, ``cosim.scenario.resolve`` turns a valid one into the objects a run needs. Every error
is a :class:`ScenarioError` whose message names the file, the field and the value, e.g.
``scenarios/x.yaml: plant.type = 'rigd': Input should be 'multibody' or 'rigid'``.

Units: SI everywhere (s, m, rad, N) except where the field name carries the unit
(``translation_amplitude_mm``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from model.parameters import DEFAULT_CONFIGURATION

__all__ = [
    "BaseMotionConfig",
    "ControllerConfig",
    "CsvBaseConfig",
    "MasterConfig",
    "MetricsConfig",
    "NoiseConfig",
    "OutputsConfig",
    "PaperWavesConfig",
    "PlantConfig",
    "PlantType",
    "RealismConfig",
    "Scenario",
    "ScenarioError",
    "SeaStateConfig",
    "StillBaseConfig",
    "ToneConfig",
]


def _no_bool(value: Any) -> Any:
    """Booleans are not numbers here (``duration: true`` would otherwise be 1 s)."""
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    return value


# every number of the schema: finite (no inf / nan, also not as the strings 'inf', 'nan') and not a boolean
FiniteFloat = Annotated[float, BeforeValidator(_no_bool), Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, BeforeValidator(_no_bool), Field(allow_inf_nan=False, gt=0)]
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


class ToneConfig(_Strict):
    """One sinusoid added to eq. (25): ``amplitude`` in m (x, y, z) or rad (alpha, beta, gamma) at ``period_s``."""

    axis: Literal["x", "y", "z", "alpha", "beta", "gamma"]
    amplitude: FiniteFloat
    period_s: PositiveFloat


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
    frequency_drift: tuple[PositiveFloat, PositiveFloat] = Field(
        (1.0, 1.0), description="[k_start, k_end]: every frequency scaled linearly from k_start to k_end from start to the run's end"
    )
    tones: list[ToneConfig] = Field(default_factory=list, description="components beyond eq. (25), e.g. a machinery heave")


class SeaStateConfig(_Strict):
    """An irregular sea: JONSWAP through the ship-like response of ``model.sea_state``, scaled to a leg excursion."""

    type: Literal["sea_state"]
    hs_m: PositiveFloat = Field(2.5, description="[m] significant wave height")
    tp_s: PositiveFloat = Field(8.0, description="[s] peak period")
    gamma: FiniteFloat = Field(3.3, ge=1, description="JONSWAP peak enhancement (1 = Pierson-Moskowitz)")
    heading_deg: FiniteFloat = Field(135.0, description="[deg] waves relative to the bow, 180 = head seas")
    seed: Annotated[int, BeforeValidator(_no_bool)] = Field(1, ge=0, description="random phases (numpy Generator seed)")
    start: FiniteFloat = Field(40.0, ge=0, description="[s] quiet until then")
    ramp_time: FiniteFloat = Field(5.0, ge=0, description="[s] smooth ramp-in")
    max_leg_excursion_mm: PositiveFloat = Field(45.0, description="[mm] largest leg excursion with the top held at home")


class CsvBaseConfig(_Strict):
    """Tabulated base poses (columns t, x, y, z, alpha, beta, gamma in s, m, rad); path relative to the scenario file."""

    type: Literal["csv"]
    path: Path
    scale: FiniteFloat = Field(1.0, gt=0, description="multiplies every pose column: the same sea, bigger or smaller")


class StillBaseConfig(_Strict):
    """The base at rest at the origin."""

    type: Literal["still"]


BaseMotionConfig = Annotated[PaperWavesConfig | SeaStateConfig | CsvBaseConfig | StillBaseConfig, Field(discriminator="type")]


class ControllerConfig(_Strict):
    """The controller FMU (built with ``fmu.build.ensure_fmu`` unless ``fmu`` names a file), or legs locked at home."""

    type: Literal["fmu", "uncontrolled"] = "fmu"
    configuration: str = Field(
        DEFAULT_CONFIGURATION,
        description="named controller configuration (model.parameters.CONFIGURATIONS): its parameter values are set in the FMU "
        "the project builds (fmu unset), under any explicit controller.parameters; an FMU named by fmu runs its own start values",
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
    base_velocity_m_s: FiniteFloat = Field(0.0, ge=0, description="on base.v (world)")
    base_angular_velocity_rad_s: FiniteFloat = Field(0.0, ge=0, description="on base.omega (body)")
    base_acceleration_m_s2: FiniteFloat = Field(0.0, ge=0, description="on base.a (world)")
    base_angular_acceleration_rad_s2: FiniteFloat = Field(0.0, ge=0, description="on base.omega_dot (body)")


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

    @model_validator(mode="after")
    def _distinct_plants(self) -> Scenario:
        if self.compare is not None and len(set(self.compare)) != len(self.compare):
            raise ValueError(f"compare = {self.compare!r}: each plant at most once (each runs into its own sub-folder)")
        return self

    @model_validator(mode="after")
    def _name_is_a_folder_name(self) -> Scenario:
        if self.name is not None and (why := folder_name_problem(self.name)):
            raise ValueError(f"name = {self.name!r}: {why} (the default run folder is runs/<name>/)")
        return self


def folder_name_problem(name: str) -> str | None:
    """Why ``name`` cannot be one folder's name (None when it can): empty, '.' or '..', a path separator or a NUL."""
    if not name.strip():
        return "empty"
    if name in (".", ".."):
        return "not a folder name"
    if any(c in name for c in "/\\\0"):
        return "holds a path separator or a NUL character"
    return None
