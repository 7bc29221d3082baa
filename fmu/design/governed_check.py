"""The six-axis loop check at the poses the workspace governor commands, over the uncertainty set's corners.

The governor moves the reference pose (fmu/CONTROLLER.md, step 0); the tracking error then obeys the checked loop
linearised at the reference pose instead of home (fmu/DESIGN_NOTES.md, "Workspace management"). What the move changes in
:func:`fmu.design.loop_check.plant_model` is the legs' effective inertia and damping at the shifted pose, the attitude the
rotation law acts in, and the held load's geometric stiffness ``K_g`` (:mod:`fmu.design.geometric_stiffness`). The last is
the one that matters: a governed shift shears the legs over the tilted deck, and the rotation block of ``K_g`` (roll and
pitch, proportional to the weight held) grows with it. The FMU recomputes the holding forces from ``J_T`` at each sample,
at the measured pose advanced along its twist (step 6's hold pose, :mod:`fmu.hold_pose`), so in its own timing ``K_g``
acts only on what that prediction misses of the drift within one hold; with a sample of measurement delay it acts on the
motion over the extra sample, a negative damping and stiffness on the rotation modes that the heavy, undamped corners at
1.5x and 2x do not survive. :func:`stiffness_ablation` shows it: the same case with ``K_g`` alone taken at home is stable.

:func:`governed_poses` gives the poses (the governor's own search, :mod:`fmu.workspace`, deck at rest at the sea's peaks
times a factor, every sign combination, optionally random poses within them); :func:`governed_check` the spectral radius
of every corner of the uncertainty set at each; :func:`largest_stable_mass` how much of the supported-mass range each
timing keeps stable there. ``python -m fmu.design.governed_study`` prints them (:mod:`fmu.design.governed_study`).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from fmu.design.effective_inertia import mass_range
from fmu.design.loop_check import (
    PAPER_UNCERTAINTY,
    PlantModel,
    UncertaintySet,
    mean_growth,
    plant_model,
    radius_bound,
    sampled_loop,
    spectral_radius,
    worst_per_key,
)
from fmu.design.rotation import RotationGains
from fmu.design.verification import largest_stable
from fmu.workspace import Deck, admissible, deck, governed_pose, search_target
from fmu.workspace_parameters import GovernorParameters, start_values
from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = [
    "FACTORS",
    "GovernedCase",
    "GovernedCheck",
    "GovernedPose",
    "governed_check",
    "governed_poses",
    "governed_radius",
    "largest_stable_mass",
    "least_riding",
    "stiffness_ablation",
    "trajectory_growth",
]

FACTORS = (1.2, 1.5, 2.0)
"""The sea's peaks are multiplied by these for the governed poses (the shipped workspace-limit scenarios' sizes)."""

_LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
ABLATIONS = ("inertia", "damping", "stiffness", "attitude")
"""What :func:`governed_radius` can take at home instead of at the governed pose."""


@dataclass(frozen=True)
class GovernedPose:
    """The deck (p_B, q_B), the reference pose (p, q) the governor picks on it and its riding fractions (s_t, s_r)."""

    base: tuple[np.ndarray, np.ndarray]
    top: tuple[np.ndarray, np.ndarray]
    fractions: tuple[float, float]

    @property
    def governed(self) -> bool:
        return self.fractions != (0.0, 0.0)


def governed_poses(
    params: StewartParameters,
    factor: float,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
    configuration: str = "mechanism",
    cond_limit: float | None = None,
    random: int = 0,
    seed: int = 3,
) -> list[GovernedPose]:
    """The governor's poses (default priority, deck at rest) with the deck at the sea's peaks (``uncertainty``'s amplitudes)
    times ``factor``: every combination of signs of the non-zero components, then ``random`` decks drawn uniformly within
    them. ``cond_limit`` replaces the configuration's condition limit."""
    g = GovernorParameters.from_fmu(start_values(params, configuration))
    if cond_limit is not None:
        g = dataclasses.replace(g, cond_limit=cond_limit)
    r = np.asarray(params.home_position, dtype=float)
    amplitude = factor * np.concatenate([uncertainty.translation_amplitude, uncertainty.rotation_amplitude])
    axes = np.flatnonzero(amplitude)
    signs = [*itertools.product((-1.0, 1.0), repeat=axes.size), *np.random.default_rng(seed).uniform(-1.0, 1.0, (random, axes.size))]
    out = []
    for c in signs:
        x = np.zeros(6)
        x[axes] = amplitude[axes] * np.asarray(c)
        p_B, q_B = x[:3], kin.rot_to_quat(kin.euler_to_rot(x[3:]))
        d = deck(p_B, q_B, np.zeros(3), np.zeros(3), r)
        s = search_target(params, g, d)
        out.append(GovernedPose((p_B, q_B), governed_pose(params, g, d, s), s))
    return out


def governed_radius(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    pose: GovernedPose,
    mass: float,
    damping: float,
    leg_scale: float,
    timing: str,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
    at_home: tuple[str, ...] = (),
) -> float:
    """Spectral radius of the six-axis loop linearised at ``pose`` for one case (``timing`` one of the loop check's); the
    parts named in ``at_home`` (of :data:`ABLATIONS`) are taken with the top at home over the same deck instead."""
    unknown = set(at_home) - set(ABLATIONS)
    if unknown:
        raise ValueError(f"at_home: unknown part(s) {sorted(unknown)}, expected some of {ABLATIONS}")
    here = plant_model(params, mass, damping, leg_scale, pose.base, top=pose.top)
    home = plant_model(params, mass, damping, leg_scale, pose.base) if at_home else here
    plant = PlantModel(*(getattr(home if part in at_home else here, m) for part, m in zip(ABLATIONS[:3], ("M", "D", "K_g"), strict=True)))
    attitude = np.eye(3) if "attitude" in at_home else kin.quat_to_rot(pose.top[1])
    return _radius(params, K, rot, plant, attitude, timing, uncertainty)


def _radius(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    plant: PlantModel,
    attitude: np.ndarray,
    timing: str,
    uncertainty: UncertaintySet,
) -> float:
    delay, lag = uncertainty.delay_and_lag(timing)
    lead = params.controller.active.jacobian_lead
    return spectral_radius(sampled_loop(params, K, rot, plant, delay=delay, lag=lag, attitude=attitude, lead=lead))


@dataclass(frozen=True)
class GovernedCase:
    """One corner of the uncertainty set at one governed pose: the sea's factor, the pose's index in
    :func:`governed_poses`, its fractions, and the case (mass [kg], damping [N s/m], leg-mass factor, timing)."""

    factor: float
    pose: int
    fractions: tuple[float, float]
    mass: float
    damping: float
    leg_scale: float
    timing: str

    def describe(self) -> str:
        s_t, s_r = self.fractions
        return (
            f"sea x{self.factor:g} pose {self.pose} (s_t {s_t:.3g}, s_r {s_r:.3g}), mass {self.mass:.3g} kg, "
            f"damping {self.damping:g} N s/m, legs x{self.leg_scale:g}, {self.timing}"
        )


@dataclass
class GovernedCheck:
    """Spectral radius per case; ``passed`` when every one is at most ``bound``, ``stable`` when every one is below 1."""

    bound: float
    cases: list[GovernedCase]
    radii: np.ndarray

    @property
    def passed(self) -> bool:
        return bool(np.all(self.radii <= self.bound))

    @property
    def stable(self) -> bool:
        return bool(np.all(self.radii < 1.0))

    @property
    def worst(self) -> tuple[GovernedCase, float]:
        k = int(np.argmax(self.radii))
        return self.cases[k], float(self.radii[k])

    def worst_by(self, *attributes: str) -> dict[tuple[object, ...], tuple[GovernedCase, float]]:
        """The worst case for each combination of values of ``attributes`` of :class:`GovernedCase`."""
        return worst_per_key(self.cases, self.radii, lambda case: tuple(getattr(case, a) for a in attributes))


def governed_check(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    factors: tuple[float, ...] = FACTORS,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
    random: int = 0,
) -> GovernedCheck:
    """Every corner of the set (the supported mass's, the damping's and the leg-mass factor's range ends, in each of its
    timings) at every governed pose of each factor (:func:`governed_poses`); the poses
    the governor leaves at the set reference are left out (the loop check's own grid covers home)."""
    cases, radii = [], []
    for factor in factors:
        for k, pose in enumerate(governed_poses(params, factor, uncertainty, random=random)):
            if not pose.governed:
                continue
            attitude = kin.quat_to_rot(pose.top[1])
            for mass, damping, scale in itertools.product(mass_range(params), uncertainty.damping, uncertainty.leg_mass_factor):
                plant = plant_model(params, mass, damping, scale, pose.base, top=pose.top)  # one model for every timing
                for timing in uncertainty.timings:
                    cases.append(GovernedCase(factor, k, pose.fractions, float(mass), float(damping), float(scale), timing))
                    radii.append(_radius(params, K, rot, plant, attitude, timing, uncertainty))
    return GovernedCheck(radius_bound(params), cases, np.array(radii))


def largest_stable_mass(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    factor: float,
    timing: str,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
) -> float:
    """The largest supported mass [kg] up to which every damping and leg-mass corner in ``timing`` is stable at the governed
    poses of ``factor`` (bisection, :func:`fmu.design.verification.largest_stable`): the top of the mass range when all are,
    nan when not even the bare top is."""
    poses = [p for p in governed_poses(params, factor, uncertainty) if p.governed]
    ends = list(itertools.product(uncertainty.damping, uncertainty.leg_mass_factor))

    def radius(mass: float) -> float:
        return max(governed_radius(params, K, rot, p, mass, c, s, timing, uncertainty) for p in poses for c, s in ends)

    lo, hi = mass_range(params)
    return largest_stable(radius, lo, hi, rtol=1e-3)


def stiffness_ablation(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    pose: GovernedPose,
    case: GovernedCase,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
) -> dict[str, float]:
    """The case's radius at ``pose`` as governed, with each part of :data:`ABLATIONS` alone taken at home, and with all of
    them but the geometric stiffness taken at home."""
    args = (params, K, rot, pose, case.mass, case.damping, case.leg_scale, case.timing, uncertainty)
    out = {"governed": governed_radius(*args)}
    out.update({f"{part} at home": governed_radius(*args, at_home=(part,)) for part in ABLATIONS})
    out["all but the stiffness at home"] = governed_radius(*args, at_home=tuple(a for a in ABLATIONS if a != "stiffness"))
    return out


def least_riding(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    d: Deck,
    failing: list[tuple[float, float, float, str]],
    step: float = 0.05,
    limit: float = 0.999,
) -> float:
    """The least attitude fraction s_r (on a grid of ``step``) at which some translation fraction (same grid) is admissible
    for the governor on the deck ``d`` and keeps every case of ``failing`` (mass, damping, leg factor, timing) below
    ``limit``: what an admissible set defined by the loop check would make the attitude ride (1 where none is found)."""
    g = GovernorParameters.from_fmu(start_values(params, "mechanism"))
    grid = np.arange(0.0, 1.0 + 0.5 * step, step)
    for s_r in grid:
        for s_t in grid:
            s = (float(s_t), float(s_r))
            if admissible(params, g, d, s):
                pose = GovernedPose((d.p, d.q), governed_pose(params, g, d, s), s)
                if all(governed_radius(params, K, rot, pose, *case) < limit for case in failing):
                    return float(s_r)
    return 1.0


def trajectory_growth(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    bases: np.ndarray,
    tops: np.ndarray,
    case: tuple[float, float, float, str],
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
) -> float:
    """The loop's mean growth per sample along a governed trajectory: ``(rho(Z_n ... Z_1))^(1/n)``, the product of the
    frozen-pose transitions at each sample (``bases``: n x 7 deck poses ``[p_B, q_B]``, ``tops``: n x 7 reference poses
    ``[p, q]``), for one ``case`` (mass [kg], damping [N s/m], leg-mass factor, timing). Below 1: the time-varying
    linearised loop decays along that trajectory though some of its frozen poses may not (:func:`governed_check` takes
    every pose as if held)."""
    mass, damping, scale, timing = case
    delay, lag = uncertainty.delay_and_lag(timing)
    lead = params.controller.active.jacobian_lead

    def transition(b: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, int]:
        q_B, q = b[3:] / np.linalg.norm(b[3:]), x[3:] / np.linalg.norm(x[3:])
        plant = plant_model(params, mass, damping, scale, (b[:3], q_B), top=(x[:3], q))
        return sampled_loop(params, K, rot, plant, delay=delay, lag=lag, attitude=kin.quat_to_rot(q), lead=lead), 1

    pairs = zip(np.asarray(bases, dtype=float), np.asarray(tops, dtype=float), strict=True)
    return mean_growth(transition(b, x) for b, x in pairs)
