"""The platform file: a user's own Stewart platform, its sea and the uncertainty its controller must hold.

A platform file is a YAML mapping with three sections (unknown keys refused, every error names the file, the field
and the value, e.g. ``gangway.yaml: platform.legs.stroke = -0.9: Input should be greater than 0``)::

    platform:   # the parameter object's gravity, home_position, top, base, legs, and controller.sample_period
      gravity: 9.81                       # [m/s^2], default 9.85 (the paper's)
      home_position: [0.0, 0.0, 2.2]      # [m] top centre over the base centre (required)
      top: {mass: 3000.0, inertia: [1900.0, 1900.0, 3800.0], radius: 1.6, anchor_gap: 1.5708}
      base: {radius: 2.6, anchor_gap: 0.5236}
      legs: {cylinder_mass: 220.0, piston_mass: 110.0, damping: 2500.0, stroke: 0.9,
             force_limit: 60000.0, cylinder_radius: 0.14, piston_radius: 0.08}
      controller: {sample_period: 0.01}   # [s] optional, default 0.01 s (the FMU's; the host's step must be T / N or N T)
    sea:        # the deck motion to design for: eq. (25)'s shape (frequency ratios 0.5, 1, 0.2 for roll, pitch, yaw)
      sigma_p: 0.8                                   # [rad/s]
      translation_amplitude_m: [0.0, 0.0, 0.45]      # [m] (a scenario's base_motion takes mm)
      rotation_amplitude_rad: [0.04, 0.06, 0.015]    # [rad] roll, pitch, yaw
      frequency_range: [0.8, 0.8]                    # [rad/s] optional, default [sigma_p, sigma_p]
    design:     # the uncertainty the design must hold
      payload_max: 1500.0               # [kg] added mass unknown to the controller, anywhere in 0..payload_max
      damping_range: [1000.0, 5000.0]   # [N s/m] actuator damping
      leg_mass_factor: [0.7, 1.3]       # times the nominal leg masses
      payload_offset: [0.0, 0.0, 0.0]   # [m] optional: the payload's CoM in the top frame
      payload_inertia: [0.0, 0.0, 0.0]  # [kg m^2] optional: about its own CoM
      payload_ramp_time: 30.0           # [s] optional: the payload is ramped in over this time in main.yaml
      actuator_time_constant: 0.0       # [s] optional: first-order actuator lag to tolerate (0 = none)
      delay_steps: 1                    # optional: samples of measurement delay to tolerate
      alpha: 0.5                        # [1/s] optional D-region half-plane; absent = fmu.design.region_rule
      rho: 80.0                         # [rad/s] optional D-region disk radius
      theta: 1.2217                     # [rad] optional D-region sector half-angle

Under ``platform:`` every field of ``top``, ``base`` and ``legs`` is a field of :class:`model.parameters.StewartParameters`
with the same name and unit (as in a scenario's ``plant.parameters``); the fields of the example above are required, the
others (``thickness``, the legs' CoM and rod fractions) default to the parameter object's, except the plates'
``thickness``, which defaults to 8 % of their radius (the paper platform's proportion). ``sigma_p``, ``payload`` and the
controller's design fields are refused there: they live in ``sea:`` and ``design:``. SI units throughout.

:func:`load_platform` reads and validates a file into a :class:`Platform`; :meth:`Platform.parameters` is the parameter
object the design works on (no payload: it is unknown to the controller).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from fmu.variables import check_parameter
from model.parameters import BasePlatform, LegParameters, ParameterError, StewartParameters, TopPlatform

__all__ = ["DesignSection", "Platform", "PlatformError", "SeaSection", "load_platform", "parse_platform"]

PLATE_THICKNESS_FRACTION = 0.08
"""a plate's visual thickness, when the file gives none, as a fraction of its radius (the paper's top: 10 mm at 125 mm)."""


class PlatformError(ValueError):
    """A platform file that cannot be designed for; the message names the file, the field and the value."""


def _no_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    return value


Number = Annotated[float, BeforeValidator(_no_bool), Field(allow_inf_nan=False)]
Positive = Annotated[float, BeforeValidator(_no_bool), Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, BeforeValidator(_no_bool), Field(ge=0, allow_inf_nan=False)]
Vec3 = tuple[Number, Number, Number]
Range = tuple[NonNegative, NonNegative]

_REQUIRED = {
    "top": ("mass", "inertia", "radius", "anchor_gap"),
    "base": ("radius", "anchor_gap"),
    "legs": ("cylinder_mass", "piston_mass", "damping", "stroke", "force_limit", "cylinder_radius", "piston_radius"),
}
_ELSEWHERE = {
    "sigma_p": "the sea's frequency is sea.sigma_p",
    "payload": "the payload is design.payload_max (with design.payload_offset, payload_inertia, payload_ramp_time)",
}
_CONTROLLER_ELSEWHERE = {"alpha": "design.alpha", "rho": "design.rho", "theta": "design.theta", "design_payload": "design.payload_max"}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ControllerSection(_Strict):
    """The controller's sample period and what its workspace governor lets ride with the deck first."""

    sample_period: Positive = Field(0.01, description="[s] T")
    workspace_priority: Literal["translation", "rotation"] = Field(
        "translation",
        description="what the workspace governor lets ride with the deck first when the sea asks for more stroke than the "
        "legs have (fmu/CONTROLLER.md, step 0): 'translation' keeps the attitude compensated, 'rotation' the position; "
        "report.md's check at the governor's poses says which corners of the uncertainty set each holds",
    )

    @model_validator(mode="before")
    @classmethod
    def _design_fields_elsewhere(cls, data: Any) -> Any:
        for key in data if isinstance(data, dict) else ():
            if key in _CONTROLLER_ELSEWHERE:
                raise ValueError(f"controller.{key} is not accepted under platform: it is {_CONTROLLER_ELSEWHERE[key]}")
            if key not in cls.model_fields:
                accepted = " and ".join(f"controller.{name}" for name in cls.model_fields)
                raise ValueError(f"controller.{key} is not accepted under platform: only {accepted} are")
        return data


class PlatformSection(_Strict):
    """The mechanism: the parameter object's fields of the same names."""

    gravity: Positive = Field(9.85, description="[m/s^2]")
    home_position: Vec3
    top: TopPlatform
    base: BasePlatform
    legs: LegParameters
    controller: ControllerSection = ControllerSection()

    @model_validator(mode="before")
    @classmethod
    def _required_and_elsewhere(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        for key, why in _ELSEWHERE.items():
            if key in data:
                raise ValueError(f"{key} is not accepted under platform: {why}")
        missing = [
            f"{part}.{name}"
            for part, names in _REQUIRED.items()
            if isinstance(data.get(part), dict)
            for name in names
            if name not in data[part]
        ]
        if missing:
            raise ValueError(f"required field(s) missing: {', '.join('platform.' + m for m in missing)}")
        data = dict(data)
        for part in ("top", "base"):
            if isinstance(data.get(part), dict) and "thickness" not in data[part] and isinstance(data[part].get("radius"), int | float):
                data[part] = {**data[part], "thickness": PLATE_THICKNESS_FRACTION * float(data[part]["radius"])}
        return data


class SeaSection(_Strict):
    """The deck motion to design for: eq. (25) with these amplitudes at this fundamental."""

    sigma_p: Positive = Field(description="[rad/s] fundamental frequency")
    translation_amplitude_m: Vec3 = Field(description="[m] x, y, z")
    rotation_amplitude_rad: Vec3 = Field(description="[rad] roll, pitch, yaw")
    frequency_range: tuple[Positive, Positive] | None = Field(None, description="[rad/s]; default [sigma_p, sigma_p]")

    @model_validator(mode="after")
    def _range(self) -> SeaSection:
        lo, hi = self.band
        if not lo <= self.sigma_p <= hi:
            raise ValueError(f"sea.frequency_range = {[lo, hi]}: must be increasing and hold sigma_p = {self.sigma_p}")
        if any(abs(a) >= 1.0 for a in self.rotation_amplitude_rad):
            raise ValueError(f"sea.rotation_amplitude_rad = {list(self.rotation_amplitude_rad)}: each must be below 1 rad")
        return self

    @property
    def band(self) -> tuple[float, float]:
        """[rad/s] the frequency range, [sigma_p, sigma_p] unless given."""
        return self.frequency_range if self.frequency_range is not None else (self.sigma_p, self.sigma_p)


class DesignSection(_Strict):
    """The uncertainty the design must hold, the imperfections to tolerate, and an optional fixed D-region."""

    payload_max: NonNegative = Field(description="[kg] unknown added mass, anywhere in 0..payload_max")
    damping_range: Range = Field(description="[N s/m] actuator damping, low and high")
    leg_mass_factor: tuple[Positive, Positive] = Field(description="low and high multiple of the nominal leg masses")
    payload_offset: Vec3 = Field((0.0, 0.0, 0.0), description="[m] the payload's CoM in the top frame")
    payload_inertia: Vec3 = Field((0.0, 0.0, 0.0), description="[kg m^2] the payload's principal inertia about its CoM")
    payload_ramp_time: NonNegative = Field(30.0, description="[s] ramp-in time of the payload in main.yaml")
    actuator_time_constant: NonNegative = Field(0.0, description="[s] first-order actuator lag to tolerate")
    delay_steps: Annotated[int, BeforeValidator(_no_bool), Field(ge=0, le=5)] = Field(1, description="samples of delay")
    alpha: Positive | None = Field(None, description="[1/s] D-region half-plane Re(s) < -alpha")
    rho: Positive | None = Field(None, description="[rad/s] D-region disk radius")
    theta: Positive | None = Field(None, lt=math.pi / 2, description="[rad] D-region conic sector half-angle")

    @model_validator(mode="after")
    def _ranges(self) -> DesignSection:
        for name in ("damping_range", "leg_mass_factor"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"design.{name} = {[lo, hi]}: the low end must not exceed the high end")
        if self.alpha is not None and self.rho is not None and self.alpha >= self.rho:
            raise ValueError(f"design.alpha = {self.alpha}: the half-plane must reach inside the disk (alpha < rho = {self.rho})")
        return self


class PlatformFile(_Strict):
    """The whole file."""

    platform: PlatformSection
    sea: SeaSection
    design: DesignSection


@dataclass(frozen=True)
class Platform:
    """A validated platform file: its sections, its source and the parameter object for the design."""

    source: Path
    mechanism: PlatformSection
    sea: SeaSection
    design: DesignSection

    def parameter_updates(self) -> dict[str, Any]:
        """The platform as ``StewartParameters.with_updates`` overrides (no payload, no design choices)."""
        m = self.mechanism
        return {
            "gravity": m.gravity,
            "sigma_p": self.sea.sigma_p,
            "home_position": list(m.home_position),
            "top": m.top.model_dump(mode="json"),
            "base": m.base.model_dump(mode="json"),
            "legs": m.legs.model_dump(mode="json"),
            "controller": {"sample_period": m.controller.sample_period},
        }

    def parameters(self, controller: dict[str, Any] | None = None) -> StewartParameters:
        """The parameter object of this platform (sea's sigma_p, design payload = payload_max), with ``controller`` overrides."""
        updates = self.parameter_updates()
        updates["controller"] = {**updates["controller"], "design_payload": self.design.payload_max, **(controller or {})}
        try:
            return StewartParameters().with_updates(updates)
        except ParameterError as exc:
            raise PlatformError(f"{self.source}: {str(exc).replace('invalid parameters in overrides:', 'the platform:')}") from None

    def payload(self) -> dict[str, Any]:
        """The payload of the design case (``payload_max`` with its offset, inertia and ramp) for ``plant.parameters``."""
        d = self.design
        return {
            "mass": d.payload_max,
            "offset": list(d.payload_offset),
            "inertia": list(d.payload_inertia),
            "ramp_time": d.payload_ramp_time,
        }


def _field(loc: tuple[Any, ...]) -> str:
    out = ""
    for item in loc:
        out += f"[{item}]" if isinstance(item, int) else ("." if out else "") + str(item)
    return out or "(root)"


def _value_at(data: Any, loc: tuple[Any, ...]) -> Any:
    for item in loc:
        try:
            data = data[item]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def _format(source: Path, exc: ValidationError, data: dict[str, Any]) -> str:
    lines = []
    for err in exc.errors():
        loc, msg = tuple(err["loc"]), err["msg"].removeprefix("Value error, ")
        if err["type"] == "missing":
            lines.append(f"{source}: {_field(loc)}: required field is missing")
        elif err["type"] == "extra_forbidden":
            lines.append(f"{source}: {_field(loc)} = {err.get('input')!r}: unknown field (not part of the platform file)")
        elif err["type"] == "value_error" and " = " in msg.split(":")[0]:
            lines.append(f"{source}: {msg}")  # a check across fields: its message names them
        else:
            lines.append(f"{source}: {_field(loc)} = {_value_at(data, loc)!r}: {msg}")
    return "\n".join(lines)


def _yaml(source: Path, text: str) -> Any:
    """Parse YAML refusing a mapping key given twice (PyYAML would keep the last silently)."""

    def mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
        pairs = loader.construct_pairs(node, deep=True)
        keys = [k for k, _ in pairs]
        twice = sorted({str(k) for k in keys if keys.count(k) > 1})
        if twice:
            raise PlatformError(f"{source}: line {node.start_mark.line + 1}: field(s) {', '.join(twice)} given twice")
        return dict(pairs)

    class _Loader(yaml.SafeLoader):
        """A SafeLoader whose mappings go through ``mapping``."""

    _Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
    try:
        return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise PlatformError(f"{source}: not valid YAML: {exc}") from None


def parse_platform(data: Any, source: Path) -> Platform:
    """Validate the mapping ``data`` read from ``source`` (named in every error)."""
    if not isinstance(data, dict):
        raise PlatformError(f"{source}: expected a mapping with sections platform, sea and design, got {type(data).__name__}")
    try:
        spec = PlatformFile.model_validate(data)
    except ValidationError as exc:
        raise PlatformError(_format(source, exc, data)) from None
    platform = Platform(source, spec.platform, spec.sea, spec.design)
    _within_fmu_ranges(platform, platform.parameters())  # parameters(): the checks across fields (home, rods, J_T)
    return platform


def _within_fmu_ranges(platform: Platform, params: StewartParameters) -> None:
    """The mechanism's values the controller FMU takes as parameters must lie in its ranges (``PARAMETER_RANGES``): refused
    here, naming the platform file's field, rather than after the synthesis when the FMU is built."""
    legs = params.legs
    fields = [
        ("platform.top.mass", "m_design", params.top.mass),
        ("platform.gravity", "g", params.gravity),
        ("platform.legs.force_limit", "f_max", legs.force_limit),
        ("platform.legs.cylinder_mass", "ff.cylinder_mass", legs.cylinder_mass),
        ("platform.legs.piston_mass", "ff.piston_mass", legs.piston_mass),
        ("platform.controller.sample_period", "T", params.controller.sample_period),
        ("platform.top.radius", "anchor.top", float(np.max(np.abs(params.top_anchors)))),
        ("platform.base.radius", "anchor.base", float(np.max(np.abs(params.base_anchors)))),
    ]
    for name, fmu_name, value in fields:
        try:
            check_parameter(fmu_name, value)
        except ValueError as exc:
            raise PlatformError(f"{platform.source}: {name} = {value:.6g}: outside the controller FMU's range ({exc})") from None


def load_platform(path: str | Path) -> Platform:
    """Read and validate a platform file (UTF-8 YAML); raises :class:`PlatformError` naming file, field and value."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise PlatformError(f"{path}: cannot read the platform file: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise PlatformError(f"{path}: not a UTF-8 text file (byte {exc.start})") from None
    return parse_platform(_yaml(path, text), path)
