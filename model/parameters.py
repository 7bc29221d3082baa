"""The one parameter object of the Stewart platform.

Every number that describes the mechanism or the controller design lives here: the
plant, the LMI synthesis, the FMU's parameter start values and the URDF are all
generated from a :class:`StewartParameters` instance. Defaults are the paper's Table I
plus the documented choices of ``DESIGN.md`` (base ring, leg masses, damping, stroke,
force limit). All values are SI (m, kg, s, rad, N).

Overrides come from a scenario's ``plant.parameters`` (:meth:`StewartParameters.with_updates`);
validation errors name the field and the value.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from model.estimator_settings import FeedForwardAdaptation, FrequencyTracking

__all__ = [
    "CONFIGURATIONS",
    "DEFAULT_CONFIGURATION",
    "RESONATORS",
    "ControllerConfiguration",
    "ControllerDesign",
    "FeedForward",
    "FeedForwardAdaptation",
    "FrequencyTracking",
    "LegParameters",
    "PaperRotation",
    "ParameterError",
    "Payload",
    "RotationDesign",
    "StewartParameters",
    "TopPlatform",
    "WorkspaceManagement",
]


class ParameterError(ValueError):
    """A parameter set that cannot describe a working platform (names the field)."""


Vec3 = tuple[float, float, float]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


def _check_inertia(name: str, diag: Vec3, allow_zero: bool) -> Vec3:
    lo = 0.0 if allow_zero else 1e-300
    if any(not math.isfinite(x) or x < lo for x in diag):
        raise ValueError(f"{name} must be {'non-negative' if allow_zero else 'positive'} and finite, got {diag}")
    a, b, c = diag
    tol = 1e-12 * max(a + b + c, 1e-300)
    if a + b < c - tol or b + c < a - tol or a + c < b - tol:
        raise ValueError(f"{name} {diag} violates the triangle inequality (I_i <= I_j + I_k)")
    return diag


class TopPlatform(_Frozen):
    """Top platform (the end effector) of paper Table I."""

    mass: float = Field(1.36, gt=0, description="[kg] design mass m")
    inertia: Vec3 = Field((1.705e-4, 1.705e-4, 3.408e-4), description="[kg m^2] principal inertia I_m about the centre")
    radius: float = Field(0.125, gt=0, description="[m] anchor ring radius r_T")
    anchor_gap: float = Field(math.pi / 2, gt=0, lt=2 * math.pi / 3, description="[rad] gap a_T between paired anchors")
    thickness: float = Field(0.010, gt=0, description="[m] visual plate thickness")

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, v: Vec3) -> Vec3:
        return _check_inertia("top.inertia", v, allow_zero=False)


class BasePlatform(_Frozen):
    """Base (ship-deck) ring. Not in the paper: a co-author's later work uses r_B/r_T = 1.4, a_B = pi/6."""

    radius: float = Field(0.175, gt=0, description="[m] anchor ring radius r_B")
    anchor_gap: float = Field(math.pi / 6, gt=0, lt=2 * math.pi / 3, description="[rad] gap a_B between paired anchors")
    thickness: float = Field(0.012, gt=0, description="[m] visual plate thickness")


class LegParameters(_Frozen):
    """U-P-S legs: cylinder on the universal joint, piston on the prismatic actuator.

    Masses and CoM fractions are DESIGN.md defaults; the thin-rod inertias use a rod of
    ``rod_length_fraction`` times the home leg length. Damping, stroke and force limit are
    our choices for a lab-scale hexapod (small electric linear actuators).
    """

    cylinder_mass: float = Field(0.20, gt=0, description="[kg]")
    piston_mass: float = Field(0.10, gt=0, description="[kg]")
    cylinder_com_fraction: float = Field(0.25, gt=0, lt=1, description="CoM of the cylinder from the base anchor, in home leg lengths")
    piston_com_fraction: float = Field(0.75, gt=0, lt=1, description="piston CoM from the base anchor at home, in home leg lengths")
    rod_length_fraction: float = Field(0.5, gt=0, le=1, description="thin-rod length for the inertias, in home leg lengths")
    damping: float = Field(2.0, ge=0, description="[N s/m] viscous damping of the prismatic actuator")
    stroke: float = Field(0.060, gt=0, description="[m] usable stroke either side of the home length")
    force_limit: float = Field(200.0, gt=0, description="[N] actuator force limit |f_i|")
    velocity_limit: float | None = Field(None, gt=0, description="[m/s] actuator speed limit |l_i'|; None = none")
    cylinder_radius: float = Field(0.014, gt=0, description="[m] visual radius of the cylinder")
    piston_radius: float = Field(0.008, gt=0, description="[m] visual radius of the piston rod")


class Payload(_Frozen):
    """Added load unknown to the controller (paper: +6.5 kg). Point mass at the top centre by default."""

    mass: float = Field(0.0, ge=0, description="[kg]")
    offset: Vec3 = Field((0.0, 0.0, 0.0), description="[m] CoM offset in the top frame")
    inertia: Vec3 = Field((0.0, 0.0, 0.0), description="[kg m^2] principal inertia about its own CoM")
    ramp_time: float = Field(0.0, ge=0, description="[s] time over which the payload is ramped in (0 = at once)")

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, v: Vec3) -> Vec3:
        return _check_inertia("payload.inertia", v, allow_zero=True)


RESONATORS = 4
"""resonators per rotation axis in the FMU (``rot.ratio[1..4]``); a configuration without an internal model leaves them off."""


class PaperRotation(_Frozen):
    """Eq. (22) alone, the same gains on every axis, designed for the paper's bare top (fmu/DESIGN_NOTES.md).

    The leg forces carrying the weight are held over T while the top turns (a destabilising torque
    about z), which leaves k2 a narrow window on the bare top with the payload; k1 is the stiffest
    that keeps the rigid loaded loop's spectral radius <= 0.97.
    """

    kind: Literal["paper"] = "paper"
    k1: float = Field(1.1, gt=0, description="[N m] quaternion gain of eq. (22)")
    k2: float = Field(0.0335, gt=0, description="[N m s] angular-rate gain of eq. (22)")


class RotationDesign(_Frozen):
    """Rotation gains designed on the mechanism (fmu/design/rotation.py): per axis, on the top's I_m plus the
    legs' effective inertia and the actuators' rotational damping, by pole placement of the sampled loop
    with an internal model of the deck's rotation frequencies (eq. 25: 0.2, 0.5 and 1 sigma_p, plus the
    harmonic 2 sigma_p). The values are the most aggressive that keep the six-axis loop inside the bound
    over the whole uncertainty set, one sample of delay included (fmu/DESIGN_NOTES.md)."""

    kind: Literal["mechanism"] = "mechanism"
    natural_frequency: float = Field(20.0, gt=0, description="[rad/s] of the closed-loop PD pair")
    damping_ratio: float = Field(0.95, gt=0, lt=1, description="of the closed-loop PD pair")
    resonator_decay: float = Field(1.0, gt=0, description="[1/s] decay rate of each closed-loop resonator pair")
    ratios: tuple[float, float, float, float] = Field((0.2, 0.5, 1.0, 2.0), description="resonator frequencies, multiples of sigma_r")

    @field_validator("ratios")
    @classmethod
    def _ratios(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if any(not (math.isfinite(r) and r > 0) for r in v) or len(set(v)) != len(v):
            raise ValueError(f"ratios must be distinct positive multiples of sigma_r, got {v}")
        return v


class FeedForward(_Frozen):
    """Feed-forwards of the legs' dynamics (fmu/CONTROLLER.md, steps 7b, 7c and 7d); all off unless set.

    Step 7b: the actuators' damping of the leg rates the deck's own motion causes. Step 7c: the legs' own weight carried by
    the top, from estimates of the cylinder and piston masses (their CoMs from :class:`LegParameters`' fractions and the
    home leg lengths); 0 and 0 = off. Step 7d (``leg_inertia``): the legs' inertia as the deck's measured twist and
    acceleration swing them, with the thin-rod inertias of those mass estimates (:func:`fmu.feedforward.leg_inertia_estimates`).
    """

    damping: float = Field(0.0, ge=0, description="[N s/m] estimate of the actuators' viscous damping; 0 = off")
    base_twist_source: Literal["off", "poses", "inputs"] = Field(
        "off", description="where the deck's twist comes from: off, differences of consecutive base poses, or inputs base.v / base.omega"
    )
    cylinder_mass: float = Field(0.0, ge=0, allow_inf_nan=False, description="[kg] estimate of each leg's cylinder mass; 0 = off")
    piston_mass: float = Field(0.0, ge=0, allow_inf_nan=False, description="[kg] estimate of each leg's piston mass; 0 = off")
    leg_inertia: bool = Field(False, description="with a leg mass > 0: the legs' inertia under the deck's measured motion too (step 7d)")

    @model_validator(mode="after")
    def _source_when_on(self) -> FeedForward:
        if self.damping > 0 and self.base_twist_source == "off":
            raise ValueError("feed_forward.damping > 0 needs a base_twist_source ('poses' or 'inputs')")
        return self


class WorkspaceManagement(_Frozen):
    """The reference governor that keeps every leg off its end stops (fmu/CONTROLLER.md, step 0; fmu/workspace.py).

    The usable leg range is the home length +- ``legs.stroke`` less ``margin``; the governor also keeps cond_1 of the
    dimensionless J_T (as the FMU's own check) at the reference pose below ``cond_limit`` and, with ``legs.velocity_limit``,
    the leg rates below it. ``priority``: which part of the reference rides with the deck first (the other only when that
    alone cannot keep the legs in range). Its fractions rise at up to ``rate`` and fall at up to ``release_rate``.
    """

    enabled: bool = Field(True, description="the governor is on")
    margin: float = Field(0.003, ge=0, description="[m] kept from each end of the usable leg range")
    look_ahead: float = Field(
        0.2, ge=0, description="[s] horizon of the leg-length prediction from the deck's twist and acceleration (fmu/CONTROLLER.md, step 0)"
    )
    rate: float = Field(4.0, gt=0, description="[1/s] largest rate of a riding fraction while it rises (the reference rides more)")
    release_rate: float = Field(
        0.5,
        gt=0,
        description="[1/s] largest rate of a riding fraction while it falls (the reference returns toward the set one): a "
        "release sweeps the reference across the whole ride, where a fast one outruns the top's tracking (fmu/DESIGN_NOTES.md, "
        "'Workspace management')",
    )
    acceleration: float = Field(80.0, gt=0, description="[1/s^2] largest acceleration of the riding fractions")
    cond_limit: float = Field(
        18.0,
        gt=1,
        description="largest cond_1 of the dimensionless J_T (the FMU's own conditioning, model.scale) accepted at the governed "
        "reference pose, the same for a platform of any size: on the paper platform (12.7 at home) beyond about 19 the held "
        "load's geometric stiffness there takes the six-axis loop out of its checked bound (fmu/DESIGN_NOTES.md, 'Workspace "
        "management')",
    )
    priority: Literal["translation", "rotation"] = Field("translation", description="what rides with the deck first")


class ControllerConfiguration(_Frozen):
    """A named set of controller settings (selected by ``controller.configuration`` in a scenario)."""

    description: str
    rotation: PaperRotation | RotationDesign = Field(discriminator="kind")
    feed_forward: FeedForward = FeedForward()
    workspace: WorkspaceManagement = WorkspaceManagement()
    jacobian_lead: float = Field(
        0.0,
        ge=0.0,
        le=2.0,
        description="[samples] step 6's poses: the top and deck advanced along their twists (fmu/hold_pose.py)",
    )


CONFIGURATIONS: dict[str, ControllerConfiguration] = {
    "paper": ControllerConfiguration(
        description="the paper's controller: eq. (22) alone on the bare top (k1 = 1.1 N m, k2 = 0.0335 N m s on every axis)",
        rotation=PaperRotation(),
        workspace=WorkspaceManagement(enabled=False),
    ),
    "mechanism": ControllerConfiguration(
        description="designed on the mechanism: per-axis PD on the legs' effective inertia with resonators at 0.2, 0.5, 1, 2 sigma_r, "
        "and the legs' damping, weight and inertia fed forward from the deck's measured motion",
        rotation=RotationDesign(),
        feed_forward=FeedForward(
            damping=LegParameters().damping,
            base_twist_source="inputs",
            cylinder_mass=LegParameters().cylinder_mass,
            piston_mass=LegParameters().piston_mass,
            leg_inertia=True,
        ),
        jacobian_lead=0.75,
    ),
}
"""The shipped configurations, defined once; the FMU's start values are :data:`DEFAULT_CONFIGURATION`'s."""
DEFAULT_CONFIGURATION = "mechanism"


class ControllerDesign(_Frozen):
    """Design choices of the decoupled controller (Theorem 1, the rotation configurations).

    ``K`` is the synthesised 3 x 21 translation gain (eq. 20, ``K = Y Q^-1``); ``None``
    means "read it from the committed synthesis result" (``fmu/design/gains.json``).
    """

    sample_period: float = Field(0.01, gt=0, description="[s] T")
    sigma_r: float | None = Field(None, gt=0, description="[rad/s] resonant frequency; None = sigma_p")
    # Design choice (rationale in fmu/DESIGN_NOTES.md): the robust (polytopic) LMI over the whole
    # payload range is infeasible with a 45 deg sector; 70 deg with an 80 rad/s disk holds 1.36-10.1 kg,
    # keeps the sampled loop stable well beyond it (the mass: python -m fmu.synthesize prints it), and is stiff
    # enough that a sudden 6.5 kg payload sags less than with the paper-like nominal design.
    alpha: float = Field(0.5, gt=0, description="[1/s] D-region half-plane Re(s) < -alpha")
    rho: float = Field(80.0, gt=0, description="[rad/s] D-region disk radius")
    theta: float = Field(math.radians(70.0), gt=0, lt=math.pi / 2, description="[rad] D-region conic sector half-angle")
    design_payload: float = Field(6.5, ge=0, description="[kg] added mass the robust design must hold (paper section IV-B: 6.5 kg)")
    gravity_feedforward: bool = True
    jacobian_cond_max: float = Field(
        1.0e3, gt=1, description="largest 1-norm condition number of the dimensionless J_T accepted (model.scale)"
    )
    K: tuple[tuple[float, ...], ...] | None = None
    configurations: dict[str, ControllerConfiguration] = Field(default_factory=lambda: dict(CONFIGURATIONS))
    configuration: str = Field(DEFAULT_CONFIGURATION, description="the configuration the FMU's start values take")
    frequency: FrequencyTracking = FrequencyTracking()
    adaptation: FeedForwardAdaptation = FeedForwardAdaptation()
    deck_velocity_blend: float = Field(2.0, ge=0.0, le=1e3, description="[rad/s] step 7a's corner (deck velocity, attitude); 0 = off")

    @model_validator(mode="after")
    def _known_configuration(self) -> ControllerDesign:
        if self.configuration not in self.configurations:
            raise ValueError(f"configuration {self.configuration!r} is not one of {sorted(self.configurations)}")
        return self

    @property
    def active(self) -> ControllerConfiguration:
        """The selected configuration."""
        return self.configurations[self.configuration]

    @field_validator("K")
    @classmethod
    def _k_shape(cls, v: Any) -> Any:
        if v is not None:
            arr = np.asarray(v, dtype=float)
            if arr.shape != (3, 21) or not np.all(np.isfinite(arr)):
                raise ValueError(f"controller.K must be a finite 3 x 21 matrix, got shape {arr.shape}")
        return v


class StewartParameters(_Frozen):
    """Everything that describes the platform and its controller design."""

    gravity: float = Field(9.85, gt=0, description="[m/s^2] g (paper's value); gravity is (0, 0, -g)")
    sigma_p: float = Field(0.4 * math.pi, gt=0, description="[rad/s] disturbance fundamental frequency")
    home_position: Vec3 = Field((0.0, 0.0, 0.180), description="[m] p0, top centre relative to the base centre")
    top: TopPlatform = TopPlatform()
    base: BasePlatform = BasePlatform()
    legs: LegParameters = LegParameters()
    payload: Payload = Payload()
    controller: ControllerDesign = ControllerDesign()

    @model_validator(mode="after")
    def _reachable_home(self) -> StewartParameters:
        from model import kinematics, scale  # local: both type their arguments with this module's classes

        l0 = self.home_leg_lengths
        if np.any(l0 <= 2 * self.legs.stroke):
            raise ValueError(f"legs.stroke = {self.legs.stroke!r} m must be below half the home leg length (l0 = {l0.min():.4f} m)")
        rod = self.legs.rod_length_fraction * float(l0.min())
        for name in ("cylinder_radius", "piston_radius"):  # a rod's axial inertia m r^2 / 2 <= 2 m rod^2 / 12 (model.urdf.leg_rod_inertia)
            r = getattr(self.legs, name)
            if r > rod / math.sqrt(3):
                limit = rod / math.sqrt(3)
                raise ValueError(f"legs.{name} = {r!r} m: a {rod:.4f} m leg rod cannot be thicker than {limit:.4f} m (rod / sqrt(3))")
        J = kinematics.top_jacobian(self, self.home_position, (1.0, 0.0, 0.0, 0.0), (0, 0, 0), (1.0, 0.0, 0.0, 0.0))
        cond = scale.jacobian_condition(J, self)  # dimensionless: the same for a platform of any size
        if not np.isfinite(cond) or cond > 1e6:
            raise ValueError(f"home Jacobian J_T is singular (cond = {cond:.3g}): check top/base radius and anchor_gap")
        return self

    # ---- derived quantities (computed, never stored) --------------------------------
    @cached_property
    def top_anchors(self) -> np.ndarray:
        """[m] 6 x 3 anchors T_i in the top frame (DESIGN.md anchor formula)."""
        return _anchors(self.top.radius, self.top.anchor_gap)

    @cached_property
    def base_anchors(self) -> np.ndarray:
        """[m] 6 x 3 anchors B_i in the base frame."""
        return _anchors(self.base.radius, self.base.anchor_gap)

    @cached_property
    def home_leg_lengths(self) -> np.ndarray:
        """[m] leg lengths at the home pose with the base at the origin."""
        L = self.top_anchors + np.asarray(self.home_position) - self.base_anchors
        return np.linalg.norm(L, axis=1)

    @property
    def sigma_r(self) -> float:
        """[rad/s] resonant frequency of the internal model (sigma_p unless set)."""
        return self.controller.sigma_r if self.controller.sigma_r is not None else self.sigma_p

    def with_updates(self, updates: dict[str, Any]) -> StewartParameters:
        """A copy with nested overrides, e.g. ``{"payload": {"mass": 6.5}}``, validated."""
        merged = _deep_merge(self.model_dump(), updates)
        return _validate(merged, source="overrides")


def _anchors(radius: float, gap: float) -> np.ndarray:
    angles = []
    for i in (1, 3, 5):
        lam = i * math.pi / 3 - gap / 2
        angles += [lam, lam + gap]
    a = np.asarray(angles)
    return radius * np.column_stack([np.cos(a), np.sin(a), np.zeros(6)])


def _deep_merge(base: dict[str, Any], updates: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in updates.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _validate(data: dict[str, Any], source: str) -> StewartParameters:
    try:
        return StewartParameters.model_validate(data)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            if not err["loc"]:  # a check across fields (StewartParameters' validator): its message names the field
                lines.append(f"  {err['msg'].removeprefix('Value error, ')}")
                continue
            field = ".".join(str(p) for p in err["loc"])
            lines.append(f"  {field} = {err.get('input')!r}: {err['msg']}")
        raise ParameterError(f"invalid parameters in {source}:\n" + "\n".join(lines)) from None
