"""Kinematics shared by the plants and the controller: rotations, legs, Jacobian, FK.

Conventions (DESIGN.md): quaternions scalar first ``q = [eta, eps]``; Euler angles
``r = [alpha, beta, gamma]`` with ``R = Rz(gamma) Ry(beta) Rx(alpha)``; leg vector
``L_i = R_T T_i + p_T - R_B B_i - p_B`` (eq. 5) with ``n_i = L_i / |L_i|`` pointing from
the base anchor to the top anchor.

Jacobian frames, decided once: the angular columns use **world-frame** angular
velocities, so ``dl/dt = J [v_T; w_T; v_B; w_B]`` with every vector in the world frame.
Consequently the torque handed to ``J_T^{-T}`` is the world torque ``R_T u_tau``
(``u_tau`` is body-frame, eq. 3). Eq. (7) of the paper writes ``S(omega) R T`` with a
body-frame omega, which is only right for a world-frame one, and eq. (10) carries the
wrong sign on the base columns: differentiating eq. (5) gives ``-n_i`` and
``-(R_B B_i x n_i)`` there (tests/test_kinematics.py checks against finite differences).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from model.scale import jacobian_condition, platform_scale

if TYPE_CHECKING:
    from model.parameters import StewartParameters

__all__ = [
    "FK_TOLERANCE",
    "SINGULAR_CONDITION",
    "UNIT_QUATERNION_TOLERANCE",
    "KinematicsError",
    "cross",
    "euler_to_rot",
    "exp_so3",
    "forward_kinematics",
    "home_weight_forces",
    "jacobian",
    "leg_directions",
    "leg_forces",
    "leg_lengths",
    "leg_vectors",
    "quat_multiply",
    "quat_to_rot",
    "quat_turned",
    "rot_to_euler",
    "rot_to_quat",
    "rotation_angle",
    "skew",
    "to_euler",
    "top_jacobian",
]

ArrayLike = np.ndarray | tuple | list


UNIT_QUATERNION_TOLERANCE = 1e-3
FK_TOLERANCE = 5e-12
"""forward kinematics' default convergence: the legs' lengths to this fraction of the mean home leg length."""
SINGULAR_CONDITION = 1e8
"""condition number of the dimensionless J_T (:func:`model.scale.jacobian_condition`) taken as singular."""
"""DESIGN.md: a quaternion input within this of unit norm is renormalised; further off is an error."""


class KinematicsError(ValueError):
    """A pose the mechanism cannot take, or a forward-kinematics solve that failed."""


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b along the last axis; several times faster than ``np.cross`` on small arrays."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape == b.shape == (3,):  # plain floats: one array construction
        a1, a2, a3 = a.tolist()
        b1, b2, b3 = b.tolist()
        return np.array((a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1))
    # (a_y b_z - a_z b_y, a_z b_x - a_x b_z, a_x b_y - a_y b_x) with the components cyclically permuted by take()
    return a.take(_NEXT, axis=-1) * b.take(_PREV, axis=-1) - a.take(_PREV, axis=-1) * b.take(_NEXT, axis=-1)


_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])


def skew(x: ArrayLike) -> np.ndarray:
    """S(x) with ``S(x) y = x cross y`` (paper footnote 1)."""
    x1, x2, x3 = x
    return np.array([[0.0, -x3, x2], [x3, 0.0, -x1], [-x2, x1, 0.0]])


def quat_to_rot(q: ArrayLike) -> np.ndarray:
    """Rotation matrix of a scalar-first unit quaternion, eq. (6): I + 2 eta S(eps) + 2 S(eps)^2."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else (float(c) for c in q)
    # eq. (6) written out (S^2 = eps eps^T - |eps|^2 I): one array construction instead of a dozen numpy calls
    return np.array(
        (
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        )
    ).reshape(3, 3)


def rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Scalar-first unit quaternion with eta >= 0 of a rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    d = np.array([tr, R[0, 0], R[1, 1], R[2, 2]])
    k = int(np.argmax(d))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    else:
        i, j, m = [(0, 1, 2), (1, 2, 0), (2, 0, 1)][k - 1]
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[m, m])
        q = np.empty(4)
        q[0] = (R[m, j] - R[j, m]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + m] = (R[m, i] + R[i, m]) / s
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quat_multiply(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Hamilton product ``a * b`` of scalar-first quaternions (R(a b) = R(a) R(b))."""
    a0, av = a[0], np.asarray(a[1:], dtype=float)
    b0, bv = b[0], np.asarray(b[1:], dtype=float)
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av + cross(av, bv)])


def quat_turned(q: ArrayLike, phi: ArrayLike) -> np.ndarray:
    """``q exp(phi / 2)`` renormalised: the unit quaternion ``q`` turned by the body rotation vector ``phi`` [rad]."""
    phi = np.asarray(phi, dtype=float)
    angle = math.sqrt(float(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]))
    s = 0.5 if angle < 1e-12 else math.sin(0.5 * angle) / angle
    out = quat_multiply(q, np.array([1.0 if angle < 1e-12 else math.cos(0.5 * angle), *(s * phi)]))
    return out / math.sqrt(float(out @ out))


def euler_to_rot(r: ArrayLike) -> np.ndarray:
    """R = Rz(gamma) Ry(beta) Rx(alpha) for ``r = [alpha, beta, gamma]`` [rad]."""
    a, b, c = r
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def rot_to_euler(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_to_rot` for |beta| < pi/2: ``[alpha, beta, gamma]`` [rad]."""
    beta = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    alpha = np.arctan2(R[2, 1], R[2, 2])
    gamma = np.arctan2(R[1, 0], R[0, 0])
    return np.array([alpha, beta, gamma])


def to_euler(q: np.ndarray) -> np.ndarray:
    """[rad] (N, 3) Euler angles ``[alpha, beta, gamma]`` (R = Rz Ry Rx) of (N, 4) scalar-first quaternions.

    Vectorised :func:`rot_to_euler` of :func:`quat_to_rot`, with the five matrix entries it needs written out from eq. (6).
    The components are copied to contiguous rows first: a recorder's quaternions are strided views of its wide rows.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    w, x, y, z = np.ascontiguousarray(q.T)
    r00 = 1.0 - 2.0 * (y * y + z * z)
    r10 = 2.0 * (x * y + w * z)
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    out = np.empty((q.shape[0], 3))
    np.arctan2(r21, r22, out=out[:, 0])
    np.negative(np.arcsin(np.minimum(np.maximum(r20, -1.0), 1.0)), out=out[:, 1])  # np.clip's values, at a fraction of its cost
    np.arctan2(r10, r00, out=out[:, 2])
    return out


def rotation_angle(q: np.ndarray) -> np.ndarray:
    """[rad] (N,) angle of each rotation of (N, 4) scalar-first quaternions from the identity, ``2 atan2(|eps|, |eta|)``
    (sign-invariant: q and -q give the same angle)."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    return 2.0 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), np.abs(q[:, 0]))


def leg_vectors(params: StewartParameters, p_T: ArrayLike, q_T: ArrayLike, p_B: ArrayLike, q_B: ArrayLike) -> np.ndarray:
    """[m] 6 x 3 leg vectors L_i of eq. (5), world frame."""
    top = params.top_anchors @ quat_to_rot(q_T).T + np.asarray(p_T, dtype=float)
    base = params.base_anchors @ quat_to_rot(q_B).T + np.asarray(p_B, dtype=float)
    return top - base


def leg_lengths(params: StewartParameters, p_T: ArrayLike, q_T: ArrayLike, p_B: ArrayLike, q_B: ArrayLike) -> np.ndarray:
    """[m] the six leg lengths |L_i| (inverse kinematics, eq. 5)."""
    return np.linalg.norm(leg_vectors(params, p_T, q_T, p_B, q_B), axis=1)


def leg_directions(a_T: np.ndarray, L: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows of J_T (eq. 10, world angular columns) from the world top anchors ``a_T = R_T T_i`` and the leg
    vectors ``L`` (6 x 3 each): the unit leg vectors n_i and the angular parts ``a_i x n_i``."""
    n = L / np.sqrt(np.einsum("ij,ij->i", L, L))[:, None]
    return n, cross(a_T, n)


def jacobian(params: StewartParameters, p_T: ArrayLike, q_T: ArrayLike, p_B: ArrayLike, q_B: ArrayLike) -> np.ndarray:
    """6 x 12 Jacobian with ``dl/dt = J [v_T; w_T; v_B; w_B]``, all world frame (eq. 9-10, base signs corrected)."""
    L = leg_vectors(params, p_T, q_T, p_B, q_B)
    a_T = params.top_anchors @ quat_to_rot(q_T).T
    a_B = params.base_anchors @ quat_to_rot(q_B).T
    n, angular = leg_directions(a_T, L)
    return np.hstack([n, angular, -n, -cross(a_B, n)])


def top_jacobian(params: StewartParameters, p_T: ArrayLike, q_T: ArrayLike, p_B: ArrayLike, q_B: ArrayLike) -> np.ndarray:
    """6 x 6 top-platform part J_T (world-frame angular columns)."""
    return jacobian(params, p_T, q_T, p_B, q_B)[:, :6]


def leg_forces(
    params: StewartParameters, u_F: ArrayLike, u_tau_body: ArrayLike, p_T: ArrayLike, q_T: ArrayLike, p_B: ArrayLike, q_B: ArrayLike
) -> np.ndarray:
    """[N] ``f = J_T^{-T} [u_F; R_T u_tau]``: leg forces producing the world force u_F and body torque u_tau."""
    J = top_jacobian(params, p_T, q_T, p_B, q_B)
    w = np.concatenate([np.asarray(u_F, dtype=float), quat_to_rot(q_T) @ np.asarray(u_tau_body, dtype=float)])
    return np.linalg.solve(J.T, w)


def home_weight_forces(params: StewartParameters, mass: float) -> np.ndarray:
    """[N] leg forces that carry the weight ``mass * g`` of a massless-leg top at home (no torque, base at rest at the origin)."""
    if not (isinstance(mass, int | float) and math.isfinite(mass) and mass > 0):
        raise ValueError(f"mass must be a positive finite number of kg, got {mass!r}")
    identity = (1.0, 0.0, 0.0, 0.0)
    return leg_forces(params, (0.0, 0.0, mass * params.gravity), (0.0, 0.0, 0.0), params.home_position, identity, (0.0, 0.0, 0.0), identity)


def exp_so3(phi: ArrayLike) -> np.ndarray:
    """Rotation matrix of the rotation vector ``phi`` [rad] (Rodrigues' formula)."""
    phi = np.asarray(phi, dtype=float)
    angle = np.linalg.norm(phi)
    if angle < 1e-12:
        return np.eye(3) + skew(phi)
    K = skew(phi / angle)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def forward_kinematics(
    params: StewartParameters,
    lengths: ArrayLike,
    p_B: ArrayLike = (0.0, 0.0, 0.0),
    q_B: ArrayLike = (1.0, 0.0, 0.0, 0.0),
    guess: tuple[ArrayLike, ArrayLike] | None = None,
    tol: float | None = None,
    max_iter: int = 30,
) -> tuple[np.ndarray, np.ndarray]:
    """Top pose ``(p_T, q_T)`` whose legs have ``lengths``, by Newton's method.

    The step uses J_T (world angular columns) and updates the rotation on the left,
    ``R <- exp(S(dphi)) R``, so each iteration is exact to first order. ``guess`` defaults
    to the home pose carried by the base; ``tol`` [m] on the legs' lengths defaults to
    :data:`FK_TOLERANCE` times the platform's size (:mod:`model.scale`). Raises :class:`KinematicsError` when the
    iteration does not converge (pose outside the workspace) or the Jacobian is singular.
    """
    lengths = np.asarray(lengths, dtype=float)
    if lengths.shape != (6,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise KinematicsError(f"leg lengths must be 6 positive finite numbers, got {lengths}")
    R_B = quat_to_rot(q_B)
    if tol is None:
        tol = FK_TOLERANCE * platform_scale(params).length
    if guess is None:
        p = np.asarray(p_B, dtype=float) + R_B @ np.asarray(params.home_position)
        R = R_B.copy()
    else:
        p, R = np.asarray(guess[0], dtype=float).copy(), quat_to_rot(guess[1])
    for _ in range(max_iter):
        q = rot_to_quat(R)
        residual = leg_lengths(params, p, q, p_B, q_B) - lengths
        if np.max(np.abs(residual)) < tol:
            return p, q
        J = top_jacobian(params, p, q, p_B, q_B)
        cond = jacobian_condition(J, params)
        if cond > SINGULAR_CONDITION:
            raise KinematicsError(f"forward kinematics hit a singular Jacobian (cond {cond:.3g}, dimensionless J_T) for lengths {lengths}")
        dx = np.linalg.solve(J, -residual)
        p = p + dx[:3]
        R = exp_so3(dx[3:]) @ R
    raise KinematicsError(
        f"forward kinematics did not converge in {max_iter} iterations for leg lengths {np.round(lengths, 6)} m "
        f"(residual {np.max(np.abs(residual)):.3g} m): the pose is outside the workspace or far from the guess"
    )
