"""Theorem 1: the translation gain K by LMIs (D-region placement and H-infinity bound, minimise mu).

The augmented system (eq. 16-17)
--------------------------------
``x_a = [p - r (3); v (3); xr_x, xh_x, xr_y, xh_y, xr_z, xh_z (2 each); xi (3)]`` (21 states):
the plant ``x1 = [p; v]`` of eq. (12)-(13) (double integrator, ``B_u = B_phi = [0; I/m]``),
per axis a resonant pair at sigma_r and one at 2 sigma_r (eq. 14-15, driven by the error
``e = r - p = -C_x x1``) and an integrator of e. ``z1 = C_a x_a = x1``.

With these matrices the three axes do not interact: after a permutation the 21-state system
is three copies of one 7-state system ``[p, v, xr1, xr2, xh1, xh2, xi]`` of one axis, and
the LMIs split the same way (block-diagonal Q and Y are optimal, mu is the same), so the
per-axis solve is far cheaper than the paper's full 21-state form (cosim/RESULTS.md, "Speed"); both are
here (``form="axis"`` / ``form="full"``) and tests/test_synthesis.py checks they agree.

The LMIs (eq. 20), with ``Gamma = A_a Q + B_u Y`` and ``K = Y Q^-1``
---------------------------------------------------------------------
Chilali-Gahinet D-regions ``L (x) Q + M (x) Gamma + M^T (x) Gamma^T < 0``; the region used is
the intersection of

* half-plane Re(s) < -alpha: ``Gamma + Gamma^T + 2 alpha Q < 0``;
* disk |s| < rho (centre 0): ``[[-rho Q, Gamma], [Gamma^T, -rho Q]] < 0``;
* conic sector |arg(-s)| < theta: ``[[sin(th) He, cos(th) (Gamma - Gamma^T)], [., sin(th) He]] < 0``,
  ``He = Gamma + Gamma^T``;

and the bounded-real lemma ``[[He, B_phi, Q C_a^T], [B_phi^T, -mu^2 I, 0], [C_a Q, 0, -I]] < 0``
(so ``||C_a (sI - A_cl)^-1 B_phi||_inf < mu``); we minimise mu^2. Strict inequalities are
imposed with a margin ``eps I``.

Robust (polytopic) design: the mass enters only through ``1/m`` in B_u and B_phi, affinely,
so one common (Q, Y) satisfying every LMI at the two vertex masses m_min and m_max holds
them for every mass in between (the constraint set in 1/m is convex). The payload range
becomes part of the design; mu is then the worst vertex's bound.

Scaling: the mass enters only through ``1/m``, so the LMIs are written for the input in units of
``m_s = sqrt(m_min m_max)`` kg x 1 m/s^2 (``u = m_s u'``, ``F_ext = m_s F'``): cvxpy sees the vertex masses as
``m / m_s``, numbers of order one whatever the platform (0.1 kg or 5 t), and ``K = m_s K'``, ``mu = mu' / m_s``.

Design choice (the defaults in model.parameters.ControllerDesign)
-----------------------------------------------------------------
A robust design over the payload range, alpha = 0.5 1/s, rho = 80 rad/s, theta = 70 deg: a 45 or
60 deg sector is infeasible over [1.36, 10.1] kg, and the disk radius bounds (through the light
vertex) the stiffness that holds a sudden payload. The gain shipped in fmu/design/gains.json is this
design, checked again by :mod:`fmu.design.verification`. The study and its figures are in
fmu/DESIGN_NOTES.md, "Translation"; the rotation gains k1, k2 (eq. 22, not LMI variables) in its
"Rotation gains".
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from itertools import combinations

import cvxpy as cp
import numpy as np

from model.parameters import StewartParameters

__all__ = [
    "AXIS_STATES",
    "DRegion",
    "SynthesisInfeasibleError",
    "SynthesisResult",
    "assemble_axis_gain",
    "augmented_axis",
    "augmented_system",
    "axis_indices",
    "input_scale",
    "synthesize",
]

AXIS_STATES = ("p", "v", "xr1", "xr2", "xh1", "xh2", "xi")  # per-axis 7-state order
EPS = 1e-7  # margin that makes the LMIs strict


class SynthesisInfeasibleError(RuntimeError):
    """The LMIs of Theorem 1 have no solution; the message names the region(s) that cannot be met."""


@dataclass(frozen=True)
class DRegion:
    """Intersection of a half-plane Re(s) < -alpha [1/s], a disk |s| < rho [rad/s] and a sector of half-angle theta [rad].

    Any of the three may be ``None`` (left out); the project's choice is :meth:`from_params`.
    """

    alpha: float | None = None
    rho: float | None = None
    theta: float | None = None

    @classmethod
    def from_params(cls, params: StewartParameters) -> DRegion:
        c = params.controller
        return cls(alpha=c.alpha, rho=c.rho, theta=c.theta)

    def parts(self) -> list[DRegion]:
        """Each region alone."""
        out = []
        if self.alpha is not None:
            out.append(DRegion(self.alpha, None, None))
        if self.rho is not None:
            out.append(DRegion(None, self.rho, None))
        if self.theta is not None:
            out.append(DRegion(None, None, self.theta))
        return out

    def describe(self) -> str:
        bits = []
        if self.alpha is not None:
            bits.append(f"half-plane Re(s) < -{self.alpha:g}")
        if self.rho is not None:
            bits.append(f"disk |s| < {self.rho:g}")
        if self.theta is not None:
            bits.append(f"conic sector half-angle {math.degrees(self.theta):g} deg")
        return " and ".join(bits) if bits else "no D-region"

    def contains(self, s: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Which points s are inside the region (``tol`` loosens each boundary)."""
        s = np.asarray(s, dtype=complex)
        ok = np.ones(s.shape, dtype=bool)
        if self.alpha is not None:
            ok &= s.real < -self.alpha + tol
        if self.rho is not None:
            ok &= np.abs(s) < self.rho + tol
        if self.theta is not None:
            ok &= np.abs(s.imag) * math.cos(self.theta) < -s.real * math.sin(self.theta) + tol
        return ok

    def as_dict(self) -> dict[str, float | None]:
        theta_deg = None if self.theta is None else math.degrees(self.theta)
        return {"alpha": self.alpha, "rho": self.rho, "theta": self.theta, "theta_deg": theta_deg}


@dataclass
class SynthesisResult:
    """K (3 x 21, eq. 20), the bound mu, the Lyapunov matrix Q, and how it was obtained."""

    K: np.ndarray
    mu: float
    Q: np.ndarray
    region: DRegion
    masses: tuple[float, ...]
    sigma_r: float
    form: str
    solver: str
    status: str
    solve_time: float  # [s] solver wall time
    extra: dict = field(default_factory=dict)


# ---- the augmented system (eq. 16) --------------------------------------------------------
def _resonator(w: float) -> np.ndarray:
    """A_r of eq. (15) at w = h sigma_r."""
    return np.array([[0.0, 1.0], [-(w**2), 0.0]])


def augmented_axis(mass: float, sigma_r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One axis of eq. (16) in the order :data:`AXIS_STATES`: (A 7x7, B_u 7x1, B_phi 7x1, C 2x7)."""
    A = np.zeros((7, 7))
    A[0, 1] = 1.0
    for k, h in ((2, 1), (4, 2)):
        A[k : k + 2, k : k + 2] = _resonator(h * sigma_r)
        A[k + 1, 0] = -1.0  # B_r e with e = -p
    A[6, 0] = -1.0  # integrator of e
    B = np.zeros((7, 1))
    B[1, 0] = 1.0 / mass
    C = np.zeros((2, 7))
    C[0, 0] = C[1, 1] = 1.0
    return A, B, B.copy(), C


def augmented_system(mass: float, sigma_r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The paper's 21-state form, eq. (16)-(17), written block by block: (A_a, B_u,a, B_phi,a, C_a)."""
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    A = np.block([[Z3, I3], [Z3, Z3]])
    Bu = np.vstack([Z3, I3 / mass])
    A_a = np.zeros((21, 21))
    A_a[:6, :6] = A
    Br = np.array([[0.0], [1.0]])
    for j in range(3):  # axis x, y, z
        Cj = I3[j : j + 1, :]  # C_x, C_y, C_z pick p_j out of x1
        for h in (1, 2):
            r = 6 + 4 * j + 2 * (h - 1)
            A_a[r : r + 2, :3] = -Br @ Cj
            A_a[r : r + 2, r : r + 2] = _resonator(h * sigma_r)
        A_a[18 + j, :3] = -Cj
    B_u = np.vstack([Bu, np.zeros((15, 3))])
    C_a = np.hstack([np.eye(6), np.zeros((6, 15))])
    return A_a, B_u, B_u.copy(), C_a


def axis_indices(j: int) -> list[int]:
    """Indices in the 21-state x_a of axis j's states, in the order :data:`AXIS_STATES`."""
    return [j, 3 + j, 6 + 4 * j, 7 + 4 * j, 8 + 4 * j, 9 + 4 * j, 18 + j]


def assemble_axis_gain(k_axis: np.ndarray) -> np.ndarray:
    """The 3 x 21 K that applies the 1 x 7 per-axis gain to each axis."""
    k_axis = np.asarray(k_axis, dtype=float).reshape(7)
    K = np.zeros((3, 21))
    for j in range(3):
        K[j, axis_indices(j)] = k_axis
    return K


# ---- the LMIs ------------------------------------------------------------------------------
def _region_lmis(region: DRegion, Q: cp.Expression, G: cp.Expression, n: int) -> list[cp.Constraint]:
    He = G + G.T
    cons = []
    if region.alpha is not None:
        cons.append(He + 2.0 * region.alpha * Q << -EPS * np.eye(n))
    if region.rho is not None:
        cons.append(cp.bmat([[-region.rho * Q, G], [G.T, -region.rho * Q]]) << -EPS * np.eye(2 * n))
    if region.theta is not None:
        s, c = math.sin(region.theta), math.cos(region.theta)
        cons.append(cp.bmat([[s * He, c * (G - G.T)], [c * (G.T - G), s * He]]) << -EPS * np.eye(2 * n))
    return cons


def _bounded_real_lmi(Q: cp.Expression, G: cp.Expression, B_phi: np.ndarray, C: np.ndarray, mu2: cp.Variable) -> cp.Constraint:
    n, w, z = Q.shape[0], B_phi.shape[1], C.shape[0]
    M = cp.bmat(
        [
            [G + G.T, B_phi, Q @ C.T],
            [B_phi.T, -mu2 * np.eye(w), np.zeros((w, z))],
            [C @ Q, np.zeros((z, w)), -np.eye(z)],
        ]
    )
    return M << -EPS * np.eye(n + w + z)


def _problem(systems: list[tuple], region: DRegion, with_hinf: bool) -> tuple[cp.Problem, cp.Variable, cp.Variable, cp.Variable]:
    n, m = systems[0][1].shape
    Q = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    mu2 = cp.Variable(nonneg=True)
    cons = [Q >> EPS * np.eye(n)]
    for A, B_u, B_phi, C in systems:
        G = A @ Q + B_u @ Y
        cons += _region_lmis(region, Q, G, n)
        if with_hinf:
            cons.append(_bounded_real_lmi(Q, G, B_phi, C, mu2))
    objective = cp.Minimize(mu2) if with_hinf else cp.Minimize(0)
    return cp.Problem(objective, cons), Q, Y, mu2


_ACCEPTED = ("optimal", "optimal_inaccurate")


def _solve(problem: cp.Problem, solver: str, solver_options: dict) -> tuple[str, float]:
    """(status, wall time [s]); a solver that gives up numerically (Clarabel does so on most
    infeasible LMIs instead of returning a certificate) counts as status ``"solver_error"``."""
    t0 = time.perf_counter()
    try:
        problem.solve(solver=solver, **solver_options)
        status = problem.status
    except cp.error.SolverError:
        status = "solver_error"
    return status, time.perf_counter() - t0


def _diagnose(systems: list[tuple], region: DRegion, solver: str, solver_options: dict, masses: tuple[float, ...]) -> str:
    """Name the smallest set of regions that is infeasible on its own."""
    parts = region.parts()
    if region.alpha is not None and region.rho is not None and region.alpha >= region.rho:
        return (
            f"the half-plane Re(s) < -{region.alpha:g} lies outside the disk |s| < {region.rho:g} (alpha >= rho): the intersection is empty"
        )
    for size in range(1, len(parts) + 1):
        for combo in combinations(parts, size):
            sub = DRegion(
                alpha=next((p.alpha for p in combo if p.alpha is not None), None),
                rho=next((p.rho for p in combo if p.rho is not None), None),
                theta=next((p.theta for p in combo if p.theta is not None), None),
            )
            problem, *_ = _problem(systems, sub, with_hinf=False)
            status, _ = _solve(problem, solver, solver_options)
            if status not in _ACCEPTED:
                which = "alone" if size == 1 else "together"
                return f"the {sub.describe()} cannot be met {which} for masses {list(masses)} kg (solver status {status})"
    return f"each part of the region is feasible; the H-infinity LMI with {region.describe()} is not (masses {list(masses)} kg)"


def synthesize(
    params: StewartParameters,
    masses: tuple[float, ...] | None = None,
    region: DRegion | None = None,
    form: str = "axis",
    solver: str = "CLARABEL",
    solver_options: dict | None = None,
) -> SynthesisResult:
    """Solve Theorem 1 and return K = Y Q^-1 (3 x 21) with the minimal mu.

    ``masses`` [kg]: one mass (nominal design, default ``params.top.mass``) or the vertices of
    the polytopic design (e.g. ``fmu.design.effective_inertia.mass_range(params)``); ``region``
    defaults to ``params.controller``'s; ``form`` is ``"axis"`` (7-state per-axis LMI, the
    gain applied to every axis) or ``"full"`` (the paper's 21-state LMI).
    Raises :class:`SynthesisInfeasibleError` naming the region that cannot be met.
    """
    masses = (params.top.mass,) if masses is None else tuple(float(m) for m in masses)
    if not masses or any(not (math.isfinite(m) and m > 0) for m in masses):
        raise ValueError(f"masses must be positive finite numbers [kg], got {masses}")
    region = DRegion.from_params(params) if region is None else region
    for name in ("alpha", "rho"):
        v = getattr(region, name)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"region.{name} must be positive and finite, got {v}")
    if region.theta is not None and not 0 < region.theta < math.pi / 2:
        raise ValueError(f"region.theta must be in (0, pi/2) rad, got {region.theta}")
    if form not in ("axis", "full"):
        raise ValueError(f"form must be 'axis' or 'full', got {form!r}")
    solver_options = dict(solver_options or {})
    build = augmented_axis if form == "axis" else augmented_system
    scale = input_scale(masses)
    systems = [build(m / scale, params.sigma_r) for m in masses]

    problem, Q, Y, mu2 = _problem(systems, region, with_hinf=True)
    status, elapsed = _solve(problem, solver, solver_options)
    if status not in _ACCEPTED:
        reason = _diagnose(systems, region, solver, solver_options, masses)
        raise SynthesisInfeasibleError(f"Theorem 1 is infeasible: {reason}")
    if Q.value is None or Y.value is None or mu2.value is None:
        raise SynthesisInfeasibleError(f"Theorem 1: the solver reported {status!r} but returned no solution")
    Qv = 0.5 * (Q.value + Q.value.T)
    Kf = scale * np.linalg.solve(Qv.T, Y.value.T).T  # m_s Y Q^-1
    K = assemble_axis_gain(Kf) if form == "axis" else Kf
    return SynthesisResult(
        K=K,
        mu=math.sqrt(max(float(mu2.value), 0.0)) / scale,
        Q=Qv,
        region=region,
        masses=masses,
        sigma_r=params.sigma_r,
        form=form,
        solver=solver,
        status=status,
        solve_time=elapsed,
        extra={"input_scale": scale},
    )


def input_scale(masses: tuple[float, ...]) -> float:
    """[kg] ``m_s``, the geometric mean of the extreme vertex masses: the unit of the LMIs' input (module docstring)."""
    return math.sqrt(min(masses) * max(masses))
