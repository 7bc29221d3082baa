"""Checks of eq. (22)'s rotation gains on the sampled loop with the held load.

Eq. (22) linearised (``eps ~ theta / 2``) gives
``I theta'' = kappa (theta - theta_k) - (k1/2) theta_k - k2 theta'_k (- d theta')`` sampled at T
with ZOH (:func:`sampled_rotation_matrix`), over I from each axis' I_m to
``fmu.design.effective_inertia.inertia_range``'s upper end and the supported mass from m to
m + design_payload.

Why the paper configuration's gains are k1 = 1.1 N m, k2 = 0.0335 N m s: the leg forces holding the weight,
held over T while the top turns, act as a negative stiffness kappa (:mod:`fmu.design.geometric_stiffness`)
that leaves k2 a narrow window on the bare top; :func:`rotation_check` states the requirements.
The study, the candidate table (``python -m fmu.synthesize --rotation-table``) and the measured
attenuations are in fmu/DESIGN_NOTES.md, "Rotation gains".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fmu.design.effective_inertia import inertia_range, leg_damping_matrix, legs_effective_inertia
from fmu.design.rotation import zoh
from fmu.design.verification import decay_and_damping, largest_stable, spectral_radius
from model import kinematics as kin
from model.parameters import PaperRotation, StewartParameters

__all__ = [
    "ROTATION_DAMPING_RATIO",
    "ROTATION_RADIUS_MAX",
    "RotationCheck",
    "base_rotation_coupling",
    "rotation_attenuation",
    "rotation_check",
    "rotation_table",
    "sampled_rotation_matrix",
]

ROTATION_RADIUS_MAX = 0.97  # largest spectral radius of the rigid plant's loop (bare top, no damping, held load, any mass)
ROTATION_DAMPING_RATIO = 0.1  # smallest damping ratio at the heavy end (held load, leg damping)


def sampled_rotation_matrix(inertia: float, k1: float, k2: float, T: float, damping: float = 0.0, kappa: float = 0.0) -> np.ndarray:
    """2 x 2 transition over T of one rotation axis with the leg forces held (eq. 22 linearised).

    ``I theta'' = kappa (theta - theta_k) - (k1/2) theta_k - k2 theta'_k - d theta'``: the torque
    commanded at the sample plus the held-load term, ``kappa`` [N m/rad] the geometric stiffness of
    the loaded legs (:mod:`fmu.design.geometric_stiffness`). Exact ZOH with kappa inside the continuous
    part, ``A = [[0, 1], [kappa/I, -d/I]]``, and the held input ``u_k = -(kappa + k1/2) theta_k - k2 theta'_k``.
    """
    A = np.array([[0.0, 1.0], [kappa / inertia, -damping / inertia]])
    B = np.array([[0.0], [1.0 / inertia]])
    Phi, Gam = zoh(A, B, T)
    return Phi - Gam @ np.array([[kappa + 0.5 * k1, k2]])


def base_rotation_coupling(params: StewartParameters, pose: tuple | None = None) -> np.ndarray:
    """[N m s] per axis (x, y, z), the torque on the top per unit base angular rate through the legs' damping.

    With the top held (translation and rotation), a base turning at ``w_B`` about its centre
    stretches the legs at ``J_B [0; w_B]`` (:func:`model.kinematics.jacobian`), and the
    damping force ``-c l_dot`` acts on the top as ``-c J_T^T J_B [0; w_B]``: the diagonal of
    that rotational block, sign chosen so a positive value drags the top along with the base.
    """
    identity = [1.0, 0.0, 0.0, 0.0]
    p_T, q_T, p_B, q_B = (np.asarray(params.home_position, dtype=float), identity, np.zeros(3), identity) if pose is None else pose
    J = kin.jacobian(params, p_T, q_T, p_B, q_B)
    return -params.legs.damping * np.diag(J[:, 3:6].T @ J[:, 9:12])


def rotation_attenuation(inertia: float, k1: float, k2: float, damping: float, coupling: float, w: float) -> float:
    """``|theta_B / theta_T|`` at ``w`` [rad/s] of the one-axis rotation loop dragged by the base.

    ``I theta'' = -(k1/2) theta - (k2 + d) theta' + c_TB omega_B`` (eq. 22 linearised,
    ``eps ~ theta / 2``; continuous: the hold's delay is ~wT/2 rad of phase, negligible at
    sigma_p), so ``theta_B / theta_T = (I s^2 + (k2 + d) s + k1/2) / (c_TB s)`` at ``s = j w``.
    Units: kg m^2, N m, N m s, N m s, N m s, rad/s.
    """
    s = 1j * w
    return float(abs(inertia * s * s + (k2 + damping) * s + 0.5 * k1) / abs(coupling * s))


@dataclass
class RotationCheck:
    """Figures of the sampled rotation loop with the held load; ``problems`` empty when it passes.

    "Rigid" is the plant of eq. (3): bare top (I_m per axis), no leg damping, carrying any mass in
    ``[m, m + design_payload]``. "Range" is every inertia from I_m to :func:`inertia_range`'s end.
    """

    inertias: tuple[float, float]
    masses: tuple[float, float]  # [kg] supported mass range (the held load scales with it)
    k1: float
    k2: float
    held_load_per_weight: tuple[float, ...]  # [m] kappa / (m g) per axis, :mod:`fmu.design.geometric_stiffness`
    held_load_stiffness: tuple[float, ...]  # [N m/rad] kappa per axis at the heaviest mass
    radius_rigid: float  # worst over axes and masses, bare top, no damping, held load: <= ROTATION_RADIUS_MAX
    radius_rigid_no_load: float  # the same loop without the held-load term (the model before it was found)
    radius_max_damped: float  # range, held load, each axis' leg damping
    radius_max: float  # range, held load, no damping (the heavy undamped mechanism: not designed for, reported)
    radius_at_min: float  # smallest inertia, no load, no damping
    damping_ratio_heavy: float  # at the heavy end, held load, each axis' leg damping: >= ROTATION_DAMPING_RATIO
    damping_ratio_heavy_undamped: float  # the same without leg damping (negative: unstable)
    slowest_decay: float  # [1/s] range, held load, leg damping
    gain_margin_rigid: float  # factor on (k1, k2) until the rigid loaded loop goes unstable
    static_stiffness: float  # [N m/rad] k1/2
    mechanism_inertia: tuple[float, ...]  # [kg m^2] I_m (+ payload) + legs per axis, no margin
    base_coupling: tuple[float, ...]  # [N m s] base rate -> top torque, :func:`base_rotation_coupling`
    attenuation_at_sigma_p: tuple[float, ...]  # |theta_B / theta_T| per axis, :func:`rotation_attenuation`
    problems: list[str] = field(default_factory=list)


def _worst(radius: Callable[[int, float], float], axes: range, values: np.ndarray) -> tuple[float, int, float]:
    """max over axes j and values v of radius(j, v), with the (j, v) where it is reached."""
    best = (-math.inf, 0, math.nan)
    for j in axes:
        for v in values:
            r = radius(j, v)
            if r > best[0]:
                best = (r, j, float(v))
    return best


def rotation_check(params: StewartParameters, inertias: tuple[float, float] | None = None, n: int = 30, n_masses: int = 6) -> RotationCheck:
    """Sampled rotation loop with the held load (eq. 22 linearised, ZOH at T) over inertias and supported masses.

    Problems: the rigid plant's loop (bare top, no leg damping, any mass up to m + design_payload)
    with a spectral radius above :data:`ROTATION_RADIUS_MAX`; instability anywhere in the inertia
    range with the legs' damping; a damping ratio below :data:`ROTATION_DAMPING_RATIO` at the heavy
    end (held load, leg damping). The kappa of each axis is ``c_j m g``
    (:func:`fmu.design.geometric_stiffness.holding_stiffness_per_weight`), worst over ``m``.
    """
    from fmu.design.geometric_stiffness import holding_stiffness_per_weight
    from model.payload import top_with_payload

    c = params.controller
    paper = c.configurations["paper"].rotation
    if not isinstance(paper, PaperRotation):
        raise ValueError(f"the paper configuration's rotation must be eq. (22)'s fixed gains, got {paper!r}")
    T, k1, k2 = c.sample_period, paper.k1, paper.k2
    I_lo, I_hi = inertias if inertias is not None else inertia_range(params)
    I_axis = np.maximum(np.asarray(params.top.inertia, dtype=float), I_lo)
    m_lo, m_hi = params.top.mass, params.top.mass + max(c.design_payload, params.payload.mass)
    per_weight = holding_stiffness_per_weight(params)
    masses = np.linspace(m_lo, m_hi, n_masses)
    d_axes = np.diag(leg_damping_matrix(params))[3:]
    axes = range(3)

    def kappa(j: int, m: float) -> float:
        return float(per_weight[j] * m * params.gravity)

    def rigid(j: int, m: float, g: float = 1.0) -> np.ndarray:
        return sampled_rotation_matrix(I_axis[j], g * k1, g * k2, T, 0.0, kappa(j, m))

    def over_range(j: int, damping: float) -> list[np.ndarray]:
        return [
            sampled_rotation_matrix(inertia, k1, k2, T, damping, kappa(j, m))
            for inertia in np.geomspace(I_axis[j], I_hi, n)
            for m in masses
        ]

    r_rigid, j_r, m_r = _worst(lambda j, m: spectral_radius(rigid(j, m)), axes, masses)
    r_no_load = max(spectral_radius(sampled_rotation_matrix(I_axis[j], k1, k2, T)) for j in axes)
    mats_d = [M for j in axes for M in over_range(j, d_axes[j])]
    mats = [M for j in axes for M in over_range(j, 0.0)]
    heavy_d = [sampled_rotation_matrix(I_hi, k1, k2, T, d_axes[j], kappa(j, m)) for j in axes for m in masses]
    heavy = [sampled_rotation_matrix(I_hi, k1, k2, T, 0.0, kappa(j, m)) for j in axes for m in masses]
    radii_d = [spectral_radius(M) for M in mats_d]
    zeta_heavy = min(decay_and_damping(M, T)[1] for M in heavy_d)
    problems = []
    if r_rigid > ROTATION_RADIUS_MAX:
        problems.append(
            f"rigid plant's rotation loop (axis {'xyz'[j_r]}, I = {I_axis[j_r]:.4g} kg m^2, {m_r:.3g} kg held) has "
            f"spectral radius {r_rigid:.4f} > {ROTATION_RADIUS_MAX}"
        )
    if max(radii_d) >= 1.0:
        problems.append(f"sampled rotation loop with the held load and leg damping unstable (spectral radius {max(radii_d):.6f})")
    if zeta_heavy < ROTATION_DAMPING_RATIO:
        problems.append(
            f"damping ratio {zeta_heavy:.3f} at I = {I_hi:.4g} kg m^2 (held load, leg damping) is below {ROTATION_DAMPING_RATIO}"
        )
    margin = largest_stable(lambda g: max(spectral_radius(rigid(j, m, g)) for j in axes for m in masses), 1.0, 1e3)

    loaded = params.with_updates({"payload": {"ramp_time": 0.0}})
    I_mech = np.diag(top_with_payload(loaded, 0.0).inertia) + legs_effective_inertia(params).inertia
    coupling = base_rotation_coupling(params)
    att = [rotation_attenuation(I_mech[j], k1, k2, d_axes[j], coupling[j], params.sigma_p) for j in axes]
    return RotationCheck(
        inertias=(I_lo, I_hi),
        masses=(m_lo, m_hi),
        k1=k1,
        k2=k2,
        held_load_per_weight=tuple(float(x) for x in per_weight),
        held_load_stiffness=tuple(kappa(j, m_hi) for j in axes),
        radius_rigid=r_rigid,
        radius_rigid_no_load=float(r_no_load),
        radius_max_damped=float(max(radii_d)),
        radius_max=float(max(spectral_radius(M) for M in mats)),
        radius_at_min=spectral_radius(sampled_rotation_matrix(I_lo, k1, k2, T)),
        damping_ratio_heavy=float(zeta_heavy),
        damping_ratio_heavy_undamped=float(min(decay_and_damping(M, T)[1] for M in heavy)),
        slowest_decay=float(min(decay_and_damping(M, T)[0] for M in mats_d)),
        gain_margin_rigid=margin,
        static_stiffness=0.5 * k1,
        mechanism_inertia=tuple(float(x) for x in I_mech),
        base_coupling=tuple(float(x) for x in coupling),
        attenuation_at_sigma_p=tuple(att),
        problems=problems,
    )


def rotation_table(params: StewartParameters, candidates: list[tuple[float, float]]) -> list[RotationCheck]:
    """:func:`rotation_check` for each candidate ``(k1, k2)`` [N m, N m s] on otherwise ``params``."""

    def paper_gains(k1: float, k2: float) -> StewartParameters:
        return params.with_updates({"controller": {"configurations": {"paper": {"rotation": {"k1": k1, "k2": k2}}}}})

    return [rotation_check(paper_gains(k1, k2)) for k1, k2 in candidates]
