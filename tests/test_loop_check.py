"""The six-axis sampled-loop check: it agrees with the per-axis loops where they apply, and it rejects what is unstable."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.linalg import block_diag
from scipy.optimize import linear_sum_assignment

from fmu.design.configurations import ConfigurationDesign, configuration_gains
from fmu.design.effective_inertia import mass_range
from fmu.design.gains import rotation_gains, translation_gain
from fmu.design.governed_check import governed_poses
from fmu.design.loop_check import (
    LoopCase,
    PlantModel,
    check_loop,
    extreme_base_poses,
    plant_model,
    radius_bound,
    sampled_loop,
    spectral_radius,
    uncertainty_grid,
)
from fmu.design.rotation_verification import sampled_rotation_matrix
from fmu.design.verification import sampled_translation_matrix
from model import kinematics as kin
from model.parameters import StewartParameters


@pytest.fixture(scope="module")
def params() -> StewartParameters:
    return StewartParameters()


@pytest.fixture(scope="module")
def K(params: StewartParameters) -> np.ndarray:
    return translation_gain(params)


def test_decoupled_rigid_loop_equals_the_per_axis_loops(params: StewartParameters, K: np.ndarray) -> None:
    """Bare top, no damping, no held load: the six-axis loop's eigenvalues are the per-axis translation and rotation loops'."""
    gains = configuration_gains(params, "paper")
    for mass in (1.36, 7.86):
        plant = PlantModel(block_diag(mass * np.eye(3), np.diag(params.top.inertia)), np.zeros((6, 6)), np.zeros((6, 6)))
        six = np.linalg.eigvals(sampled_loop(params, K, gains, plant))
        translation = np.linalg.eigvals(sampled_translation_matrix(K, mass, params))
        T = params.controller.sample_period
        rotation = [np.linalg.eigvals(sampled_rotation_matrix(inertia, gains.k1[0], gains.k2[0], T)) for inertia in params.top.inertia]
        expected = np.concatenate([translation, *rotation])
        rows, cols = linear_sum_assignment(np.abs(six[:, None] - expected[None, :]))  # repeated eigenvalues: match as multisets
        assert six.size == expected.size
        np.testing.assert_allclose(six[rows], expected[cols], atol=1e-6)


def test_held_load_matches_the_per_axis_model(params: StewartParameters, K: np.ndarray) -> None:
    """With the held load, yaw of the six-axis loop has the per-axis loop's eigenvalues with that axis' kappa."""
    gains = configuration_gains(params, "paper")
    mass = 7.86
    base = extreme_base_poses()["home"]
    K_g = plant_model(params, mass, 0.0, 1.0, base).K_g
    plant = PlantModel(block_diag(mass * np.eye(3), np.diag(params.top.inertia)), np.zeros((6, 6)), np.diag(np.diag(K_g)))
    six = np.linalg.eigvals(sampled_loop(params, K, gains, plant))
    T = params.controller.sample_period
    yaw = np.linalg.eigvals(sampled_rotation_matrix(params.top.inertia[2], gains.k1[2], gains.k2[2], T, kappa=K_g[5, 5]))
    for z in yaw:
        assert np.min(np.abs(six - z)) < 1e-9


def test_delay_makes_the_paper_gains_unstable_where_the_simulation_diverges(params: StewartParameters, K: np.ndarray) -> None:
    """Eq. (22)'s gains on the mechanism: stable at the default damping; unstable without damping and with one sample of delay."""
    paper = configuration_gains(params, "paper")
    lead = params.controller.configurations["paper"].jacobian_lead  # eq. (10) at the measured pose
    loaded = 1.36 + 6.5
    ok = check_loop(params, K, paper, [LoopCase(loaded, 2.0, 1.0, "home", "fmu")], lead=lead)
    cases = [LoopCase(loaded, 0.0, 1.0, "home", "fmu"), LoopCase(loaded, 2.0, 1.0, "home", "delay")]
    bad = check_loop(params, K, paper, cases, lead=lead)
    assert ok.radii[0] < 1.0
    assert np.all(bad.radii > 1.0)
    assert not bad.passed


def test_an_unstable_design_is_rejected(params: StewartParameters, K: np.ndarray) -> None:
    """A mechanism design too fast for one sample of delay fails the check and would not ship; the paper's is reported only.

    One case does it: the heaviest supported mass, no damping, half leg masses, one sample of delay (the worst case of
    the whole grid for this design); the shipped design holds that same case within the bound.
    """
    fast = params.with_updates({"controller": {"configurations": {"mechanism": {"rotation": {"natural_frequency": 45.0}}}}})
    case = [LoopCase(mass_range(fast)[1], 0.0, 0.5, "home", "delay")]
    fast_gains = configuration_gains(fast, "mechanism")
    rejected = ConfigurationDesign("mechanism", fast_gains, check_loop(fast, K, fast_gains, case), designed=True)
    assert rejected.check.worst[1] > 1.0 and not rejected.check.passed and not rejected.ships
    shipped = check_loop(params, K, configuration_gains(params, "mechanism"), case)
    assert shipped.passed and shipped.radii[0] <= shipped.bound
    paper_gains = configuration_gains(fast, "paper")
    paper_check = check_loop(fast, K, paper_gains, case, lead=fast.controller.configurations["paper"].jacobian_lead)
    paper = ConfigurationDesign("paper", paper_gains, paper_check, designed=False)
    assert not paper.check.passed and paper.ships  # fixed gains: reported, not gated


def test_shipped_mechanism_gains_pass_the_whole_grid(params: StewartParameters, K: np.ndarray) -> None:
    """The committed gains are what the design gives, and every case of the uncertainty set is within the bound."""
    shipped = rotation_gains(params, "mechanism")
    designed = configuration_gains(params, "mechanism")
    np.testing.assert_allclose(shipped.k1, designed.k1, rtol=1e-9)
    np.testing.assert_allclose(shipped.K_res, designed.K_res, rtol=1e-9, atol=1e-9)
    check = check_loop(params, K, shipped)
    assert check.passed, check.worst[0].describe()
    assert check.bound == pytest.approx(np.exp(-params.controller.alpha * params.controller.sample_period))
    assert check.rigid_radius > 1.0  # the bare top is outside the set: these gains are not for the rigid plant


def test_grid_covers_the_issue_set(params: StewartParameters) -> None:
    """Corners and at least five values per axis, three base poses, three timings."""
    cases = uncertainty_grid(params)
    lo, hi = mass_range(params)
    assert {c.timing for c in cases} == {"fmu", "delay", "lag"}
    assert {c.pose for c in cases} == {"home", "eq25+", "eq25-"}
    masses, dampings, scales = ({getattr(c, a) for c in cases} for a in ("mass", "damping", "leg_scale"))
    assert min(masses) == pytest.approx(lo) and max(masses) == pytest.approx(hi) and len(masses) >= 5
    assert {0.0, 0.5, 2.0, 8.0} <= dampings and len(dampings) >= 5
    assert min(scales) == 0.5 and max(scales) == 1.5 and len(scales) >= 5
    assert radius_bound(params) < 1.0


def test_extreme_poses_are_eq25_peaks(params: StewartParameters) -> None:
    poses = extreme_base_poses()
    p, q = poses["eq25+"]
    np.testing.assert_allclose(kin.rot_to_euler(kin.quat_to_rot(q)), [0.125, 0.25, 0.1], atol=1e-12)
    assert p[2] == pytest.approx(0.005)


def test_spectral_radius_of_a_known_matrix() -> None:
    assert spectral_radius(np.array([[0.0, 1.0], [-0.25, 0.0]])) == pytest.approx(0.5)


def _governed_poses(params: StewartParameters, factor: float, cond_limit: float | None = None, random: int = 0) -> list[tuple[Any, ...]]:
    """(base, top, fractions) where the workspace governor (default priority, deck at rest) puts the reference with the deck
    at eq. (25)'s peaks times ``factor``, every combination of signs of heave, roll, pitch and yaw, then at ``random`` poses
    drawn uniformly within those peaks (:func:`fmu.design.governed_check.governed_poses`)."""
    return [(p.base, p.top, p.fractions) for p in governed_poses(params, factor, cond_limit=cond_limit, random=random)]


def _worst_radius(params: StewartParameters, K: np.ndarray, poses: list[tuple[Any, ...]]) -> float:
    """The worst spectral radius at ``poses`` on the main job's plant: the top with its 6.5 kg payload, the default damping
    and leg masses, the FMU's own timing (the plant of every workspace-limit scenario), step 6's shipped hold pose."""
    rot = rotation_gains(params, "mechanism")
    mass = params.top.mass + 6.5
    return max(
        spectral_radius(
            sampled_loop(
                params,
                K,
                rot,
                plant_model(params, mass, params.legs.damping, 1.0, base, top=top),
                attitude=kin.quat_to_rot(top[1]),
                lead=params.controller.active.jacobian_lead,
            )
        )
        for base, top, _ in poses
    )


@pytest.mark.parametrize("factor", [1.2, 1.5, 2.0])
def test_the_governors_reference_poses_pass_the_loop_check(params: StewartParameters, K: np.ndarray, factor: float) -> None:
    """The workspace governor only moves the reference (a prefilter of the deck's measured pose, never of the top's), so the
    tracking error obeys the checked loop linearised at the reference pose instead of home (fmu/DESIGN_NOTES.md,
    "Workspace management"). At every pose it picks with the deck at eq. (25)'s peaks times ``factor``, and at random poses
    within them, the six-axis loop on the main job's plant is within the shipped bound. (The whole uncertainty grid is not:
    tests/test_governed_check.py.)"""
    poses = _governed_poses(params, factor, random=8)
    assert sum(s != (0.0, 0.0) for _, _, s in poses) >= 8, "the check is at poses the governor moved"
    if factor == 2.0:
        assert any(s[1] > 0.0 for _, _, s in poses), "and some with the attitude riding too (the check's body frame)"
    assert _worst_radius(params, K, poses) <= radius_bound(params)


def test_without_the_condition_limit_the_hold_pose_keeps_the_governed_poses_in_the_checked_loop(
    params: StewartParameters, K: np.ndarray
) -> None:
    """At a condition limit of 40 (the dimensionless J_T's, 12.7 at home) the governor shifts the top further (translation
    alone) into poses where the held load's geometric stiffness, acting on the top's drift over the hold, takes the loop
    with J_T at the measured pose past 1 (unstable); step 6's shipped hold pose (fmu/hold_pose.py) keeps the same poses
    within the bound."""
    poses = _governed_poses(params, 2.0, cond_limit=40.0)
    assert all(s[1] == 0.0 for _, _, s in poses)
    measured = params.with_updates({"controller": {"configurations": {"mechanism": {"jacobian_lead": 0.0}}}})
    assert _worst_radius(measured, K, poses) > 1.0
    assert _worst_radius(params, K, poses) <= radius_bound(params)


def test_plant_model_at_home_is_the_default(params: StewartParameters) -> None:
    """The pose argument of the linearisation point: home given explicitly is the default (no other change)."""
    base = extreme_base_poses()["eq25+"]
    a = plant_model(params, 7.86, 2.0, 1.0, base)
    b = plant_model(params, 7.86, 2.0, 1.0, base, top=(np.asarray(params.home_position, dtype=float), np.array([1.0, 0, 0, 0])))
    for x, y in ((a.M, b.M), (a.D, b.D), (a.K_g, b.K_g)):
        np.testing.assert_array_equal(x, y)


def test_n_samples_of_delay_feed_the_controller_the_state_n_samples_old(params: StewartParameters, K: np.ndarray) -> None:
    """Two samples of delay, stepped from a displaced top: the controller's copies hold x_(k-1) and x_(k-2), and the
    loop's first two steps are those of the same loop with every gain zero (the controller still sees the rest state);
    the third differs."""
    gains = configuration_gains(params, "mechanism")
    plant = plant_model(params, 7.86, 2.0, 1.0, extreme_base_poses()["home"])
    Z2 = sampled_loop(params, K, gains, plant, delay=2)
    zero = type(gains)(0 * gains.k1, 0 * gains.k2, 0 * gains.K_res, gains.ratios)
    Zk = sampled_loop(params, np.zeros_like(K), zero, plant, delay=2)
    s = np.zeros(Z2.shape[0])
    s[2] = 1e-3  # 1 mm up
    s1 = Z2 @ s
    s2 = Z2 @ s1
    np.testing.assert_allclose(s1[12:24], s[:12])  # newest copy: the previous plant state
    np.testing.assert_allclose(s2[12:24], s1[:12])
    np.testing.assert_allclose(s2[24:36], s[:12])  # oldest copy: two samples ago
    np.testing.assert_allclose(s2, Zk @ (Zk @ s), atol=1e-18)  # no feedback yet
    assert not np.allclose((Z2 @ s2)[:12], (Zk @ Zk @ Zk @ s)[:12], atol=1e-9)
