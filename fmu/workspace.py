"""Workspace management: the reference governor that keeps every leg off its end stops (fmu/CONTROLLER.md, step 0).

The Python twin of ``fmu/c/workspace.c``; the two agree to round-off (tests/test_fmu_agreement.py, tests/test_workspace.py).

At each sample the governor looks at the deck (its measured pose and twist) and the set reference (``ref.p``, attitude
level). A pose of the top is *admissible* when every leg length, now and predicted ``look_ahead`` seconds on from the deck's
twist, stays inside its usable range less the margin, the leg rates stay below the velocity limit (if any) and cond_1(J_T)
stays below ``cond_limit``. Between the set reference and riding with the deck the governor moves two fractions
``s = (s_t, s_r)``:

    q(s_r) = exp(s_r log q_B),        p(s_t, s_r) = r + s_t (p*(q) - r)

where ``p*(q)`` is the position that keeps the legs nearest the middle of their range (least squares) with the top at
attitude ``q``; at ``s = (1, 1)`` the top rides with the deck (for ``r`` at home, exactly: every leg at its home length).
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
from dataclasses import dataclass

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = [
    "BISECTION_STEPS",
    "GAUSS_NEWTON_STEPS",
    "PRIORITIES",
    "SCAN_STEPS",
    "GovernorParameters",
    "GovernorResult",
    "admissible",
    "best_position",
    "candidate",
    "governed_pose",
    "govern",
    "limit_step",
    "search_target",
    "start_values",
]

PRIORITIES: tuple[str, ...] = ("translation", "rotation")
"""``WorkspaceManagement.priority`` by its FMU code ``ws.priority`` = 0, 1: what rides with the deck first."""

SCAN_STEPS = 32
"""Equal steps of the fraction's scan in the target search (admissible sets narrower than 1/32 may be passed over)."""

BISECTION_STEPS = 14
"""Halvings of the scan step in the target search (resolution 2^-19)."""

GAUSS_NEWTON_STEPS = 4
"""Steps of the least-squares search of the position that keeps the legs nearest mid-range (:func:`best_position`)."""


@dataclass(frozen=True)
class GovernorParameters:
    """The FMU's ``ws.*`` parameters: on/off, priority code, usable leg range [m], margin [m], look-ahead [s],
    the fractions' rate [1/s] and acceleration [1/s^2] limits, the condition limit and the leg velocity limit [m/s] (0 = none)."""

    enabled: bool
    priority: int
    length_min: np.ndarray
    length_max: np.ndarray
    margin: float
    look_ahead: float
    rate: float
    acceleration: float
    cond_limit: float
    velocity_limit: float

    @classmethod
    def from_fmu(cls, values: dict[str, float | bool | int]) -> GovernorParameters:
        """From FMU names (:func:`start_values`' keys)."""
        return cls(
            enabled=bool(values["ws.enabled"]),
            priority=int(values["ws.priority"]),
            length_min=np.array([float(values[f"ws.length_min[{i + 1}]"]) for i in range(6)]),
            length_max=np.array([float(values[f"ws.length_max[{i + 1}]"]) for i in range(6)]),
            margin=float(values["ws.margin"]),
            look_ahead=float(values["ws.look_ahead"]),
            rate=float(values["ws.rate"]),
            acceleration=float(values["ws.acceleration"]),
            cond_limit=float(values["ws.cond_limit"]),
            velocity_limit=float(values["ws.velocity_limit"]),
        )


def start_values(params: StewartParameters, configuration: str | None = None) -> dict[str, float | bool | int]:
    """The governor's FMU parameters for ``configuration`` (default ``params.controller.configuration``): the usable range is
    the home leg length +- ``legs.stroke``, the velocity limit ``legs.velocity_limit`` (0 when there is none)."""
    name = params.controller.configuration if configuration is None else configuration
    ws = params.controller.configurations[name].workspace
    l0, stroke = params.home_leg_lengths, params.legs.stroke
    values: dict[str, float | bool | int] = {"ws.enabled": ws.enabled, "ws.priority": PRIORITIES.index(ws.priority)}
    values.update({f"ws.length_min[{i + 1}]": float(l0[i] - stroke) for i in range(6)})
    values.update({f"ws.length_max[{i + 1}]": float(l0[i] + stroke) for i in range(6)})
    values.update(
        {
            "ws.margin": ws.margin,
            "ws.look_ahead": ws.look_ahead,
            "ws.rate": ws.rate,
            "ws.acceleration": ws.acceleration,
            "ws.cond_limit": ws.cond_limit,
            "ws.velocity_limit": 0.0 if params.legs.velocity_limit is None else params.legs.velocity_limit,
        }
    )
    return values


@dataclass(frozen=True)
class Deck:
    """The measured deck at a sample: pose (p_B, R_B), twist (v_B, w_B world), rotation vector of q_B, the set reference r."""

    p: np.ndarray
    R: np.ndarray
    q: np.ndarray
    v: np.ndarray
    w: np.ndarray
    phi: np.ndarray
    r: np.ndarray


def deck(base_p: np.ndarray, base_q: np.ndarray, base_v: np.ndarray, base_omega: np.ndarray, ref_p: np.ndarray) -> Deck:
    """The deck from the validated inputs (``base_q`` unit, ``base_omega`` in the base frame)."""
    R = kin.quat_to_rot(base_q)
    return Deck(base_p, R, base_q, base_v, R @ base_omega, rotation_vector(base_q), ref_p)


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


def best_position(params: StewartParameters, g: GovernorParameters, d: Deck, q: np.ndarray, w_top: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The position (and its rate) that keeps the legs nearest the middle of their range, in the least-squares sense, with the
    top at attitude ``q`` turning at ``w_top``: :data:`GAUSS_NEWTON_STEPS` steps ``p -= (N^T N)^-1 N^T (l - mid)`` (rows n_i^T)
    from the ride position ``p_B + R_B r`` (which it keeps when ``q = q_B`` and r is at home), then the velocity that cancels
    the legs' rates in the same sense."""
    R = kin.quat_to_rot(q)
    mid = 0.5 * (g.length_min + g.length_max)
    p = d.p + d.R @ d.r
    for _ in range(GAUSS_NEWTON_STEPS):
        length, n, _, _ = _legs(params, d, p, R)
        p = p - np.linalg.solve(n.T @ n, n.T @ (length - mid))
    _, n, a_T, a_B = _legs(params, d, p, R)
    b = np.sum(n * (d.v + kin.cross(d.w, a_B) - kin.cross(w_top, a_T)), axis=1)
    return p, np.linalg.solve(n.T @ n, n.T @ b)


def candidate(
    params: StewartParameters, g: GovernorParameters, d: Deck, s: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The reference pose at the fractions ``s = (s_t, s_r)`` and the twist it moves with while s is held:
    ``q = exp(s_r log q_B)``, ``p = r + s_t (p*(q) - r)`` with p* of :func:`best_position`; exactly the set reference at 0."""
    s_t, s_r = s
    q = np.array([1.0, 0.0, 0.0, 0.0]) if s_r == 0.0 else _exp(d.phi, s_r)
    w_top = s_r * d.w
    if s_t == 0.0:
        return d.r, q, np.zeros(3), w_top
    p_best, v_best = best_position(params, g, d, q, w_top)  # LinAlgError if the legs' directions do not span space
    return d.r + s_t * (p_best - d.r), q, s_t * v_best, w_top


def governed_pose(params: StewartParameters, g: GovernorParameters, d: Deck, s: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The reference pose (position, quaternion) at the fractions ``s``; the set position if p* is undefined."""
    try:
        p, q, _, _ = candidate(params, g, d, s)
    except np.linalg.LinAlgError:
        return d.r, _exp(d.phi, s[1]) if s[1] != 0.0 else np.array([1.0, 0.0, 0.0, 0.0])
    return p, q


def admissible(params: StewartParameters, g: GovernorParameters, d: Deck, s: tuple[float, float]) -> bool:
    """Whether the pose at the fractions ``s`` keeps every leg in range (now and ``look_ahead`` on), below the velocity limit
    and cond_1(J_T) below ``cond_limit``, the top moving with the candidate's twist."""
    try:
        p, q, v_top, w_top = candidate(params, g, d, s)
    except np.linalg.LinAlgError:
        return False
    length, n, a_T, a_B = _legs(params, d, p, kin.quat_to_rot(q))
    rate = n @ (v_top - d.v) + np.sum(n * (kin.cross(w_top, a_T) - kin.cross(d.w, a_B)), axis=1)
    lo, hi = g.length_min + g.margin, g.length_max - g.margin
    ahead = length + g.look_ahead * rate
    if not np.all((length >= lo) & (length <= hi) & (ahead >= lo) & (ahead <= hi)):
        return False
    if g.velocity_limit > 0.0 and np.any(np.abs(rate) > g.velocity_limit):
        return False
    J = np.column_stack([n, kin.cross(a_T, n)])
    try:
        cond = float(np.linalg.norm(J, 1) * np.linalg.norm(np.linalg.inv(J), 1))
    except np.linalg.LinAlgError:
        return False
    return math.isfinite(cond) and cond <= g.cond_limit


def _first_admissible(ok: Callable[[float], bool]) -> float:
    """The smallest fraction in (0, 1] at which ``ok`` holds, given that it fails at 0: the first of :data:`SCAN_STEPS` equal
    steps where it holds (admissibility need not be monotone along the path), refined by :data:`BISECTION_STEPS` halvings
    against the step before it; 1 if it holds nowhere."""
    lo = 0.0
    for k in range(1, SCAN_STEPS + 1):
        hi = k / SCAN_STEPS
        if ok(hi):
            break
        lo = hi
    else:
        return 1.0
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


def search_target(params: StewartParameters, g: GovernorParameters, d: Deck) -> tuple[float, float]:
    """The fractions the governor aims at: (0, 0) when the set reference is admissible, else the first-priority fraction
    alone, else that one at 1 and the other's smallest admissible value (:func:`_first_admissible` on each)."""
    if admissible(params, g, d, (0.0, 0.0)):
        return 0.0, 0.0
    first = 1 if g.priority == 1 else 0

    def pair(first_value: float, second_value: float) -> tuple[float, float]:
        return (second_value, first_value) if first == 1 else (first_value, second_value)

    if admissible(params, g, d, pair(1.0, 0.0)):
        return pair(_first_admissible(lambda x: admissible(params, g, d, pair(x, 0.0))), 0.0)
    return pair(1.0, _first_admissible(lambda x: admissible(params, g, d, pair(1.0, x))))


def limit_step(s: float, rate: float, target: float, g: GovernorParameters, T: float) -> tuple[float, float]:
    """One sample of the second-order limiter: the rate toward ``target`` that can still stop there under the acceleration
    limit in whole samples (and reaches it in one step at most), itself limited to ``g.rate``, changed by at most ``g.acceleration T``;
    the fraction stays in [0, 1] and lands on the target exactly once within one step's change of it."""
    d = target - s
    a_T = g.acceleration * T
    if abs(d) <= a_T * T and abs(rate) <= a_T:
        return target, 0.0
    # braking by a T per step from n a T covers a T^2 n (n + 1) / 2: the largest n that stops within |d|
    stopping = a_T * (math.sqrt(0.25 + 2.0 * abs(d) / (a_T * T)) - 0.5)
    wanted = math.copysign(min(g.rate, stopping, abs(d) / T), d)
    new_rate = rate + min(max(wanted - rate, -a_T), a_T)
    new_s = min(max(s + new_rate * T, 0.0), 1.0)
    return new_s, (new_s - s) / T


@dataclass(frozen=True)
class GovernorResult:
    """One sample: the fractions used and their rates, the target, and the reference pose used."""

    s: tuple[float, float]
    rate: tuple[float, float]
    target: tuple[float, float]
    ref_p: np.ndarray
    ref_q: np.ndarray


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
        return GovernorResult((0.0, 0.0), (0.0, 0.0), (0.0, 0.0), d.r, np.array([1.0, 0.0, 0.0, 0.0]))
    target = search_target(params, g, d)
    st, rt = limit_step(s[0], rate[0], target[0], g, T)
    sr, rr = limit_step(s[1], rate[1], target[1], g, T)
    p, q = governed_pose(params, g, d, (st, sr))
    return GovernorResult((st, sr), (rt, rr), target, p, q)


def workspace_used(length: np.ndarray, g: GovernorParameters) -> float:
    """max_i |l_i - mid_i| / half_i over the usable range [length_min, length_max]: 1 at an end stop."""
    mid, half = 0.5 * (g.length_min + g.length_max), 0.5 * (g.length_max - g.length_min)
    return float(np.max(np.abs(length - mid) / half))
