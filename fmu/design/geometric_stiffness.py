"""Geometric stiffness of the loaded hexapod: how the held leg forces' wrench changes with the top's pose.

The controller computes the leg forces ``f = J_T^{-T} [u_F; R_T u_tau]`` (model.kinematics.leg_forces)
at the sample pose and holds them for T. When the top moves by ``dx = [dp; dphi]`` within the
hold, the same f act through the moved legs and produce the wrench ``J_T(x)^T f``; its derivative
at fixed f,

    K_g = d(J_T(x)^T f) / dx    [N/m, N, N m/rad]   (6 x 6, world frame, rotation applied on the left),

is the hexapod's geometric stiffness under that load. Positive diagonal entries push the top further
away (a negative mechanical stiffness): about z a loaded hexapod yaws *into* the turn, because the
tilted legs' tension gains a tangential lever arm. The forces that matter are the ones holding the
weight, so ``K_g`` scales with the supported mass: see :func:`holding_stiffness_per_weight`.
"""

from __future__ import annotations

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = ["geometric_stiffness", "holding_stiffness_per_weight"]

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def geometric_stiffness(
    params: StewartParameters,
    forces: np.ndarray,
    step: float = 1e-5,
    base: tuple[np.ndarray, np.ndarray] | None = None,
    pose: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """6 x 6 ``d(J_T^T f)/dx`` with the top at ``pose`` = (p, q) (default home) for fixed leg ``forces`` [N], by central
    differences of step ``step`` (m and rad).

    Columns: top displacement dp (world) then rotation dphi (world, ``q = exp(dphi) q_home``);
    rows: world force then world torque about the top centre. ``base`` = (p_B, q_B), default the base at the origin.
    """
    f = np.asarray(forces, dtype=float)
    if f.shape != (6,) or not np.all(np.isfinite(f)):
        raise ValueError(f"forces must be 6 finite leg forces [N], got {forces!r}")
    if not step > 0:
        raise ValueError(f"step must be positive, got {step!r}")
    p0, q0 = (np.asarray(params.home_position, dtype=float), _IDENTITY) if pose is None else pose
    p_B, q_B = (np.zeros(3), _IDENTITY) if base is None else base

    def wrench(dx: np.ndarray) -> np.ndarray:
        q = kin.quat_multiply(kin.rot_to_quat(kin.exp_so3(dx[3:])), q0)  # rotation applied on the left (world)
        return kin.top_jacobian(params, p0 + dx[:3], q, p_B, q_B).T @ f

    K = np.empty((6, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = step
        K[:, i] = (wrench(e) - wrench(-e)) / (2 * step)
    return K


def holding_stiffness_per_weight(params: StewartParameters) -> np.ndarray:
    """[m] per axis (x, y, z): the rotational diagonal of :func:`geometric_stiffness` per newton of weight held.

    ``kappa_j = c_j * m g``: multiply by the supported weight [N] to get N m/rad. Computed once at
    the top's own mass; the forces, hence K_g, are linear in the weight.
    """
    m = params.top.mass
    K = geometric_stiffness(params, kin.home_weight_forces(params, m))
    return np.diag(K)[3:] / (m * params.gravity)
