"""Mass and inertia the top platform "feels" from the six legs, and the design's uncertainty range.

The paper's model (eq. 3) has massless legs, but a real leg moves with the top: its
cylinder swings about the universal joint at B_i and its piston both slides along the
leg and swings with it. With the base still and the top moving at the twist
``x_dot = [v; w]`` (world frame, about the top centre), the top anchor moves at
``u_i = v + w x a_i = G_i x_dot`` with ``G_i = [I, -S(a_i)]`` and ``a_i = R_T T_i``.
Splitting ``u_i`` along the leg direction n_i and across it:

* the leg swings at ``w_leg = n_i x u_i / l_i`` (the universal joint blocks spin about n_i);
* the cylinder's CoM sits at the fixed distance ``d_c`` from B_i: it only swings;
* the piston's CoM sits at ``d_p = l_i - (1 - f_p) l0`` from B_i: it slides at ``n_i . u_i``
  and swings.

So the leg's kinetic energy is ``1/2 u_i^T M_i u_i`` with::

    M_i = m_p n n^T + (m_c d_c^2 + I_c + m_p d_p^2 + I_p) / l_i^2 (I - n n^T)

(I_c, I_p: thin-rod inertias about their own CoM, across the rod), and the whole set of
legs adds ``M_legs = sum_i G_i^T M_i G_i`` (6 x 6, kg and kg m^2) to the top's inertia:
the kinetic-energy (virtual-work) Jacobian argument. Leg gravity and Coriolis terms are
left out: they are a slowly varying disturbance for the integral/resonant states, not a
change of the loop's inertia.

:func:`mass_range` and :func:`inertia_range` turn this into the ranges the controller is
verified over (and the robust synthesis designs for):
``[m, margin (m + payload + legs)]`` with the design payload (the paper's 6.5 kg) and a 20 % margin, at least
``m + payload + legs x f`` for legs up to f times their nominal masses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = [
    "RANGE_MARGIN",
    "LegInertia",
    "inertia_range",
    "leg_anchor_inertias",
    "leg_damping_matrix",
    "legs_effective_inertia",
    "mass_range",
]

RANGE_MARGIN = 1.2  # multiplier on the heaviest mass/inertia the controller must hold


@dataclass(frozen=True)
class LegInertia:
    """What the legs add at one pose: ``matrix`` is 6 x 6 on ``[v; w]`` (world, about the top centre).

    ``mass`` [kg] is the largest eigenvalue of the translational block (the worst direction),
    ``inertia`` [kg m^2] the diagonal of the rotational block.
    """

    matrix: np.ndarray

    @property
    def mass(self) -> float:
        return float(np.linalg.eigvalsh(self.matrix[:3, :3]).max())

    @property
    def inertia(self) -> np.ndarray:
        return np.diag(self.matrix[3:, 3:]).copy()


def _home_pose(params: StewartParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return np.asarray(params.home_position, dtype=float), np.array([1.0, 0, 0, 0]), np.zeros(3), np.array([1.0, 0, 0, 0])


def leg_anchor_inertias(params: StewartParameters, pose: tuple | None = None) -> np.ndarray:
    """[kg] 6 x 3 x 3 matrices M_i with leg kinetic energy ``1/2 u_i^T M_i u_i`` (u_i: top-anchor velocity).

    ``pose = (p_T, q_T, p_B, q_B)``, default the home pose with the base at the origin.
    """
    p_T, q_T, p_B, q_B = _home_pose(params) if pose is None else pose
    legs = params.legs
    l0 = params.home_leg_lengths
    L = kin.leg_vectors(params, p_T, q_T, p_B, q_B)
    lengths = np.linalg.norm(L, axis=1)
    n = L / lengths[:, None]
    rod = legs.rod_length_fraction * l0
    d_c = legs.cylinder_com_fraction * l0
    d_p = lengths - (1.0 - legs.piston_com_fraction) * l0
    swing = (legs.cylinder_mass * (d_c**2 + rod**2 / 12) + legs.piston_mass * (d_p**2 + rod**2 / 12)) / lengths**2
    nn = n[:, :, None] * n[:, None, :]
    return legs.piston_mass * nn + swing[:, None, None] * (np.eye(3) - nn)


def _anchor_maps(params: StewartParameters, pose: tuple | None) -> np.ndarray:
    """6 x 3 x 6 maps G_i = [I, -S(a_i)] from the top twist to the top-anchor velocities."""
    q_T = _home_pose(params)[1] if pose is None else pose[1]
    a = params.top_anchors @ kin.quat_to_rot(q_T).T
    return np.stack([np.hstack([np.eye(3), -kin.skew(ai)]) for ai in a])


def legs_effective_inertia(params: StewartParameters, pose: tuple | None = None) -> LegInertia:
    """``M_legs = sum_i G_i^T M_i G_i``: the legs' inertia seen by the top at ``pose`` (default home)."""
    G = _anchor_maps(params, pose)
    M = leg_anchor_inertias(params, pose)
    return LegInertia(np.einsum("kia,kij,kjb->ab", G, M, G))


def leg_damping_matrix(params: StewartParameters, pose: tuple | None = None) -> np.ndarray:
    """[N s/m, N m s] 6 x 6 damping ``c J_T^T J_T`` the actuators' viscous damping puts on the top twist."""
    p_T, q_T, p_B, q_B = _home_pose(params) if pose is None else pose
    J = kin.top_jacobian(params, p_T, q_T, p_B, q_B)
    return params.legs.damping * J.T @ J


def mass_range(
    params: StewartParameters, payload: float | None = None, margin: float = RANGE_MARGIN, leg_factor: float = 1.0
) -> tuple[float, float]:
    """[kg] ``(m, max(margin (m + payload + legs), m + payload + leg_factor legs))``; payload defaults to
    max(controller.design_payload, payload.mass), ``leg_factor`` is the heaviest legs' multiple of the nominal."""
    payload = max(params.controller.design_payload, params.payload.mass) if payload is None else payload
    m, legs = params.top.mass, legs_effective_inertia(params).mass
    return m, max(margin * (m + payload + legs), m + payload + leg_factor * legs)


def inertia_range(params: StewartParameters, margin: float = RANGE_MARGIN) -> tuple[float, float]:
    """[kg m^2] smallest I_m axis to ``margin`` times the largest axis of I_m + payload + legs.

    A payload at an offset adds ``m_pl |c|^2``-type terms (parallel axes); the default point
    mass at the centre adds nothing.
    """
    from model.payload import top_with_payload

    loaded = params.with_updates({"payload": {"ramp_time": 0.0}})  # the whole payload, whenever it arrives
    I_all = np.diag(top_with_payload(loaded, 0.0).inertia) + legs_effective_inertia(params).inertia
    return float(np.min(params.top.inertia)), float(margin * np.max(I_all))
