"""Checks of a controller design that do not trust the LMI solver.

* Closed-loop eigenvalues of ``A_a + B_u K`` (eq. 18) inside the D-region, at every mass.
* The H-infinity norm F_ext -> z1 computed two other ways: a frequency sweep with local
  refinement, and bisection on the Hamiltonian's imaginary-axis eigenvalues; it must not
  exceed the solver's mu.
* The LMIs of eq. (20) evaluated with numpy at the solver's (Q, Y): all negative definite.
* The *sampled* loop: the controller at T exactly as fmu/CONTROLLER.md (resonant and integral
  states advanced over T with the error held), the plant a zero-order-hold double integrator
  ``1/(m s^2)`` per axis (optionally with the legs' viscous damping), discretised here with
  ``expm`` (not with the closed-form cos/sin of the reference controller). Stable means
  spectral radius < 1 for every mass in ``fmu.design.effective_inertia.mass_range``; the margin is
  the largest stable mass found by bisection.
* The same for rotation, with the held load: eq. (22) linearised (``eps ~ theta / 2``) gives
  ``I theta'' = kappa (theta - theta_k) - (k1/2) theta_k - k2 theta'_k (- d theta')`` sampled at T
  with ZOH (:func:`sampled_rotation_matrix`), over I from each axis' I_m to
  ``fmu.design.effective_inertia.inertia_range``'s upper end and the supported mass from m to
  m + design_payload.

Why the rotation gains are k1 = 1.1 N m, k2 = 0.0335 N m s: the leg forces holding the weight,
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
from scipy.linalg import block_diag, expm
from scipy.optimize import minimize_scalar

from fmu.design.effective_inertia import inertia_range, leg_damping_matrix, legs_effective_inertia, mass_range
from fmu.design.synthesis import EPS, DRegion, SynthesisResult, augmented_system
from model import kinematics as kin
from model.parameters import PaperRotation, StewartParameters

__all__ = [
    "ROTATION_DAMPING_RATIO",
    "ROTATION_RADIUS_MAX",
    "RotationCheck",
    "TranslationCheck",
    "base_rotation_coupling",
    "closed_loop",
    "hinf_norm_hamiltonian",
    "hinf_norm_sweep",
    "largest_stable",
    "lmi_max_eigenvalues",
    "rotation_attenuation",
    "rotation_check",
    "rotation_table",
    "sampled_rotation_matrix",
    "sampled_translation_matrix",
    "spectral_radius",
    "translation_check",
]

ROTATION_RADIUS_MAX = 0.97  # largest spectral radius of the rigid plant's loop (bare top, no damping, held load, any mass)
ROTATION_DAMPING_RATIO = 0.1  # smallest damping ratio at the heavy end (held load, leg damping)


# ---- continuous loop ---------------------------------------------------------------------
def closed_loop(K: np.ndarray, mass: float, sigma_r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_a + B_u K, B_phi, C_a) of eq. (17)-(18) at ``mass`` [kg]."""
    A, B_u, B_phi, C = augmented_system(mass, sigma_r)
    return A + B_u @ np.asarray(K, dtype=float), B_phi, C


def _gain(A: np.ndarray, B: np.ndarray, C: np.ndarray, w: float) -> float:
    n = A.shape[0]
    return float(np.linalg.norm(C @ np.linalg.solve(1j * w * np.eye(n) - A, B), 2))


def hinf_norm_sweep(A: np.ndarray, B: np.ndarray, C: np.ndarray, w_min: float = 1e-3, w_max: float = 1e4, n: int = 400) -> float:
    """sup_w sigma_max(C (jw - A)^-1 B) by a log sweep (plus w = 0) refined around the peak."""
    ws = np.concatenate([[0.0], np.geomspace(w_min, w_max, n)])
    g = np.array([_gain(A, B, C, w) for w in ws])
    k = int(np.argmax(g))
    lo, hi = ws[max(k - 1, 0)], ws[min(k + 1, n)]
    if hi <= lo:
        return float(g[k])
    res = minimize_scalar(lambda w: -_gain(A, B, C, w), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10 * max(hi, 1.0)})
    return max(float(g[k]), -float(res.fun))


def hinf_norm_hamiltonian(A: np.ndarray, B: np.ndarray, C: np.ndarray, rtol: float = 1e-6) -> float:
    """H-inf norm by bisection: gamma > ||G||_inf iff [[A, B B^T/gamma^2], [-C^T C, -A^T]] has no imaginary eigenvalue."""
    if np.max(np.linalg.eigvals(A).real) >= 0:
        return math.inf

    def has_imaginary(gamma: float) -> bool:
        H = np.block([[A, B @ B.T / gamma**2], [-C.T @ C, -A.T]])
        ev = np.linalg.eigvals(H)
        return bool(np.any(np.abs(ev.real) < 1e-8 * max(1.0, np.max(np.abs(ev)))))

    lo = _gain(A, B, C, 0.0)
    hi = max(2.0 * lo, 1e-12)
    while has_imaginary(hi):
        lo, hi = hi, 2.0 * hi
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if has_imaginary(mid):
            lo = mid
        else:
            hi = mid
    return hi


def lmi_max_eigenvalues(result: SynthesisResult) -> dict[str, float]:
    """Largest eigenvalue of each LMI of eq. (20) at the solver's (Q, Y = K Q), 21-state form, every vertex mass.

    Built with numpy from :func:`fmu.design.synthesis.augmented_system` and the per-axis Q placed
    block-diagonally when the design was per axis: negative values show the per-axis solution
    also solves the paper's full LMIs with the same mu.
    """
    Q = result.Q
    if Q.shape == (7, 7):
        from fmu.design.synthesis import axis_indices

        Qf = np.zeros((21, 21))
        for j in range(3):
            idx = axis_indices(j)
            Qf[np.ix_(idx, idx)] = Q
        Q = Qf
    Y = result.K @ Q
    reg, out = result.region, {}
    out["Q > 0"] = float(-np.linalg.eigvalsh(Q).min())
    for m in result.masses:
        A, B_u, B_phi, C = augmented_system(m, result.sigma_r)
        G = A @ Q + B_u @ Y
        He = G + G.T
        tag = f" at m = {m:.4g}"
        if reg.alpha is not None:
            out["half-plane" + tag] = float(np.linalg.eigvalsh(He + 2 * reg.alpha * Q).max())
        if reg.rho is not None:
            out["disk" + tag] = float(np.linalg.eigvalsh(np.block([[-reg.rho * Q, G], [G.T, -reg.rho * Q]])).max())
        if reg.theta is not None:
            s, c = math.sin(reg.theta), math.cos(reg.theta)
            out["sector" + tag] = float(np.linalg.eigvalsh(np.block([[s * He, c * (G - G.T)], [c * (G.T - G), s * He]])).max())
        w, z = B_phi.shape[1], C.shape[0]
        M = np.block(
            [[He, B_phi, Q @ C.T], [B_phi.T, -(result.mu**2) * np.eye(w), np.zeros((w, z))], [C @ Q, np.zeros((z, w)), -np.eye(z)]]
        )
        out["bounded-real" + tag] = float(np.linalg.eigvalsh(M).max())
    return out


# ---- sampled loops -----------------------------------------------------------------------
def _zoh(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation with the input held over T: (expm(A T), int_0^T expm(A s) ds B)."""
    n, m = B.shape
    E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * T)
    return E[:n, :n], E[:n, n:]


def sampled_translation_matrix(K: np.ndarray, mass: float, params: StewartParameters, damping: np.ndarray | None = None) -> np.ndarray:
    """21 x 21 transition of the sampled translation loop over one T (state order of eq. 16).

    Plant: ``m v' = u - D v`` per axis with u held over T (``damping`` D: 3-vector [N s/m],
    default none); controller states advanced over T with the error ``e_k = -p_k`` held
    (CONTROLLER.md); ``u_k = K x_a,k`` (gravity feed-forward and gravity cancel).
    """
    T = params.controller.sample_period
    D = np.zeros(3) if damping is None else np.asarray(damping, dtype=float)
    A_p = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 3)), -np.diag(D) / mass]])
    B_p = np.vstack([np.zeros((3, 3)), np.eye(3) / mass])
    Phi_p, Gam_p = _zoh(A_p, B_p, T)
    A_a, _, _, _ = augmented_system(mass, params.sigma_r)
    A_c = A_a[6:, 6:]
    B_c = -A_a[6:, :3]  # d(controller)/dt = A_c x_c + B_c e, e = -p
    Phi_c, Gam_c = _zoh(A_c, B_c, T)
    Phi = block_diag(Phi_p, Phi_c)
    Phi[6:, :3] = -Gam_c
    Gam = np.vstack([Gam_p, np.zeros((15, 3))])
    return Phi + Gam @ np.asarray(K, dtype=float)


def sampled_rotation_matrix(inertia: float, k1: float, k2: float, T: float, damping: float = 0.0, kappa: float = 0.0) -> np.ndarray:
    """2 x 2 transition over T of one rotation axis with the leg forces held (eq. 22 linearised).

    ``I theta'' = kappa (theta - theta_k) - (k1/2) theta_k - k2 theta'_k - d theta'``: the torque
    commanded at the sample plus the held-load term, ``kappa`` [N m/rad] the geometric stiffness of
    the loaded legs (:mod:`fmu.design.geometric_stiffness`). Exact ZOH with kappa inside the continuous
    part, ``A = [[0, 1], [kappa/I, -d/I]]``, and the held input ``u_k = -(kappa + k1/2) theta_k - k2 theta'_k``.
    """
    A = np.array([[0.0, 1.0], [kappa / inertia, -damping / inertia]])
    B = np.array([[0.0], [1.0 / inertia]])
    Phi, Gam = _zoh(A, B, T)
    return Phi - Gam @ np.array([[kappa + 0.5 * k1, k2]])


def spectral_radius(M: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def largest_stable(radius_of: Callable[[float], float], start: float, limit: float, rtol: float = 1e-4) -> float:
    """Largest x in [start, limit] with radius_of(x) < 1, assuming stability is lost once (bisection); limit if never lost."""
    if radius_of(start) >= 1.0:
        return math.nan
    if radius_of(limit) < 1.0:
        return limit
    lo, hi = start, limit
    while hi - lo > rtol * hi:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if radius_of(mid) < 1.0 else (lo, mid)
    return lo


def _decay_and_damping(M: np.ndarray, T: float) -> tuple[float, float]:
    """Slowest equivalent decay rate -ln|z|/T [1/s] and smallest damping ratio of s = ln(z)/T."""
    z = np.linalg.eigvals(M)
    z = z[np.abs(z) > 1e-12]
    s = np.log(z.astype(complex)) / T
    zeta = -s.real / np.abs(s)
    return float(np.min(-s.real)), float(np.min(zeta))


# ---- reports -----------------------------------------------------------------------------
@dataclass
class TranslationCheck:
    """Figures of one translation design (K) over a mass range; ``problems`` empty when it passes."""

    masses: tuple[float, float]
    eig_real_max: float  # eig_* over the design masses (where the D-region is promised)
    eig_real_min: float
    eig_radius_max: float
    eig_in_region: bool
    hinf_sweep: float
    hinf_hamiltonian: float
    mu: float | None
    sampled_radius_max: float
    sampled_radius_max_damped: float
    slowest_decay: float  # [1/s] of the sampled loop over the range
    largest_stable_mass: float
    largest_stable_mass_damped: float
    lmi_max_eig: dict[str, float] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)


def translation_check(
    params: StewartParameters,
    K: np.ndarray,
    region: DRegion | None = None,
    mu: float | None = None,
    masses: tuple[float, float] | None = None,
    n_masses: int = 25,
    result: SynthesisResult | None = None,
) -> TranslationCheck:
    """Verify K (3 x 21) over ``masses`` (default :func:`mass_range`); region/mu default to the result's or the params'."""
    region = region if region is not None else (result.region if result is not None else DRegion.from_params(params))
    mu = mu if mu is not None else (result.mu if result is not None else None)
    m_lo, m_hi = masses if masses is not None else mass_range(params)
    grid = np.geomspace(m_lo, m_hi, n_masses)
    problems: list[str] = []

    # D-stability is promised only over the masses the LMIs were written for
    design = result.masses if result is not None else (params.top.mass,)
    region_grid = np.geomspace(min(design), max(design), n_masses if len(set(design)) > 1 else 1)
    eigs = np.concatenate([np.linalg.eigvals(closed_loop(K, m, params.sigma_r)[0]) for m in region_grid])
    inside = region.contains(eigs, tol=1e-6)
    if not inside.all():
        bad = eigs[~inside]
        problems.append(f"{bad.size} closed-loop eigenvalue(s) outside the {region.describe()}, e.g. {bad[0]:.4g}")
    eigs_all = np.concatenate([np.linalg.eigvals(closed_loop(K, m, params.sigma_r)[0]) for m in grid])
    if eigs_all.real.max() >= 0:
        problems.append(f"continuous closed loop unstable within {m_lo:.4g}-{m_hi:.4g} kg (max Re = {eigs_all.real.max():.4g})")

    A, B, C = closed_loop(K, params.top.mass, params.sigma_r)
    h_sweep = hinf_norm_sweep(A, B, C)
    h_ham = hinf_norm_hamiltonian(A, B, C)
    if mu is not None and max(h_sweep, h_ham) > mu * (1 + 1e-4) + 1e-9:
        problems.append(f"H-inf norm at the design mass {max(h_sweep, h_ham):.6g} exceeds the LMI bound mu = {mu:.6g}")
    if abs(h_sweep - h_ham) > 1e-3 * h_ham:
        problems.append(f"frequency sweep ({h_sweep:.6g}) and Hamiltonian bisection ({h_ham:.6g}) disagree on the H-inf norm")

    damping = np.diag(leg_damping_matrix(params))[:3]
    T = params.controller.sample_period
    radii = [spectral_radius(sampled_translation_matrix(K, m, params)) for m in grid]
    radii_d = [spectral_radius(sampled_translation_matrix(K, m, params, damping)) for m in grid]
    decay = min(_decay_and_damping(sampled_translation_matrix(K, m, params), T)[0] for m in grid)
    if max(radii) >= 1.0:
        problems.append(f"sampled translation loop unstable at m = {grid[int(np.argmax(radii))]:.4g} kg (spectral radius {max(radii):.6f})")
    if max(radii_d) >= 1.0:
        problems.append(f"sampled translation loop with leg damping unstable at m = {grid[int(np.argmax(radii_d))]:.4g} kg")
    big = largest_stable(lambda m: spectral_radius(sampled_translation_matrix(K, m, params)), m_lo, 100 * m_hi)
    big_d = largest_stable(lambda m: spectral_radius(sampled_translation_matrix(K, m, params, damping)), m_lo, 100 * m_hi)

    lmis = lmi_max_eigenvalues(result) if result is not None else {}
    for name, val in lmis.items():
        if val >= -0.5 * EPS:
            problems.append(f"LMI '{name}' is not negative definite at the solver's point (max eigenvalue {val:.3g})")
    return TranslationCheck(
        masses=(m_lo, m_hi),
        eig_real_max=float(eigs.real.max()),
        eig_real_min=float(eigs.real.min()),
        eig_radius_max=float(np.abs(eigs).max()),
        eig_in_region=bool(inside.all()),
        hinf_sweep=h_sweep,
        hinf_hamiltonian=h_ham,
        mu=mu,
        sampled_radius_max=float(max(radii)),
        sampled_radius_max_damped=float(max(radii_d)),
        slowest_decay=decay,
        largest_stable_mass=big,
        largest_stable_mass_damped=big_d,
        lmi_max_eig=lmis,
        problems=problems,
    )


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
    zeta_heavy = min(_decay_and_damping(M, T)[1] for M in heavy_d)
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
        damping_ratio_heavy_undamped=float(min(_decay_and_damping(M, T)[1] for M in heavy)),
        slowest_decay=float(min(_decay_and_damping(M, T)[0] for M in mats_d)),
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
