"""Kinematics: rotations, the Jacobian against finite differences, forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from model import kinematics as kin
from model.parameters import StewartParameters

P = StewartParameters()


def random_pose(rng: np.random.Generator, center: np.ndarray, dp: float, angle: float, rotation) -> tuple[np.ndarray, np.ndarray]:
    return center + rng.uniform(-dp, dp, 3), rotation(rng, angle)


def test_quaternion_rotation_round_trip(random_rotation) -> None:
    """eq. (6) gives a proper rotation and rot_to_quat inverts it (eta >= 0)."""
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = random_rotation(rng, np.pi)
        q = q if q[0] >= 0 else -q
        R = kin.quat_to_rot(q)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(kin.rot_to_quat(R), q, atol=1e-12)


def test_quaternion_product_composes_rotations(random_rotation) -> None:
    rng = np.random.default_rng(1)
    a, b = random_rotation(rng, 3.0), random_rotation(rng, 3.0)
    assert np.allclose(kin.quat_to_rot(kin.quat_multiply(a, b)), kin.quat_to_rot(a) @ kin.quat_to_rot(b), atol=1e-14)


def test_euler_convention_and_inverse() -> None:
    """R = Rz(gamma) Ry(beta) Rx(alpha); rot_to_euler inverts it for |beta| < pi/2."""
    a, b, g = 0.3, -0.4, 1.1
    R = kin.euler_to_rot([a, b, g])
    Rx = kin.euler_to_rot([a, 0, 0])
    Ry = kin.euler_to_rot([0, b, 0])
    Rz = kin.euler_to_rot([0, 0, g])
    assert np.allclose(R, Rz @ Ry @ Rx)
    assert np.allclose(Rx @ [0, 1, 0], [0, np.cos(a), np.sin(a)])
    assert np.allclose(kin.rot_to_euler(R), [a, b, g])


def test_anchor_layout_and_home() -> None:
    """Anchors follow DESIGN.md's formula; the home legs are all equal (about 202 mm)."""
    lam1 = np.pi / 3 - P.top.anchor_gap / 2
    assert np.allclose(P.top_anchors[0], P.top.radius * np.array([np.cos(lam1), np.sin(lam1), 0]))
    assert np.allclose(np.linalg.norm(P.base_anchors, axis=1), P.base.radius)
    l0 = P.home_leg_lengths
    assert np.allclose(l0, l0[0]) and 0.200 < l0[0] < 0.204


def test_jacobian_matches_finite_differences_of_leg_lengths(random_rotation) -> None:
    """dl/dt = J [v_T; w_T; v_B; w_B] (world) for random poses and twists, rel. error < 1e-6."""
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(50):
        p_B, q_B = random_pose(rng, np.zeros(3), 0.01, 0.3, random_rotation)
        p_T, q_T = random_pose(rng, np.asarray(P.home_position), 0.03, 0.3, random_rotation)
        twist = rng.normal(size=12)
        J = kin.jacobian(P, p_T, q_T, p_B, q_B)

        def lengths(s: float, p_T=p_T, q_T=q_T, p_B=p_B, q_B=q_B, twist=twist) -> np.ndarray:
            # move every body along its twist for time s; world-frame angular velocity rotates on the left
            qT = kin.rot_to_quat(kin.exp_so3(s * twist[3:6]) @ kin.quat_to_rot(q_T))
            qB = kin.rot_to_quat(kin.exp_so3(s * twist[9:12]) @ kin.quat_to_rot(q_B))
            return kin.leg_lengths(P, p_T + s * twist[:3], qT, p_B + s * twist[6:9], qB)

        fd = (lengths(h) - lengths(-h)) / (2 * h)
        ldot = J @ twist
        assert np.linalg.norm(ldot - fd) <= 1e-6 * np.linalg.norm(fd)


def test_paper_base_columns_have_the_wrong_sign() -> None:
    """The paper's eq. (10) base columns (+n, +S(R_B B) n) disagree with the derivative; ours are the negatives."""
    J = kin.jacobian(P, P.home_position, [1, 0, 0, 0], [0, 0, 0], [1, 0, 0, 0])
    assert np.allclose(J[:, 6:9], -J[:, 0:3])
    n = J[:, :3]
    paper_base_angular = np.array([kin.skew(b) @ ni for b, ni in zip(P.base_anchors, n, strict=True)])
    assert np.allclose(J[:, 9:], -paper_base_angular)


def test_leg_forces_produce_the_requested_wrench(random_rotation) -> None:
    """f = J_T^-T [u_F; R u_tau] gives back the world force and the world torque R u_tau about the top centre."""
    rng = np.random.default_rng(3)
    p_T, q_T = random_pose(rng, np.asarray(P.home_position), 0.02, 0.2, random_rotation)
    u_F, u_tau = rng.normal(size=3), rng.normal(size=3) * 0.1
    f = kin.leg_forces(P, u_F, u_tau, p_T, q_T, [0, 0, 0], [1, 0, 0, 0])
    L = kin.leg_vectors(P, p_T, q_T, [0, 0, 0], [1, 0, 0, 0])
    n = L / np.linalg.norm(L, axis=1)[:, None]
    arms = P.top_anchors @ kin.quat_to_rot(q_T).T
    assert np.allclose((f[:, None] * n).sum(0), u_F, atol=1e-12)
    assert np.allclose(np.cross(arms, f[:, None] * n).sum(0), kin.quat_to_rot(q_T) @ u_tau, atol=1e-12)


def test_forward_kinematics_inverts_inverse_kinematics(random_rotation) -> None:
    """FK(IK(pose)) == pose to < 1e-10 m across the workspace (base moving too)."""
    rng = np.random.default_rng(4)
    worst = 0.0
    for _ in range(200):
        p_B, q_B = random_pose(rng, np.zeros(3), 0.01, 0.25, random_rotation)
        R_B = kin.quat_to_rot(q_B)
        p_T = p_B + R_B @ (np.asarray(P.home_position) + rng.uniform(-0.03, 0.03, 3))
        q_T = kin.quat_multiply(q_B, random_rotation(rng, 0.25))
        q_T = q_T if q_T[0] >= 0 else -q_T
        lengths = kin.leg_lengths(P, p_T, q_T, p_B, q_B)
        p, q = kin.forward_kinematics(P, lengths, p_B, q_B)
        arms_err = P.top_anchors @ (kin.quat_to_rot(q) - kin.quat_to_rot(q_T)).T
        worst = max(worst, np.max(np.abs(p - p_T)), np.max(np.abs(arms_err)))
    assert worst < 1e-10


def test_forward_kinematics_rejects_unreachable_lengths() -> None:
    """A pose outside the workspace gets a clear KinematicsError, not a wrong answer."""
    lengths = P.home_leg_lengths.copy()
    lengths[0] = 0.6  # one leg far longer than the others can follow
    with pytest.raises(kin.KinematicsError, match=r"did not converge|singular"):
        kin.forward_kinematics(P, lengths)
    with pytest.raises(kin.KinematicsError, match="6 positive finite"):
        kin.forward_kinematics(P, [0.2] * 5)
    with pytest.raises(kin.KinematicsError, match="6 positive finite"):
        kin.forward_kinematics(P, [0.2, 0.2, np.nan, 0.2, 0.2, 0.2])


def test_paper_disturbance_stays_in_stroke_with_top_still() -> None:
    """DESIGN.md: with the top held at home under eq. (25), legs span about 149..251 mm, cond(J_T) < 17."""
    from model.base_motion import PaperWaves

    waves = PaperWaves()
    lmin, lmax, cmax = np.inf, 0.0, 0.0
    for t in np.arange(0.0, 50.0, 0.05):
        b = waves(t)
        legs = kin.leg_lengths(P, P.home_position, [1, 0, 0, 0], b.p, b.q)
        lmin, lmax = min(lmin, legs.min()), max(lmax, legs.max())
        cmax = max(cmax, np.linalg.cond(kin.top_jacobian(P, P.home_position, [1, 0, 0, 0], b.p, b.q)))
    l0 = P.home_leg_lengths[0]
    assert 0.145 < lmin < 0.155 and 0.245 < lmax < 0.255
    assert max(l0 - lmin, lmax - l0) < P.legs.stroke
    assert cmax < 17.5
