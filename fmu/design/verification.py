"""Checks of a translation design (K) that do not trust the LMI solver.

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

The rotation's eq. (22) checks are in :mod:`fmu.design.rotation_verification`; the six-axis loop in
:mod:`fmu.design.loop_check`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import block_diag
from scipy.optimize import minimize_scalar

from fmu.design.effective_inertia import leg_damping_matrix, mass_range
from fmu.design.rotation import zoh
from fmu.design.synthesis import EPS, DRegion, SynthesisResult, augmented_system, axis_indices
from model.parameters import StewartParameters

__all__ = [
    "TranslationCheck",
    "closed_loop",
    "decay_and_damping",
    "hinf_norm_hamiltonian",
    "hinf_norm_sweep",
    "largest_stable",
    "lmi_max_eigenvalues",
    "sampled_translation_matrix",
    "spectral_radius",
    "translation_check",
]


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
    also solves the paper's full LMIs with the same mu. Evaluated in the scaled units the solver saw
    (``result.extra["input_scale"]``), where its ``EPS`` margin means what it meant there.
    """
    Q = result.Q
    if Q.shape == (7, 7):
        Qf = np.zeros((21, 21))
        for j in range(3):
            idx = axis_indices(j)
            Qf[np.ix_(idx, idx)] = Q
        Q = Qf
    scale = float(result.extra.get("input_scale", 1.0))  # the units the LMIs were solved in (fmu.design.synthesis)
    Y, mu_s = result.K @ Q / scale, scale * result.mu
    reg, out = result.region, {}
    out["Q > 0"] = float(-np.linalg.eigvalsh(Q).min())
    for m in result.masses:
        A, B_u, B_phi, C = augmented_system(m / scale, result.sigma_r)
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
        M = np.block([[He, B_phi, Q @ C.T], [B_phi.T, -(mu_s**2) * np.eye(w), np.zeros((w, z))], [C @ Q, np.zeros((z, w)), -np.eye(z)]])
        out["bounded-real" + tag] = float(np.linalg.eigvalsh(M).max())
    return out


# ---- sampled loops -----------------------------------------------------------------------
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
    Phi_p, Gam_p = zoh(A_p, B_p, T)
    A_a, _, _, _ = augmented_system(mass, params.sigma_r)
    A_c = A_a[6:, 6:]
    B_c = -A_a[6:, :3]  # d(controller)/dt = A_c x_c + B_c e, e = -p
    Phi_c, Gam_c = zoh(A_c, B_c, T)
    Phi = block_diag(Phi_p, Phi_c)
    Phi[6:, :3] = -Gam_c
    Gam = np.vstack([Gam_p, np.zeros((15, 3))])
    return Phi + Gam @ np.asarray(K, dtype=float)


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


def decay_and_damping(M: np.ndarray, T: float) -> tuple[float, float]:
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
    if mu is not None and max(h_sweep, h_ham) > mu * (1 + 1e-4 + 1e-9):
        problems.append(f"H-inf norm at the design mass {max(h_sweep, h_ham):.6g} exceeds the LMI bound mu = {mu:.6g}")
    if abs(h_sweep - h_ham) > 1e-3 * h_ham:
        problems.append(f"frequency sweep ({h_sweep:.6g}) and Hamiltonian bisection ({h_ham:.6g}) disagree on the H-inf norm")

    damping = np.diag(leg_damping_matrix(params))[:3]
    T = params.controller.sample_period
    radii = [spectral_radius(sampled_translation_matrix(K, m, params)) for m in grid]
    radii_d = [spectral_radius(sampled_translation_matrix(K, m, params, damping)) for m in grid]
    decay = min(decay_and_damping(sampled_translation_matrix(K, m, params), T)[0] for m in grid)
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
