"""The legs' inertia seen by the held top (fmu/CONTROLLER.md, step 7d); the C twin is ``fmu/c/feedforward.c``.

With the top held still (its reference) while the deck moves, each U-P-S leg swings about B_i and slides: the base anchor
B_i moves with the deck, the top anchor T_i stays. With ``L_i = l_i n_i`` the leg from B_i to T_i and ``v_b``, ``a_b`` the
anchor's velocity and acceleration (``v + w x r``, ``a + alpha x r + w x (w x r)``, ``r = R_B B_i``), differentiating
``L_i = T_i - b_i`` twice gives ``ldot = -n . v_b``, ``ndot = (-v_b - ldot n) / l``, ``lddot = -n . a_b + l |ndot|^2``,
``nddot = (-a_b - lddot n - 2 ldot ndot) / l``; the cylinder's CoM (at ``d_c`` from B_i) accelerates at
``a_c = a_b + d_c nddot`` and the piston's (at ``d_p = l - e_p``) at ``a_p = a_b + d_p nddot + 2 ldot ndot + lddot n``.

Newton-Euler of the leg with the force ``F_i`` it puts on the top (the top's ``-F_i`` on it at T_i):

* along the leg, the piston's balance: ``F_i . n = f_i - c ldot + m_p (g - a_p) . n``;
* across it, the moments about B_i of the whole leg: the universal joint's moment vanishes as in statics (step 7c), because
  each body's angular momentum about its CoM is ``J omega_perp`` (inertia ``J`` across the leg; the small axial inertia is
  left out) and ``n . d/dt(J omega_perp) = 0``, so ``l n x F_i = -sum_k m_k d_k n x (a_k - g) - J n x nddot`` and
  ``F_perp = -(m_c d_c a_c,perp + m_p d_p a_p,perp + (J_c + J_p) nddot_perp) / l`` besides the weight's share.

This module gives the inertia terms only, ``F_i = -m_p (a_p . n) n - (...)_perp / l``; with ``W = sum_i [F_i; a_T,i x F_i]``
the feed-forward is ``f -= J_T^-T W`` (as for the weight). The velocity-product terms of the deck's twist (centripetal,
Coriolis ``2 ldot ndot``) are in ``a_b``, ``lddot`` and ``nddot``. ``tests/test_feedforward.py`` checks the whole
feed-forward (7b + 7c + 7d) against the multibody plant's inverse dynamics.
"""

from __future__ import annotations

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = ["DeckMotion", "leg_inertia_estimates", "legs_inertia_wrench"]

DeckMotion = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""``(v, w, a, alpha)`` of the deck, world frame: the base origin's velocity and acceleration, angular velocity and acceleration."""


def leg_inertia_estimates(params: StewartParameters, cylinder_mass: float, piston_mass: float) -> tuple[float, float]:
    """[kg m^2] ``(J_c, J_p)``: the inertia across the leg about each body's CoM for these mass estimates, the plant's thin rod
    ``m rod^2 / 12`` with ``rod = rod_length_fraction l0`` (:func:`model.urdf.leg_rod_inertia`)."""
    rod = params.legs.rod_length_fraction * float(np.mean(params.home_leg_lengths))
    return cylinder_mass * rod**2 / 12.0, piston_mass * rod**2 / 12.0


def _across(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    return x - np.sum(x * n, axis=1)[:, None] * n


def legs_inertia_wrench(
    params: StewartParameters,
    pose: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    deck: DeckMotion,
    masses: tuple[float, float],
    inertias: tuple[float, float],
    cylinder_com_from_base: np.ndarray,
    piston_com_from_top: np.ndarray,
) -> np.ndarray:
    """``W`` (6,): the force [N] and torque [N m] (world, about the top centre) the legs' inertia puts on the top held still
    at ``pose = (p, q, p_B, q_B)`` while the deck moves with ``deck``; ``masses = (m_c, m_p)`` [kg], ``inertias = (J_c, J_p)``
    [kg m^2] across the leg about each CoM; the module docstring derives it."""
    p, q, p_B, q_B = pose
    v, w, a, alpha = (np.asarray(x, dtype=float) for x in deck)
    m_c, m_p = masses
    L = kin.leg_vectors(params, p, q, p_B, q_B)
    length = np.linalg.norm(L, axis=1)
    n = L / length[:, None]
    r = params.base_anchors @ kin.quat_to_rot(q_B).T
    wr = kin.cross(np.broadcast_to(w, r.shape), r)
    v_b = v + wr
    a_b = a + kin.cross(np.broadcast_to(alpha, r.shape), r) + kin.cross(np.broadcast_to(w, r.shape), wr)
    ldot = -np.sum(n * v_b, axis=1)
    ndot = (-v_b - ldot[:, None] * n) / length[:, None]
    lddot = -np.sum(n * a_b, axis=1) + length * np.sum(ndot * ndot, axis=1)
    nddot = (-a_b - lddot[:, None] * n - 2.0 * ldot[:, None] * ndot) / length[:, None]
    d_c = np.asarray(cylinder_com_from_base, dtype=float)
    d_p = length - np.asarray(piston_com_from_top, dtype=float)
    a_c = a_b + d_c[:, None] * nddot
    a_p = a_b + d_p[:, None] * nddot + 2.0 * ldot[:, None] * ndot + lddot[:, None] * n
    swing = m_c * d_c[:, None] * _across(a_c, n) + m_p * d_p[:, None] * _across(a_p, n) + sum(inertias) * _across(nddot, n)
    F = -m_p * np.sum(a_p * n, axis=1)[:, None] * n - swing / length[:, None]
    a_T = params.top_anchors @ kin.quat_to_rot(q).T
    return np.concatenate([F.sum(axis=0), kin.cross(a_T, F).sum(axis=0)])
