"""The six-axis loop at the workspace governor's poses over the uncertainty set's corners (fmu/design/governed_check.py):
what it holds, what it does not, and why (fmu/DESIGN_NOTES.md, "Workspace management")."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from fmu import workspace
from fmu.design.effective_inertia import mass_range
from fmu.design.gains import rotation_gains, translation_gain
from fmu.design.governed_check import (
    GovernedCase,
    GovernedPose,
    governed_check,
    governed_poses,
    governed_radius,
    stiffness_ablation,
    trajectory_growth,
)
from fmu.design.governed_verification import with_priority
from fmu.design.loop_check import PAPER_UNCERTAINTY, plant_model, radius_bound
from fmu.design.platform import load_platform
from fmu.design.platform_design import uncertainty_set
from fmu.design.rotation import RotationGains
from fmu.workspace_parameters import GovernorParameters, start_values
from model.parameters import StewartParameters

PLATFORMS = Path(__file__).resolve().parents[1] / "cosim" / "platforms"


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def gains(params: StewartParameters) -> tuple[np.ndarray, RotationGains]:
    return translation_gain(params), rotation_gains(params, "mechanism")


def _worst_delay_case(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains], factor: float, legs: float = 0.5
) -> tuple[GovernedPose, GovernedCase, float]:
    """The governed pose of ``factor`` where the heaviest, undamped case (legs x ``legs``) with one sample of delay is worst."""
    K, rot = gains
    hi = mass_range(params)[1]
    poses = [p for p in governed_poses(params, factor) if p.governed]
    radii = [governed_radius(params, K, rot, p, hi, 0.0, legs, "delay") for p in poses]
    k = int(np.argmax(radii))
    return poses[k], GovernedCase(factor, k, poses[k].fractions, hi, 0.0, legs, "delay"), radii[k]


def _row(pose: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """A pose (p, q) as trajectory_growth's row [p, q]."""
    return np.concatenate([pose[0], pose[1]])


def _without_lead(params: StewartParameters) -> StewartParameters:
    """The same parameters with J_T at the measured pose (fmu/hold_pose.py: ``jacobian_lead`` 0)."""
    return params.with_updates({"controller": {"configurations": {"mechanism": {"jacobian_lead": 0.0}}}})


def test_the_governed_poses_are_admissible_and_move_the_translation_alone_at_1p2(params: StewartParameters) -> None:
    """The poses are the governor's own targets: each keeps every leg in range less the margin (fmu.workspace.admissible),
    and at 1.2x the sea's peaks most of them are governed, by the translation alone (the attitude stays level)."""
    g = GovernorParameters.from_fmu(start_values(params, "mechanism"))
    poses = governed_poses(params, 1.2)
    assert len(poses) == 16 and sum(p.governed for p in poses) >= 8
    r = np.asarray(params.home_position, dtype=float)
    for p in poses:
        assert p.fractions[1] == 0.0
        d = workspace.deck(*p.base, np.zeros(3), np.zeros(3), r)
        assert workspace.admissible(params, g, d, p.fractions)


def test_the_poses_follow_a_platforms_own_sea() -> None:
    """On a platform file (the metre-scale gangway, whose sea moves all six axes) the poses are every sign combination of
    its own sea's six peaks, each admissible for the governor stewart-design gives it, and at 2x the governor moves some."""
    platform = load_platform(PLATFORMS / "gangway.yaml")
    params = platform.parameters()
    g = GovernorParameters.from_fmu(start_values(params, "mechanism"))
    poses = governed_poses(params, 2.0, uncertainty_set(platform))
    assert len(poses) == 64 and any(p.governed for p in poses)
    r = np.asarray(params.home_position, dtype=float)
    peaks = 2.0 * np.array(platform.sea.translation_amplitude_m)
    assert {tuple(np.sign(p.base[0])) for p in poses} == {tuple(s) for s in itertools.product((-1.0, 1.0), repeat=3)}
    for p in poses:
        np.testing.assert_allclose(np.abs(p.base[0]), peaks)
        assert workspace.admissible(params, g, workspace.deck(*p.base, np.zeros(3), np.zeros(3), r), p.fractions)


def test_the_governed_shift_reaches_the_loop_through_the_held_loads_geometric_stiffness(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains]
) -> None:
    """At 1.5x the heaviest undamped case with one sample of delay is unstable at the governor's pose. Taking the legs'
    inertia, their damping or the rotation law's attitude at home instead leaves it unstable; taking the held load's
    geometric stiffness alone at home makes the loop stable within the bound, and everything but it at home leaves it unstable:
    the geometric stiffness of the sheared legs is what the shift changes (its roll entry grows more than threefold)."""
    K, rot = gains
    pose, case, radius = _worst_delay_case(params, gains, 1.5)
    parts = stiffness_ablation(params, K, rot, pose, case)
    assert parts["governed"] == pytest.approx(radius) and radius > 1.0
    for part in ("inertia", "damping", "attitude"):
        assert parts[f"{part} at home"] > 1.0, part
    assert parts["stiffness at home"] <= radius_bound(params)
    assert parts["all but the stiffness at home"] > 1.0
    governed = plant_model(params, case.mass, 0.0, case.leg_scale, pose.base, top=pose.top).K_g
    home = plant_model(params, case.mass, 0.0, case.leg_scale, pose.base).K_g
    assert governed[3, 3] > 3.0 * home[3, 3] > 0.0  # roll: the tilting legs' tension gains lever (fmu.design.geometric_stiffness)


def test_every_corner_without_the_delay_holds_at_the_governed_poses_up_to_2x_and_with_it_at_1p2(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains]
) -> None:
    """The fast part of the governed check: every corner of the uncertainty set (mass, damping and leg-mass ends) in the
    FMU's own timing and with the 5 ms lag is within the shipped bound at every governed pose of 1.2x, 1.5x and 2x, and with
    one sample of measurement delay too at 1.2x."""
    K, rot = gains
    without_delay = dataclasses.replace(PAPER_UNCERTAINTY, delay_steps=0)
    check = governed_check(params, K, rot, uncertainty=without_delay)
    assert {c.timing for c in check.cases} == {"fmu", "lag"} and {c.factor for c in check.cases} == {1.2, 1.5, 2.0}
    assert len(check.cases) >= 600
    assert check.passed, check.worst[0].describe()
    delayed = governed_check(params, K, rot, factors=(1.2,))
    assert "delay" in {c.timing for c in delayed.cases} and delayed.passed, delayed.worst[0].describe()


def test_the_hold_pose_is_what_keeps_the_heavy_corners_at_2x(params: StewartParameters, gains: tuple[np.ndarray, RotationGains]) -> None:
    """J_T at the measured pose (``jacobian_lead`` 0) loses the heaviest undamped corner at the 2x governed poses in the
    FMU's own timing: the weight held through a J_T a hold old acts on the top's drift over the hold (fmu/hold_pose.py). The
    shipped lead keeps the same cases within the bound, and changes nothing at home (the loop check's own grid)."""
    K, rot = gains
    hi = mass_range(params)[1]
    two = [p for p in governed_poses(params, 2.0) if p.governed]
    cases = [(p, s) for p in two for s in PAPER_UNCERTAINTY.leg_mass_factor]
    assert max(governed_radius(_without_lead(params), K, rot, p, hi, 0.0, s, "fmu") for p, s in cases) > 1.0
    assert max(governed_radius(params, K, rot, p, hi, 0.0, s, "fmu") for p, s in cases) <= radius_bound(params)


def test_the_growth_along_a_trajectory_that_holds_one_pose_is_that_poses_spectral_radius(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains]
) -> None:
    """trajectory_growth multiplies the frozen transitions along a trajectory: held at one pose it is that pose's radius
    (the product of n equal matrices has the n-th power of its radius), stable or not; alternating a stable and an
    unstable pose it lies between their radii."""
    K, rot = gains
    hi = mass_range(params)[1]
    pose, case, radius = _worst_delay_case(params, gains, 1.5)
    at_rest = GovernedPose(pose.base, (np.asarray(params.home_position, dtype=float), np.array([1.0, 0.0, 0.0, 0.0])), (0.0, 0.0))
    corner = (hi, 0.0, case.leg_scale, "delay")
    held = trajectory_growth(params, K, rot, np.array([_row(pose.base)] * 40), np.array([_row(pose.top)] * 40), corner)
    assert held == pytest.approx(radius, rel=1e-6) and held > 1.0
    home = governed_radius(params, K, rot, at_rest, hi, 0.0, case.leg_scale, "delay")
    bases, tops = np.array([_row(pose.base)] * 40), np.array([_row(p.top) for p in [pose, at_rest] * 20])
    assert home < trajectory_growth(params, K, rot, bases, tops, corner) < radius


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="with the translation riding first (the default priority) the one-sample-delay corners fail at the 1.5x and 2x "
    "governed poses (heavy, undamped): the held load's geometric stiffness there over a sample of delay; the attitude "
    "riding first holds them (fmu/DESIGN_NOTES.md, 'Workspace management')",
)
def test_every_corner_of_the_uncertainty_set_holds_at_every_governed_pose(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains]
) -> None:
    """The claim the governor's loop would need: every corner in every timing within the bound at every governed pose of
    1.2x, 1.5x and 2x, and at random decks within them. Strict: a change that makes it hold turns this into an error until
    the expectation is removed."""
    K, rot = gains
    check = governed_check(params, K, rot, random=8)
    assert check.passed, check.worst[0].describe()


@pytest.mark.slow
def test_what_the_loop_check_holds_at_governed_poses_with_a_sample_of_delay(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains]
) -> None:
    """The documented boundary (fmu/DESIGN_NOTES.md): at 1.5x the delay corners are stable up to 6 kg supported and unstable
    at the heaviest mass, where the same decks with the top held at home stay stable; without the hold pose's lead they
    were unstable from 3.3 kg."""
    K, rot = gains
    poses = [p for p in governed_poses(params, 1.5) if p.governed]
    corners = [(c, s) for c in PAPER_UNCERTAINTY.damping for s in PAPER_UNCERTAINTY.leg_mass_factor]
    assert max(governed_radius(params, K, rot, p, 6.0, c, s, "delay") for p in poses for c, s in corners) < 1.0
    assert max(governed_radius(_without_lead(params), K, rot, p, 4.0, c, s, "delay") for p in poses for c, s in corners) > 1.0
    _, case, heavy = _worst_delay_case(params, gains, 1.5)
    assert heavy > 1.0
    home = [
        GovernedPose(p.base, (np.asarray(params.home_position, dtype=float), np.array([1.0, 0.0, 0.0, 0.0])), p.fractions) for p in poses
    ]
    assert max(governed_radius(params, K, rot, p, case.mass, c, s, "delay") for p in home for c, s in corners) < 1.0


def test_with_the_attitude_riding_first_the_heavy_delay_corners_hold_at_1p5_and_2x(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains]
) -> None:
    """The corners the translation-first governor loses (heaviest, undamped, a sample of delay, at the 1.5x and 2x poses) are
    within the bound when the attitude rides first (``priority: rotation``): the position stays at the set reference, the
    legs are not sheared, and the held load's geometric stiffness stays near its value at home. Those poses ride the attitude
    (the position only once the attitude rides whole)."""
    K, rot = gains
    first = with_priority(params, "rotation")
    hi, bound = mass_range(params)[1], radius_bound(params)
    for factor in (1.5, 2.0):
        poses = [p for p in governed_poses(first, factor) if p.governed]
        assert poses and all(p.fractions[1] > 0.0 and (p.fractions[0] == 0.0 or p.fractions[1] == 1.0) for p in poses)
        worst = max(governed_radius(first, K, rot, p, hi, 0.0, s, "delay") for p in poses for s in PAPER_UNCERTAINTY.leg_mass_factor)
        assert worst <= bound, factor
        assert _worst_delay_case(params, gains, factor)[2] > 1.0  # translation first: the same corners unstable


@pytest.mark.slow
def test_with_the_attitude_riding_first_every_corner_holds_at_every_governed_pose(
    params: StewartParameters, gains: tuple[np.ndarray, RotationGains]
) -> None:
    """The whole claim for ``priority: rotation``: every corner of the set in every timing within the bound at every governed
    pose of 1.2x, 1.5x and 2x and at random decks within them where they are governed (what stewart-design reports beside
    the default priority)."""
    K, rot = gains
    check = governed_check(with_priority(params, "rotation"), K, rot, random=8)
    assert len(check.cases) >= 900 and check.passed, check.worst[0].describe()
