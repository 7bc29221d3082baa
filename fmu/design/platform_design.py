"""The controller designed for a platform file: feasibility, synthesis, rotation design, verification, in that order.

1. :func:`fmu.design.feasibility.check_feasibility` (nothing else runs if it fails);
2. the translation gain K by the robust (polytopic) Theorem 1 over the platform's supported-mass range
   (:func:`fmu.design.effective_inertia.mass_range` with ``design.payload_max`` and the heaviest leg-mass factor), in the
   D-region the file fixes or :func:`fmu.design.region_rule.d_region_rule` chooses; checked by
   :func:`fmu.design.verification.translation_check`;
3. the rotation's ``mechanism`` configuration (:func:`fmu.design.rotation.design_rotation`) on this mechanism's effective
   inertia and damping with resonators at 0.2, 0.5, 1 and 2 sigma_p (the sea's eq. 25 frequencies and the harmonic):
   closed-loop PD pair at ``natural_frequency = ROTATION_BANDWIDTH / T`` (damping ratio 0.95), resonator pairs decaying
   at ``2 alpha``; if the six-axis check fails, the same design at the slower :data:`ROTATION_SLOWDOWNS` in turn;
4. the six-axis sampled loop (:func:`fmu.design.loop_check.check_loop`) over the platform's uncertainty set
   (:func:`uncertainty_set`): every case within the bound ``exp(-alpha T)`` or :class:`DesignError` naming the worst
   case and its margin;
5. the same loop at the workspace governor's poses, the sea's peaks times 1.2, 1.5 and 2
   (:func:`fmu.design.governed_verification.verify_governed`): reported, not a gate; where the platform's priority leaves
   a case outside the bound, the other priority's check is reported beside it.

The legs' feed-forwards (fmu/CONTROLLER.md, steps 7b, 7c and 7d: damping, weight, inertia) are on in the FMU with the
nominal legs' estimates, as in the shipped ``mechanism`` configuration, and recorded in gains.json. The deck-frequency
estimator's range comes from ``sea.frequency_range`` (:mod:`fmu.design.tracking_rule`; a point range: tracking off);
with tracking on, step 4 also holds at each frozen frequency of the range (:func:`fmu.design.frequency_check.frozen_grid`
at the range's ends and half-way between the rotation schedule's nodes, over a sampled grid: :data:`FROZEN_GRID_POINTS`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fmu.design.adaptation_rule import feed_forward_adaptation
from fmu.design.configurations import ConfigurationDesign
from fmu.design.effective_inertia import legs_effective_inertia, mass_range
from fmu.design.feasibility import Feasibility, InfeasiblePlatformError, check_feasibility
from fmu.design.frequency_check import FrozenPoint, frozen_grid
from fmu.design.gains import rotation_gains_to_json
from fmu.design.governed_verification import GovernedVerdict, verify_governed
from fmu.design.loop_check import UncertaintySet, check_loop, uncertainty_grid
from fmu.design.platform import Platform, PlatformError
from fmu.design.region_rule import d_region_rule
from fmu.design.rotation import RotationGains, design_rotation
from fmu.design.rotation_schedule import design_schedule
from fmu.design.synthesis import DRegion, SynthesisInfeasibleError, SynthesisResult, synthesize
from fmu.design.tracking_rule import frequency_tracking
from fmu.design.verification import TranslationCheck, translation_check
from model.parameters import CONFIGURATIONS, FeedForward, RotationDesign, StewartParameters, WorkspaceManagement

__all__ = [
    "ROTATION_BANDWIDTH",
    "ROTATION_SLOWDOWNS",
    "DesignError",
    "PlatformDesign",
    "design_parameters",
    "design_platform",
    "uncertainty_set",
]

ROTATION_BANDWIDTH = 0.2
"""the rotation PD pair's natural frequency times T (the paper platform's 20 rad/s at 10 ms)."""
ROTATION_SLOWDOWNS = (1.0, 0.75, 0.5, 0.35, 0.25)
"""factors on the rotation's natural frequency tried in turn until the six-axis check passes."""
ROTATION_DAMPING_RATIO = 0.95
ROTATION_RATIOS = (0.2, 0.5, 1.0, 2.0)
FROZEN_GRID_POINTS = 3
"""grid points per axis of the uncertainty set at each frozen frequency of the estimator's range (a sample of the full
grid, which the design frequency gets, to keep the tool within minutes)."""


class DesignError(PlatformError):
    """No design for this platform passes; the message names the failed step and its figures."""


@dataclass
class PlatformDesign:
    """Everything the tool designed and checked for one platform."""

    platform: Platform
    params: StewartParameters
    feasibility: Feasibility
    region_source: str  # "file" or "rule"
    synthesis: SynthesisResult
    translation: TranslationCheck
    rotation: ConfigurationDesign
    rotation_spec: RotationDesign
    uncertainty: UncertaintySet
    tried: list[tuple[float, float]]  # (natural frequency [rad/s], worst spectral radius) of each rotation design tried
    frozen: list[FrozenPoint]  # the loop at frozen frequencies of the estimator's range (none with tracking off)
    governed: GovernedVerdict  # the loop at the workspace governor's poses beyond the design sea

    def gains_data(self) -> dict[str, Any]:
        """The content of gains.json (the format :mod:`fmu.design.gains` reads)."""
        res, chk, legs = self.synthesis, self.rotation.check, self.params.legs
        worst_case, worst = chk.worst
        return {
            "K": res.K.tolist(),
            "mu": res.mu,
            "region": res.region.as_dict(),
            "region_source": self.region_source,
            "masses": list(res.masses),
            "form": res.form,
            "solver": res.solver,
            "configurations": {"mechanism": rotation_gains_to_json(self.rotation.gains)},
            "rotation_design": self.rotation_spec.model_dump(mode="json"),
            "feed_forward_estimates": {
                "cylinder_mass": legs.cylinder_mass,
                "piston_mass": legs.piston_mass,
                "damping": legs.damping,
                "leg_inertia": True,
                "on": True,
            },
            "report": {
                "platform": str(self.platform.source),
                "sigma_r": self.params.sigma_r,
                "T": self.params.controller.sample_period,
                "mass_range_verified_kg": list(self.translation.masses),
                "legs_effective_mass_kg": legs_effective_inertia(self.params).mass,
                "translation_problems": self.translation.problems,
                "sampled_translation_radius_max": self.translation.sampled_radius_max,
                "loop_check": {
                    "cases": len(chk.cases),
                    "bound": chk.bound,
                    "worst_radius": worst,
                    "margin": chk.bound - worst,
                    "worst_case": worst_case.describe(),
                },
                "frequency_tracking": self.params.controller.frequency.model_dump(mode="json"),
                "feed_forward_adaptation": self.params.controller.adaptation.model_dump(mode="json"),
                "frozen_frequencies": [{"ratio": p.ratio, "worst_radius": p.radius, "worst_case": p.case.describe()} for p in self.frozen],
                "rotation_designs_tried": [{"natural_frequency": w, "worst_radius": r} for w, r in self.tried],
                "governed_poses": self.governed.as_dict() | {"summary": self.governed.summary()},
                "stroke_used": self.feasibility.stroke_used,
                "force_needed_N": self.feasibility.force_needed,
                "force_limit_N": self.feasibility.force_limit,
            },
        }


def uncertainty_set(platform: Platform) -> UncertaintySet:
    """The loop check's set from the platform file: its ranges, its sea's amplitudes, its delay and lag."""
    d, sea = platform.design, platform.sea
    return UncertaintySet(
        damping=d.damping_range,
        leg_mass_factor=d.leg_mass_factor,
        translation_amplitude=sea.translation_amplitude_m,
        rotation_amplitude=sea.rotation_amplitude_rad,
        delay_steps=d.delay_steps,
        lag=d.actuator_time_constant,
        extra_dampings=(platform.mechanism.legs.damping,),
    )


def _region(platform: Platform) -> tuple[DRegion, str]:
    d = platform.design
    rule = d_region_rule(platform.mechanism.controller.sample_period, d.delay_steps, d.actuator_time_constant)
    fixed = (d.alpha, d.rho, d.theta)
    region = DRegion(
        alpha=d.alpha if d.alpha is not None else rule.alpha,
        rho=d.rho if d.rho is not None else rule.rho,
        theta=d.theta if d.theta is not None else rule.theta,
    )
    return region, "file" if all(v is not None for v in fixed) else ("rule" if all(v is None for v in fixed) else "file and rule")


def design_parameters(platform: Platform, region: DRegion, spec: RotationDesign) -> StewartParameters:
    """The platform's parameter object with this region and one configuration, ``mechanism``, designed as ``spec``: the
    legs' damping, weight and inertia fed forward with the nominal legs' estimates (as the shipped ``mechanism``), the
    deck-frequency estimator set from the sea (:func:`fmu.design.tracking_rule.frequency_tracking`), the feed-forward
    estimates' adaptation (:func:`fmu.design.adaptation_rule.feed_forward_adaptation`), the workspace governor's
    defaults (its ranges from the platform's home lengths and stroke, its condition limit on the dimensionless J_T: the same
    for a platform of any size) with the platform's ``controller.workspace_priority``."""
    tracking = frequency_tracking(platform, check_feasibility(platform))
    adaptation = feed_forward_adaptation(platform).model_dump()
    controller = {
        "alpha": region.alpha,
        "rho": region.rho,
        "theta": region.theta,
        "frequency": tracking.model_dump(),
        "adaptation": adaptation,
    }
    base = platform.parameters(controller)
    data = base.model_dump()
    legs = base.legs
    description = (
        f"designed by stewart-design for {platform.source.name}: per-axis PD on the mechanism with resonators, "
        "the legs' damping, weight and inertia fed forward from the deck's measured motion"
    )
    feed_forward = FeedForward(
        damping=legs.damping,
        base_twist_source="inputs",
        cylinder_mass=legs.cylinder_mass,
        piston_mass=legs.piston_mass,
        leg_inertia=True,
    )
    workspace = WorkspaceManagement(priority=platform.mechanism.controller.workspace_priority)
    data["controller"]["configurations"] = {
        "mechanism": {
            "description": description,
            "rotation": spec.model_dump(),
            "feed_forward": feed_forward.model_dump(),
            "workspace": workspace.model_dump(),
            "jacobian_lead": CONFIGURATIONS["mechanism"].jacobian_lead,
        }
    }
    data["controller"]["configuration"] = "mechanism"
    return StewartParameters.model_validate(data)


def _rotation_spec(params: StewartParameters, region: DRegion, slowdown: float) -> RotationDesign:
    T = params.controller.sample_period
    return RotationDesign(
        natural_frequency=slowdown * ROTATION_BANDWIDTH / T,
        damping_ratio=ROTATION_DAMPING_RATIO,
        resonator_decay=2.0 * float(region.alpha or 0.5),
        ratios=ROTATION_RATIOS,
    )


def design_platform(platform: Platform, grid_points: int = 5, progress: Callable[[str], None] = print) -> PlatformDesign:
    """Feasibility, synthesis, rotation design and verification (module docstring); raises :class:`PlatformError`s."""
    src = platform.source
    progress(f"{src}: feasibility over the sea's period")
    feasibility = check_feasibility(platform)
    if feasibility.problems:
        raise InfeasiblePlatformError("\n".join(feasibility.problems))
    region, source = _region(platform)
    params = design_parameters(platform, region, _rotation_spec(platform.parameters(), region, 1.0))
    masses = mass_range(params, leg_factor=platform.design.leg_mass_factor[1])
    progress(f"{src}: Theorem 1 over {masses[0]:.4g}-{masses[1]:.4g} kg, {region.describe()} ({source})")
    try:
        res = synthesize(params, masses=masses, region=region)
    except SynthesisInfeasibleError as exc:
        raise DesignError(f"{src}: design: {exc}") from None
    check = translation_check(params, res.K, result=res, masses=masses)
    if check.problems:
        raise DesignError(f"{src}: the translation design fails its checks: " + "; ".join(check.problems))
    uncertainty = uncertainty_set(platform)
    tried: list[tuple[float, float]] = []
    for slowdown in ROTATION_SLOWDOWNS:
        spec = _rotation_spec(params, region, slowdown)
        params = design_parameters(platform, region, spec)
        gains = design_schedule(params, spec, design_rotation(params, spec))
        cases = uncertainty_grid(params, grid_points, uncertainty)
        progress(f"{src}: rotation at {spec.natural_frequency:.4g} rad/s, six-axis loop over {len(cases)} cases")
        loop = check_loop(params, res.K, gains, cases, uncertainty)
        frozen = _frozen_range(params, res.K, gains, grid_points, uncertainty, lambda m: progress(f"{src}: {m}")) if loop.passed else []
        tried.append((spec.natural_frequency, max([loop.worst[1], *(p.radius for p in frozen)])))
        if loop.passed and all(p.radius < 1.0 for p in frozen):
            rotation = ConfigurationDesign("mechanism", gains, loop, designed=True)
            governed = verify_governed(params, res.K, gains, uncertainty, lambda m: progress(f"{src}: {m}"))
            return PlatformDesign(platform, params, feasibility, source, res, check, rotation, spec, uncertainty, tried, frozen, governed)
    case, radius = loop.worst
    if loop.passed:  # the design frequency passed; a frozen frequency of the estimator's range did not
        point = max(frozen, key=lambda p: p.radius)
        raise DesignError(
            f"{src}: verification: the six-axis loop with the resonators frozen at {point.ratio:.4g} sigma_p "
            f"(sea.frequency_range) is unstable: spectral radius {point.radius:.6f} at {point.case.describe()} "
            f"(natural frequencies tried {', '.join(f'{w:.4g}' for w, _ in tried)} rad/s)"
        )
    raise DesignError(
        f"{src}: verification: no rotation design keeps the six-axis loop within the bound {loop.bound:.6f} "
        f"(natural frequencies tried {', '.join(f'{w:.4g}' for w, _ in tried)} rad/s); worst case of the last: "
        f"{case.describe()}, spectral radius {radius:.6f}, margin {loop.bound - radius:+.6f}"
    )


def _frozen_range(
    params: StewartParameters,
    K: np.ndarray,
    gains: RotationGains,
    grid_points: int,
    uncertainty: UncertaintySet,
    progress: Callable[[str], None],
) -> list[FrozenPoint]:
    """With tracking on: the loop at the range's ends and half-way between the schedule's nodes (where its gains are
    interpolated, not designed; without one, half-way to 1 on each side), each over a grid of at most
    :data:`FROZEN_GRID_POINTS` (the design frequency itself has the full grid); none with tracking off."""
    f = params.controller.frequency
    if not f.track:
        return []
    nodes = gains.schedule_ratios or (f.min_ratio, 1.0, f.max_ratio)
    ratios = sorted({f.min_ratio, f.max_ratio, *(0.5 * (a + b) for a, b in itertools.pairwise(nodes))} - {1.0})
    cases = uncertainty_grid(params, min(grid_points, FROZEN_GRID_POINTS), uncertainty)
    progress(f"the six-axis loop frozen at {', '.join(f'{r:.3g}' for r in ratios)} x sigma_r, {len(cases)} cases each")
    return frozen_grid(params, K, gains, ratios, cases, uncertainty)


def uncertainty_summary(design: PlatformDesign) -> dict[str, Any]:
    """The uncertainty set as plain numbers (for the report)."""
    u = design.uncertainty
    return {
        "payload_max_kg": design.platform.design.payload_max,
        "damping_N_s_per_m": list(u.damping),
        "leg_mass_factor": list(u.leg_mass_factor),
        "delay_steps": u.delay_steps,
        "actuator_time_constant_s": u.lag,
        "mass_range_kg": [float(x) for x in np.asarray(design.translation.masses)],
    }
