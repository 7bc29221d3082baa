"""The legs' own weight as a wrench on the top (fmu/CONTROLLER.md, step 7c), for the optional leg-mass feed-forward.

Each U-P-S leg i (unit vector ``n_i``, length ``l_i`` from B_i to T_i) is a cylinder of mass ``m_c`` with its CoM at
``d_c,i`` from B_i and a piston of mass ``m_p`` with its CoM at ``d_p,i = l_i - e_p,i`` from B_i (``e_p,i`` from T_i: the
piston moves with the top end). With the top held still the force ``F_i`` the leg puts on the top is, besides the actuator's
``f_i n_i``:

* across the leg, from the moments about B_i of the forces on the whole leg: the spherical joint at T_i carries a force
  only, the universal joint's moment (about the axis normal to its two axes) has no component along ``n_i`` that the
  other moments could balance, so it vanishes in statics, and ``l_i n_i x F_i = (m_c d_c,i + m_p d_p,i) n_i x g``:
  ``F_perp = ((m_c d_c,i + m_p d_p,i) / l_i) g_perp`` (the top carries that share of the leg's weight);
* along the leg, from the piston's balance (the prismatic joint carries no axial force but the actuator's):
  ``F_i . n_i = f_i + m_p (g . n_i)``.

With ``g = (0, 0, -g)`` and the anchors ``a_i = R_T T_i``, ``W_legs = sum_i [F_i; a_i x F_i]`` (world frame, about the top
centre); the rigid top's statics ``J_T^T f + W_top + W_legs = 0`` (eq. 10) then say that ``J_T^-T (-W_legs)`` added to the
commanded forces carries the legs. ``tests/test_fmu_leg_gravity.py`` checks this against the multibody plant's holding forces.
"""

from __future__ import annotations

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = ["leg_com_distances", "legs_gravity_wrench"]


def leg_com_distances(params: StewartParameters) -> tuple[np.ndarray, np.ndarray]:
    """[m] ``(d_c, e_p)``, six each: the cylinder's CoM from B_i and the piston's CoM from T_i along each leg.

    From :class:`model.parameters.LegParameters` as the plant builds the legs (``model/urdf.py``): ``d_c = f_c l0_i`` and,
    the piston's CoM being at ``f_p l0_i`` from B_i at the home length ``l0_i``, ``e_p = (1 - f_p) l0_i``.
    """
    l0 = params.home_leg_lengths
    legs = params.legs
    return legs.cylinder_com_fraction * l0, (1.0 - legs.piston_com_fraction) * l0


def legs_gravity_wrench(
    params: StewartParameters,
    p: np.ndarray,
    q: np.ndarray,
    p_B: np.ndarray,
    q_B: np.ndarray,
    cylinder_mass: float,
    piston_mass: float,
    cylinder_com_from_base: np.ndarray,
    piston_com_from_top: np.ndarray,
    gravity: float | None = None,
) -> np.ndarray:
    """``W_legs`` (6,): the force [N] and torque [N m] (world frame, about the top centre) the legs' weight puts on the top
    held at the pose ``(p, q)`` over the base at ``(p_B, q_B)`` (unit quaternions, scalar first); see the module docstring.

    ``gravity`` [m/s^2] defaults to ``params.gravity``.
    """
    g = np.array([0.0, 0.0, -(params.gravity if gravity is None else gravity)])
    L = kin.leg_vectors(params, p, q, p_B, q_B)
    length = np.linalg.norm(L, axis=1)
    n = L / length[:, None]
    gn = n @ g
    swing = (cylinder_mass * np.asarray(cylinder_com_from_base) + piston_mass * (length - np.asarray(piston_com_from_top))) / length
    F = piston_mass * gn[:, None] * n + swing[:, None] * (g - gn[:, None] * n)
    a_T = params.top_anchors @ kin.quat_to_rot(q).T
    return np.concatenate([F.sum(axis=0), kin.cross(a_T, F).sum(axis=0)])
