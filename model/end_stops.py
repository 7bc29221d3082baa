"""End stops enforced: each leg's length stays within ``l0 +- stroke`` through an inelastic stop.

A leg that has gone past its stop during a substep is put back on it at the substep's end, in two
projections (a Moreau-type time stepping of a unilateral contact with restitution 0):

1. position: the nearest top pose where the legs past their stop are on it (:func:`stopped_pose`); the
   plant re-assembles its state there;
2. velocity: the impulse of a perfectly inelastic contact, the kinetic-metric projection
   ``min 1/2 dx^T M dx  s.t.  A dx = r`` with A the rows the plant keeps (its closures, its prescribed
   base) and the stopped legs' rates (r = minus those rates), one KKT solve (:func:`inelastic_impulse`).
   The active set is the legs on a stop moving outward; a leg whose impulse would pull it onto its stop
   (adhesion) is released, a leg pushed outward by the others' impulses is added, until neither happens.

Without a leg past its stop nothing is computed beyond one comparison per leg, so a plant that never
reaches its stops pays nothing for them. Every tolerance is a fraction of the platform's own scales (:mod:`model.scale`),
so the stops work alike on a centimetre hexapod and a metre one. The stops are internal to each leg (cylinder on piston): they
do not act on the deck, which only sees their effect on the motion.
"""

from __future__ import annotations

import math

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters
from model.scale import dimensionless_jacobian, platform_scale

__all__ = ["CONTACT_FRACTION", "any_beyond", "clamped_lengths", "contact_tolerance", "inelastic_impulse", "stopped_pose"]

CONTACT_FRACTION = 5e-9
"""a leg within this fraction of the mean home leg length of its stop is on it: far above the rounding of a leg's length
(~1e-16 of it), where :func:`stopped_pose` puts it, and far below any stroke."""
POSE_FRACTION = 5e-13
""":func:`stopped_pose` has converged when the stopped legs are on their stops to this fraction of the mean leg length."""
STEP_FRACTION = 1.0 / 6.0
""":func:`stopped_pose`'s steps move the top's centre by at most this fraction of the stroke."""
RATE_FRACTION = 1e-12
"""a leg rate below this fraction of the platform's speed scale ``sqrt(g l)`` (l the mean home leg length) is no motion
(:func:`inelastic_impulse`)."""


def contact_tolerance(params: StewartParameters) -> float:
    """[m] a leg within this distance of its stop is on it (:data:`CONTACT_FRACTION` of the platform's size)."""
    return CONTACT_FRACTION * platform_scale(params).length


def any_beyond(lengths: np.ndarray, params: StewartParameters) -> bool:
    """True when a leg is past its stop (``|l - l0| > stroke``): the only test made while no leg is near one."""
    stroke = params.legs.stroke
    return any(abs(x - x0) > stroke for x, x0 in zip(lengths.tolist(), params.home_leg_lengths.tolist(), strict=True))


def clamped_lengths(lengths: np.ndarray, params: StewartParameters) -> np.ndarray:
    """[m] the leg lengths with those past a stop put on it."""
    l0, stroke = params.home_leg_lengths, params.legs.stroke
    return np.clip(lengths, l0 - stroke, l0 + stroke)


def stopped_pose(
    params: StewartParameters, lengths: np.ndarray, p_T: np.ndarray, q_T: np.ndarray, p_B: np.ndarray, q_B: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The top pose nearest (p_T, q_T) whose legs past a stop are on it, the others free: (p, q scalar first).

    Gauss-Newton on those legs' lengths alone (rows of J_T, damped minimum-norm steps of bounded size): fewer equations
    than the top's six coordinates unless every leg is past a stop, so it stays defined at the mechanism's singular poses
    too, where forward kinematics of all six lengths has no unique answer.
    """
    l0, stroke = params.home_leg_lengths, params.legs.stroke
    past = np.abs(lengths - l0) > stroke
    target = clamped_lengths(lengths, params)[past]
    scale = platform_scale(params)
    tolerance, largest_step = POSE_FRACTION * scale.length, STEP_FRACTION * stroke
    p, R = np.asarray(p_T, dtype=float).copy(), kin.quat_to_rot(q_T)
    for _ in range(60):
        q = kin.rot_to_quat(R)
        residual = kin.leg_lengths(params, p, q, p_B, q_B)[past] - target
        if np.max(np.abs(residual)) < tolerance:
            break
        # damped least squares on the dimensionless J_T (the top's rotation as the lever's arc): "nearest" weighs a
        # turn as the displacement it gives the anchors, the same on a platform of any size, and the damping 1e-12 is
        # relative to rows of unit size (it only matters at a singular pose); each step at most STEP_FRACTION of the
        # stroke and 0.1 rad
        J = dimensionless_jacobian(kin.top_jacobian(params, p, q, p_B, q_B), params)[past]
        dx = J.T @ np.linalg.solve(J @ J.T + 1e-12 * np.eye(J.shape[0]), -residual)
        dx[3:] /= scale.lever
        dx *= min(1.0, largest_step / max(float(np.linalg.norm(dx[:3])), 1e-300), 0.1 / max(float(np.linalg.norm(dx[3:])), 1e-300))
        p = p + dx[:3]
        R = kin.exp_so3(dx[3:]) @ R
    return p, kin.rot_to_quat(R)


def _sides(lengths: np.ndarray, params: StewartParameters) -> np.ndarray:
    """+1 for a leg on its upper stop, -1 on its lower one, 0 between (within :func:`contact_tolerance`)."""
    dl = lengths - params.home_leg_lengths
    on = np.abs(dl) >= params.legs.stroke - contact_tolerance(params)
    return np.where(on, np.sign(dl), 0.0)


def inelastic_impulse(
    M: np.ndarray,
    kept: np.ndarray | None,
    D: np.ndarray,
    d0: np.ndarray,
    x: np.ndarray,
    lengths: np.ndarray,
    params: StewartParameters,
) -> tuple[np.ndarray, np.ndarray]:
    """The velocity after the legs' inelastic stops: (x', legs stopped).

    ``M`` the plant's mass matrix in its velocity coordinates x; ``kept`` rows whose velocity must not change
    (the closures' and the prescribed base's, None when there are none); the leg rates are ``D x + d0``;
    ``lengths`` the legs' lengths (already on or within their stops). Solves, for the active legs s,

        [M  A^T] [dx]   [ 0 ]
        [A   0 ] [mu] = [ r ],   A = [kept; D_s],   r = [0; -(D_s x + d0_s)],

    the impulse ``-mu`` on the stopped legs (it must push a leg away from its stop: sign opposite to its side).
    """
    side = _sides(lengths, params)
    rate_tolerance = RATE_FRACTION * math.sqrt(params.gravity * platform_scale(params).length)
    rates = D @ x + d0
    active = (side != 0) & (rates * side > 0)
    stopped = np.zeros(6, dtype=bool)
    n, k = x.size, 0 if kept is None else kept.shape[0]
    for _ in range(12):  # each pass adds or releases a leg; a handful suffices
        if not active.any():
            return x, stopped
        A = D[active] if kept is None else np.vstack([kept, D[active]])
        m = A.shape[0]
        K = np.zeros((n + m, n + m))
        K[:n, :n], K[:n, n:], K[n:, :n] = M, A.T, A
        rhs = np.zeros(n + m)
        rhs[n + k :] = -rates[active]
        # least squares: at a singular pose of the mechanism the stopped legs' rows depend on the closures' (or the mass
        # matrix loses rank, a universal joint at its quarter turn), where a plain solve would return an unbounded impulse
        sol = _equilibrated_lstsq(K, rhs, n)
        x_new, impulse = x + sol[:n], np.zeros(6)
        impulse[active] = -sol[n + k :]
        new_rates = D @ x_new + d0
        adhesive = active & (impulse * side > 0)
        entering = (side != 0) & ~active & (new_rates * side > rate_tolerance)
        stopped = active.copy()
        if not adhesive.any() and not entering.any():
            return x_new, stopped
        active = (active & ~adhesive) | entering
    return x_new, stopped


def _equilibrated_lstsq(K: np.ndarray, rhs: np.ndarray, n: int) -> np.ndarray:
    """The least-squares solution of the KKT system ``K y = rhs`` (mass block ``K[:n, :n]``), truncated at 1e-8 of the
    largest singular value after a symmetric diagonal scaling: the mass block to a unit diagonal, then each constraint
    row to unit norm.

    The KKT matrix mixes masses (kg, kg m^2: from grams on a bench hexapod to tonnes on a gangway) with the constraints'
    dimensionless and metre rows: unscaled, its singular values spread with the platform's mass and size, and a fixed
    rcond would drop genuine directions on some platforms and keep rounding noise on others.
    """
    d = np.diag(K)[:n]
    s = np.ones(K.shape[0])
    s[:n] = 1.0 / np.sqrt(np.where(d > 0.0, d, 1.0))
    rows = np.linalg.norm(K[n:, :n] * s[None, :n], axis=1)
    s[n:] = 1.0 / np.where(rows > 0.0, rows, 1.0)
    y = np.linalg.lstsq(s[:, None] * K * s[None, :], s * rhs, rcond=1e-8)[0]
    return s * y
