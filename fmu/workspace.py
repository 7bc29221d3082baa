"""Workspace management: the reference governor that keeps every leg off its end stops (fmu/CONTROLLER.md, step 0).

The Python twin of ``fmu/c/workspace.c``; the two agree to round-off (tests/test_fmu_agreement.py, tests/test_workspace.py).

At each sample the governor looks at the deck (its measured pose and twist) and the set reference (``ref.p``, attitude
level). A pose of the top is *admissible* when every leg length stays inside its usable range less the margin, now and on the
deck predicted over ``look_ahead`` seconds (:func:`horizon`: from its twist and, the less the reference rides the more, its
acceleration), cond_1(J_T) stays below ``cond_limit`` and the legs' rates below the velocity limit (if any). Between the
set reference and riding with the deck the governor moves two fractions
``s = (s_t, s_r)``: the attitude ``q(s_r) = exp(s_r log q_B)``, and the position whose legs best fit (least squares) the
lengths ``l_set + s_t (mid - l_set)``, each leg's length moving straight from where the set reference (at attitude q) puts it
toward the middle of its range. At ``s = (1, 1)`` the top rides with the deck (for ``r`` at home, exactly: every leg at its
home length).

With the default priority (``translation``) the smallest admissible ``s_t`` with ``s_r = 0`` is searched first (a scan and a
bisection),
and only if ``s_t = 1`` is not enough the smallest ``s_r`` with ``s_t = 1``; ``rotation`` swaps the two. The fractions then
follow that target through a rate- and acceleration-limited second-order filter, so the reference actually used is smooth
and returns to the set reference when the sea allows. The governor reads the deck and the set reference only, never the
top: it is a prefilter of an exogenous signal, so the closed loop it feeds is the loop the design checks
(fmu/DESIGN_NOTES.md, "Workspace management").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fmu.workspace_parameters import PRIORITIES, GovernorParameters, start_values
from model import kinematics as kin
from model.parameters import StewartParameters
from model.scale import anchor_lever

__all__ = [
    "BISECTION_STEPS",
    "GAUSS_NEWTON_STEPS",
    "HORIZON_POINTS",
    "PRIORITIES",
    "RATE_STEP",
    "SCAN_STEPS",
    "STEADY_SLACK",
    "GovernorParameters",
    "GovernorResult",
    "admissible",
    "deck_ahead",
    "govern",
    "governed_pose",
    "horizon",
    "limit_step",
    "reference_twist",
    "search_target",
    "start_values",
    "steady",
]

SCAN_STEPS = 32
"""Steps per unit fraction of the target search's walk (admissible gaps or sets narrower than 1/32 may be passed over)."""

BISECTION_STEPS = 14
"""Halvings of a walk step in the target search (resolution 2^-19)."""

GAUSS_NEWTON_STEPS = 4
"""Gauss-Newton steps of the governed position's least-squares fit (:func:`governed_pose`)."""

HORIZON_POINTS = 2
"""The look-ahead's checks: the deck predicted at ``look_ahead k / HORIZON_POINTS``, k = 1 ... (a second-order prediction
can peak inside the horizon: two points miss at most |l''| look_ahead^2 / 32 of a leg's peak)."""

RATE_STEP = 1e-3
"""[s] the deck's extrapolation for the legs' rates (a difference) under the velocity limit."""


@dataclass(frozen=True)
class Deck:
    """The measured deck at a sample: pose (p_B, R_B), twist (v_B, w_B world), rotation vector of q_B, the set reference r,
    acceleration (a_B, alpha_B world; zero: the deck's prediction from its twist alone)."""

    p: np.ndarray
    R: np.ndarray
    q: np.ndarray
    v: np.ndarray
    w: np.ndarray
    phi: np.ndarray
    r: np.ndarray
    a: np.ndarray = field(default_factory=lambda: np.zeros(3))
    alpha: np.ndarray = field(default_factory=lambda: np.zeros(3))


def deck(
    base_p: np.ndarray,
    base_q: np.ndarray,
    base_v: np.ndarray,
    base_omega: np.ndarray,
    ref_p: np.ndarray,
    base_a: np.ndarray | None = None,
    base_omega_dot: np.ndarray | None = None,
) -> Deck:
    """The deck from the validated inputs (``base_q`` unit, ``base_omega`` and ``base_omega_dot`` in the base frame; no
    acceleration given: zero)."""
    R = kin.quat_to_rot(base_q)
    a = np.zeros(3) if base_a is None else base_a
    alpha = np.zeros(3) if base_omega_dot is None else R @ base_omega_dot
    return Deck(base_p, R, base_q, base_v, R @ base_omega, rotation_vector(base_q), ref_p, a, alpha)


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """log of the unit quaternion ``q`` (its non-negative scalar form) as a rotation vector."""
    q = q if q[0] >= 0.0 else -q
    n = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    factor = 2.0 / q[0] if n < 1e-12 else 2.0 * math.atan2(n, q[0]) / n
    return factor * q[1:]


def _exp(phi: np.ndarray, s: float) -> np.ndarray:
    """The unit quaternion exp(s phi / 2): the attitude a fraction s of the way from level to the rotation vector phi."""
    theta = s * math.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    if theta < 1e-12:
        return np.array([1.0, 0.5 * s * phi[0], 0.5 * s * phi[1], 0.5 * s * phi[2]])
    k = math.sin(0.5 * theta) / theta * s
    return np.array([math.cos(0.5 * theta), k * phi[0], k * phi[1], k * phi[2]])


def _legs(params: StewartParameters, d: Deck, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lengths, unit vectors and the anchors a_T = R T_i, a_B = R_B B_i of the legs with the top at (p, R) (eq. 5)."""
    a_T, a_B = params.top_anchors @ R.T, params.base_anchors @ d.R.T
    L = a_T + p - a_B - d.p
    length = np.sqrt(np.sum(L * L, axis=1))
    return length, L / length[:, None], a_T, a_B


def deck_ahead(d: Deck, tau: float, keep: float = 0.0) -> Deck:
    """The deck extrapolated ``tau`` seconds on from its present twist and ``keep`` times its acceleration (0: the twist
    alone): ``p_B + tau v_B + keep tau^2 a_B / 2``, ``exp(tau w_B + keep tau^2 alpha_B / 2) q_B``."""
    theta = tau * d.w + 0.5 * tau * tau * (keep * d.alpha)
    q = kin.quat_multiply(_exp(theta, 1.0), d.q)
    return Deck(d.p + tau * d.v + 0.5 * tau * tau * (keep * d.a), kin.quat_to_rot(q), q, d.v, d.w, rotation_vector(q), d.r)


def horizon(g: GovernorParameters, d: Deck, s: tuple[float, float]) -> list[Deck]:
    """The decks the pose at the fractions ``s`` is checked on over the look-ahead: at ``look_ahead k / HORIZON_POINTS``,
    extrapolated with the deck's acceleration times ``1 - max(s)``. From the set reference the prediction is second order
    (a short wave turns within the horizon, where the twist alone runs on straight); the further the reference rides, the
    more of the straight-line prediction it keeps, the lead a large ride needs (the top lags a reference moving with the
    deck); at a whole ride (either fraction 1) the twist alone."""
    keep = 1.0 - max(s)
    return [deck_ahead(d, g.look_ahead * (k + 1) / HORIZON_POINTS, keep) for k in range(HORIZON_POINTS)]


STEADY_SLACK = 1e-6
"""[m] kept beyond the margin by :func:`steady`'s bound, for the round-off of the lengths it bounds."""


def steady(params: StewartParameters, g: GovernorParameters, d: Deck) -> bool:
    """Whether the legs at the set reference stay inside the range less the margin (and :data:`STEADY_SLACK`) on every deck
    of :func:`horizon` at ``s = 0``, by a bound that needs no prediction: within ``t <= look_ahead`` the predicted deck moves
    its anchor ``B_i`` by at most ``|t v + t^2 a / 2| + |t w + t^2 alpha / 2| |B_i|`` (a chord is no longer than its arc), at
    most ``tau |v| + tau^2 |a| / 2 + (tau |w| + tau^2 |alpha| / 2) |B_i|``, and a leg's length changes by at most as much as
    its anchor moves (the set reference's pose does not depend on the deck). Where it holds, :func:`admissible` at ``s = 0``
    skips the prediction with the same answer."""
    tau = g.look_ahead
    move = tau * _norm(d.v) + 0.5 * tau * tau * _norm(d.a)
    turn = tau * _norm(d.w) + 0.5 * tau * tau * _norm(d.alpha)
    length = _legs(params, d, d.r, np.eye(3))[0]
    reach = move + turn * np.sqrt(np.sum(params.base_anchors * params.base_anchors, axis=1)) + STEADY_SLACK
    return bool(np.all((length - reach >= g.length_min + g.margin) & (length + reach <= g.length_max - g.margin)))


def _norm(v: np.ndarray) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def governed_pose(params: StewartParameters, g: GovernorParameters, d: Deck, s: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The reference pose at the fractions ``s = (s_t, s_r)``: ``q = exp(s_r log q_B)``; at ``s_t = 0`` the set position ``r``,
    else the least-squares position (:data:`GAUSS_NEWTON_STEPS` Gauss-Newton steps from ``r``) whose leg lengths are nearest
    ``l_set + s_t (mid - l_set)``, ``l_set`` the legs at (r, q), ``mid`` the middle of the usable range: each leg's target
    moves straight from where the set reference puts it toward mid-range."""
    s_t, s_r = s
    q = np.array([1.0, 0.0, 0.0, 0.0]) if s_r == 0.0 else _exp(d.phi, s_r)
    if s_t == 0.0:
        return d.r, q
    R = kin.quat_to_rot(q)
    l_set, _, _, _ = _legs(params, d, d.r, R)
    target = l_set + s_t * (0.5 * (g.length_min + g.length_max) - l_set)
    p = d.r
    for _ in range(GAUSS_NEWTON_STEPS):
        length, n, _, _ = _legs(params, d, p, R)
        p = p - np.linalg.solve(n.T @ n, n.T @ (length - target))  # rows n_i^T: dl_i / dp
    return p, q


def _lengths_in_range(length: np.ndarray, g: GovernorParameters) -> bool:
    return bool(np.all((length >= g.length_min + g.margin) & (length <= g.length_max - g.margin)))


def admissible(params: StewartParameters, g: GovernorParameters, d: Deck, s: tuple[float, float]) -> bool:
    """Whether the pose at the fractions ``s`` keeps every leg in range less the margin, now and on the decks of
    :func:`horizon` (same fractions), cond_1(J_T) below ``cond_limit`` and, with a velocity limit, the legs' rates (a
    difference over :data:`RATE_STEP` of the extrapolated deck) below it. False where the pose is undefined."""
    try:
        p, q = governed_pose(params, g, d, s)
        length, n, a_T, _ = _legs(params, d, p, kin.quat_to_rot(q))
        if not _lengths_in_range(length, g):
            return False
        J = np.column_stack([n, kin.cross(a_T, n) / anchor_lever(params.top_anchors, params.base_anchors)])
        cond = float(np.linalg.norm(J, 1) * np.linalg.norm(np.linalg.inv(J), 1))
        if not (math.isfinite(cond) and cond <= g.cond_limit):
            return False
        if g.look_ahead > 0.0 and not (s == (0.0, 0.0) and steady(params, g, d)):
            for ahead in horizon(g, d, s):
                p, q = governed_pose(params, g, ahead, s)
                if not _lengths_in_range(_legs(params, ahead, p, kin.quat_to_rot(q))[0], g):
                    return False
        if g.velocity_limit > 0.0:
            soon = deck_ahead(d, RATE_STEP)
            p, q = governed_pose(params, g, soon, s)
            rate = (_legs(params, soon, p, kin.quat_to_rot(q))[0] - length) / RATE_STEP
            return bool(np.all(np.abs(rate) <= g.velocity_limit))
    except np.linalg.LinAlgError:
        return False
    return True


def _refine(ok: Callable[[float], bool], bad: float, good: float) -> float:
    """:data:`BISECTION_STEPS` halvings between a fraction where ``ok`` fails and one where it holds; the end where it holds."""
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (bad + good)
        if ok(mid):
            good = mid
        else:
            bad = mid
    return good


def _walk_down(ok: Callable[[float], bool], start: float) -> float:
    """From ``start`` (where ``ok`` holds) down in steps of 1 / :data:`SCAN_STEPS`: the lowest fraction reached without
    leaving the admissible set (admissibility need not be monotone along the path: the reference must not cross a gap)."""
    good = start
    while good > 0.0:
        x = max(good - 1.0 / SCAN_STEPS, 0.0)
        if not ok(x):
            return _refine(ok, x, good)
        good = x
    return 0.0


def _walk_up(ok: Callable[[float], bool], start: float) -> float | None:
    """From ``start`` (where ``ok`` fails) up in steps of 1 / :data:`SCAN_STEPS`: the first admissible fraction, or None."""
    bad = start
    while bad < 1.0:
        x = min(bad + 1.0 / SCAN_STEPS, 1.0)
        if ok(x):
            return _refine(ok, bad, x)
        bad = x
    return None


def search_target(
    params: StewartParameters, g: GovernorParameters, d: Deck, current: tuple[float, float] = (0.0, 0.0)
) -> tuple[float, float]:
    """The fractions the governor aims at from the ``current`` ones: the first-priority fraction alone (the second at 0)
    while that can keep the legs in range, then the second with the first at 1. Within a stage the target is the lowest
    fraction connected to the current one through admissible values, or, if the current one is not admissible, the first
    admissible one above it."""
    first = 1 if g.priority == 1 else 0

    def pair(first_value: float, second_value: float) -> tuple[float, float]:
        return (second_value, first_value) if first == 1 else (first_value, second_value)

    def alone(x: float) -> bool:
        return admissible(params, g, d, pair(x, 0.0))

    def with_first(y: float) -> bool:
        return admissible(params, g, d, pair(1.0, y))

    c_first, c_second = (current[1], current[0]) if first == 1 else current
    if c_second == 0.0:
        if alone(c_first):
            return pair(_walk_down(alone, c_first), 0.0)
        x = _walk_up(alone, c_first)
        if x is not None:
            return pair(x, 0.0)
        y = _walk_up(with_first, 0.0)
        return pair(1.0, 1.0 if y is None else y)
    if with_first(c_second):
        y = _walk_down(with_first, c_second)
        return pair(1.0, y) if y > 0.0 else pair(_walk_down(alone, 1.0), 0.0)
    y = _walk_up(with_first, c_second)
    return pair(1.0, 1.0 if y is None else y)


def limit_step(s: float, rate: float, target: float, g: GovernorParameters, T: float) -> tuple[float, float]:
    """One sample of the second-order limiter: the rate toward ``target`` that can still stop there under the acceleration
    limit in whole samples (and reaches it in one step at most), itself limited to ``g.rate`` toward a higher target and to
    ``g.release_rate`` toward a lower one, changed by at most ``g.acceleration T``;
    the fraction stays in [0, 1] and lands on the target exactly once within one step's change of it (a change the rate
    limit allows too)."""
    d = target - s
    a_T = g.acceleration * T
    limit = g.rate if d > 0.0 else g.release_rate
    if abs(d) <= min(a_T, limit) * T and abs(d / T - rate) <= a_T:
        return target, d / T  # the landing step's own rate: the next sample's stop is within the acceleration limit too
    # braking by a T per step from n a T covers a T^2 n (n + 1) / 2: the largest n that stops within |d|
    stopping = a_T * (math.sqrt(0.25 + 2.0 * abs(d) / (a_T * T)) - 0.5)
    wanted = math.copysign(min(limit, stopping, abs(d) / T), d)
    new_rate = rate + min(max(wanted - rate, -a_T), a_T)
    new_s = min(max(s + new_rate * T, 0.0), 1.0)
    return new_s, (new_s - s) / T


@dataclass(frozen=True)
class GovernorResult:
    """One sample: the fractions used and their rates, the target, the reference pose used and its twist (ref_v world,
    ref_w in the reference's frame; zero while the set reference is used)."""

    s: tuple[float, float]
    rate: tuple[float, float]
    target: tuple[float, float]
    ref_p: np.ndarray
    ref_q: np.ndarray
    ref_v: np.ndarray
    ref_w: np.ndarray


def govern(
    params: StewartParameters,
    g: GovernorParameters,
    T: float,
    d: Deck,
    s: tuple[float, float],
    rate: tuple[float, float],
) -> GovernorResult:
    """One sample of the governor from its state (``s``, ``rate``); off, it passes the set reference through."""
    if not g.enabled:
        return GovernorResult((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), d.r, np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    target = search_target(params, g, d, s)
    st, rt = limit_step(s[0], rate[0], target[0], g, T)
    sr, rr = limit_step(s[1], rate[1], target[1], g, T)
    try:
        p, q = governed_pose(params, g, d, (st, sr))
        v, w = reference_twist(params, g, d, (st, sr), (rt, rr), p, q)
    except np.linalg.LinAlgError:  # the legs' directions do not span space: keep the set position
        p, q = d.r, governed_pose(params, g, d, (0.0, sr))[1]
        v, w = np.zeros(3), np.zeros(3)
    return GovernorResult((st, sr), (rt, rr), target, p, q, v, w)


def reference_twist(
    params: StewartParameters,
    g: GovernorParameters,
    d: Deck,
    s: tuple[float, float],
    rate: tuple[float, float],
    p: np.ndarray,
    q: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The governed reference's velocity (world) and angular velocity (its own frame): a difference over :data:`RATE_STEP`
    of the pose on the deck extrapolated at its twist with the fractions moving at their rates; zero at s = 0."""
    if s == (0.0, 0.0) and rate == (0.0, 0.0):
        return np.zeros(3), np.zeros(3)
    h = RATE_STEP
    later = tuple(min(max(x + h * r, 0.0), 1.0) for x, r in zip(s, rate, strict=True))
    p2, q2 = governed_pose(params, g, deck_ahead(d, h), later)  # type: ignore[arg-type]
    dq = kin.quat_multiply(q * np.array([1.0, -1.0, -1.0, -1.0]), q2)
    return (p2 - p) / h, 2.0 * dq[1:] / h


def workspace_used(length: np.ndarray, g: GovernorParameters) -> float:
    """max_i |l_i - mid_i| / half_i over the usable range [length_min, length_max]: 1 at an end stop."""
    mid, half = 0.5 * (g.length_min + g.length_max), 0.5 * (g.length_max - g.length_min)
    return float(np.max(np.abs(length - mid) / half))
