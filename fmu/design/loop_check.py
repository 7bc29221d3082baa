"""The shipped controller checked on the linearised sampled loop of all six axes, over the uncertainty set.

Plant, linearised about the top at home with the base at a given pose: the top's displacement
``x = [dp; dphi]`` (world) obeys ``M x'' = w - D x' + K_g (x - x_s)`` with

* ``M`` the top (bare I_m, mass m plus payload) plus the legs' effective inertia
  (:func:`fmu.design.effective_inertia.legs_effective_inertia`, scaled with the leg masses), a full
  6 x 6 matrix with its translation-rotation coupling;
* ``D = c J_T^T J_T`` the actuators' viscous damping, also 6 x 6;
* ``K_g`` the geometric stiffness of the leg forces holding the weight, acting on the motion since
  the pose ``x_s`` at which the controller computed the forces (:mod:`fmu.design.geometric_stiffness`);
* ``w = [u_F; u_tau]`` the wrench the controller commands (its ``J_T^-T`` and the plant's ``J_T^T``
  cancel at the sample pose), held over T.

Controller: exactly the FMU's sampled algorithm (fmu/CONTROLLER.md), linearised (``eps ~ dphi / 2``):
the translation ``u_F = K x_a`` with its resonant and integral states, the rotation law of
:mod:`fmu.design.rotation` with its resonators, all advanced over T with the errors held. Timing
as the FMU: outputs at t_k from the inputs at t_k (no delay); the extra cases add one sample of
measurement delay (the controller sees ``x_(k-1)``, and its ``J_T`` is that pose's, so ``x_s = x_(k-1)``;
several samples chain several copies) or a first-order actuator lag. ``x_s`` is the pose seen advanced by step 6's
lead along the twist seen (:mod:`fmu.hold_pose`; ``lead`` of :func:`sampled_loop`). The uncertainty set (:class:`UncertaintySet`) is the
platform's: :data:`PAPER_UNCERTAINTY` for the paper platform, ``fmu.design.platform`` for a platform file.

A case is stable when the spectral radius of the closed loop's transition over T is below 1;
the design ships when every case is at most :func:`radius_bound`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import TypeVar

import numpy as np
from scipy.linalg import block_diag

from fmu.design.effective_inertia import legs_effective_inertia, mass_range
from fmu.design.geometric_stiffness import geometric_stiffness
from fmu.design.rotation import RotationGains, resonator_chain, zoh
from fmu.design.synthesis import augmented_system
from model import kinematics as kin
from model.parameters import StewartParameters

__all__ = [
    "PAPER_UNCERTAINTY",
    "LoopCase",
    "LoopCheck",
    "PlantModel",
    "UncertaintySet",
    "check_loop",
    "disturbance_response",
    "extreme_base_poses",
    "mean_growth",
    "plant_model",
    "radius_bound",
    "sampled_loop",
    "spectral_radius",
    "uncertainty_grid",
    "worst_per_key",
]

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
CaseT = TypeVar("CaseT")
KeyT = TypeVar("KeyT")
TIMINGS = ("fmu", "delay", "lag")
"""the FMU's own timing (outputs from the inputs at t_k), samples of measurement delay, a first-order actuator lag."""


@dataclass(frozen=True)
class UncertaintySet:
    """What the loop must hold besides the supported mass (``mass_range``): actuator damping [N s/m] and leg-mass factor
    ranges (low, high), the sea's amplitudes (translation [m], rotation [rad]: its extreme base poses), the samples of
    measurement delay and the actuator lag [s] to tolerate (0: that timing's cases are left out), and extra damping values
    put into the grid (those of scenarios that will be run)."""

    damping: tuple[float, float]
    leg_mass_factor: tuple[float, float]
    translation_amplitude: tuple[float, float, float]
    rotation_amplitude: tuple[float, float, float]
    delay_steps: int = 1
    lag: float = 0.0
    extra_dampings: tuple[float, ...] = ()

    @property
    def timings(self) -> tuple[str, ...]:
        """The timings with cases: the FMU's always, the delay and the lag when they are not zero."""
        return tuple(t for t in TIMINGS if t == "fmu" or (t == "delay" and self.delay_steps) or (t == "lag" and self.lag > 0))

    def delay_and_lag(self, timing: str) -> tuple[int, float]:
        """(samples of measurement delay, actuator lag [s]) of a case in ``timing`` (one of :data:`TIMINGS`)."""
        return (self.delay_steps if timing == "delay" else 0), (self.lag if timing == "lag" else 0.0)


PAPER_UNCERTAINTY = UncertaintySet(
    damping=(0.0, 8.0),
    leg_mass_factor=(0.5, 1.5),
    translation_amplitude=(0.0, 0.0, 0.005),
    rotation_amplitude=(0.125, 0.25, 0.1),
    delay_steps=1,
    lag=0.005,
    extra_dampings=(0.5, 2.0),
)
"""The paper platform's set (its file: cosim/platforms/paper.yaml): damping 0-8 N s/m (and the robustness scenarios'
0.5 and 2), legs x0.5-1.5, eq. (25)'s amplitudes, one sample of delay, a 5 ms actuator lag."""


@dataclass(frozen=True)
class LoopCase:
    """One point of the uncertainty set: supported mass [kg] (top and payload), actuator damping [N s/m],
    leg-mass factor, base pose (name), timing (one of :data:`TIMINGS`)."""

    mass: float
    damping: float
    leg_scale: float
    pose: str
    timing: str

    def describe(self) -> str:
        return f"mass {self.mass:.3g} kg, damping {self.damping:g} N s/m, legs x{self.leg_scale:g}, base {self.pose}, {self.timing}"


@dataclass(frozen=True)
class PlantModel:
    """``M x'' = w - D x' + K_g (x - x_s)`` (module docstring), 6 x 6 each, world frame about the top centre."""

    M: np.ndarray
    D: np.ndarray
    K_g: np.ndarray


def extreme_base_poses(uncertainty: UncertaintySet = PAPER_UNCERTAINTY) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Base poses (p_B, q_B): at rest, and the sea's eq. (25) components all at +peak and all at -peak."""
    amplitude_p = np.asarray(uncertainty.translation_amplitude, dtype=float)
    amplitude_r = np.asarray(uncertainty.rotation_amplitude, dtype=float)
    poses = {"home": (np.zeros(3), _IDENTITY)}
    for sign, name in ((1.0, "eq25+"), (-1.0, "eq25-")):
        poses[name] = (sign * amplitude_p, kin.rot_to_quat(kin.euler_to_rot(sign * amplitude_r)))
    return poses


def _top_pose(params: StewartParameters, top: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
    return (np.asarray(params.home_position, dtype=float), _IDENTITY) if top is None else top


def _holding_stiffness(
    params: StewartParameters, base: tuple[np.ndarray, np.ndarray], weight: float, top: tuple[np.ndarray, np.ndarray] | None = None
) -> np.ndarray:
    """The geometric stiffness of the leg forces that hold ``weight`` [N] with the top at ``top`` (default home) and the base
    at ``base``."""
    pose = (*_top_pose(params, top), *base)
    f = np.linalg.solve(kin.top_jacobian(params, *pose).T, np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0]))
    return geometric_stiffness(params, f, pose=pose[:2], base=base)


def plant_model(
    params: StewartParameters,
    mass: float,
    damping: float,
    leg_scale: float,
    base: tuple[np.ndarray, np.ndarray],
    top: tuple[np.ndarray, np.ndarray] | None = None,
) -> PlantModel:
    """The linearised mechanism of one case (module docstring); ``mass`` [kg] is the top with its payload; ``top`` the pose
    (p, q) it is linearised at, default home (the workspace governor's reference poses are others)."""
    legs = params.legs
    scaled = params.with_updates({"legs": {"cylinder_mass": legs.cylinder_mass * leg_scale, "piston_mass": legs.piston_mass * leg_scale}})
    pose = (*_top_pose(params, top), *base)
    M = block_diag(mass * np.eye(3), np.diag(params.top.inertia)) + legs_effective_inertia(scaled, pose).matrix
    J = kin.top_jacobian(params, *pose)
    return PlantModel(M, damping * J.T @ J, _holding_stiffness(params, base, mass * params.gravity, top))


def _plant_transition(plant: PlantModel, T: float, lag: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, Gamma_w, Gamma_g) over T: state ``[x, x' (, wrench through the lag)]``; Gamma_g takes the held-load term."""
    Minv = np.linalg.inv(plant.M)
    n = 18 if lag > 0 else 12
    A = np.zeros((n, n))
    A[:6, 6:12] = np.eye(6)
    A[6:12, :6] = Minv @ plant.K_g
    A[6:12, 6:12] = -Minv @ plant.D
    direct = np.zeros((n, 6))
    direct[6:12] = Minv
    Phi, Gam_g = zoh(A, direct, T)
    if lag == 0:
        return Phi, Gam_g, Gam_g
    A[6:12, 12:18] = Minv
    A[12:18, 12:18] = -np.eye(6) / lag
    through_lag = np.zeros((n, 6))
    through_lag[12:18] = np.eye(6) / lag
    Phi, Gam_w = zoh(A, through_lag, T)
    _, Gam_g = zoh(A, direct, T)
    return Phi, Gam_w, Gam_g


def _controller_transitions(params: StewartParameters, rot: RotationGains) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Phi_T, Gam_T, Phi_R, Gam_R): translation states (15, input e = -dp) and rotation states (input e = -eps)."""
    T = params.controller.sample_period
    A_a = augmented_system(params.top.mass, params.sigma_r)[0]
    Phi_T, Gam_T = zoh(A_a[6:, 6:], -A_a[6:, :3], T)
    Phi_r, Gam_r = zoh(*resonator_chain([r * params.sigma_r for r in rot.ratios]), T)
    return Phi_T, Gam_T, block_diag(*[Phi_r] * 3), block_diag(*[Gam_r] * 3)


def sampled_loop(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    plant: PlantModel,
    delay: int = 0,
    lag: float = 0.0,
    attitude: np.ndarray | None = None,
    lead: float = 0.0,
) -> np.ndarray:
    """Transition over T of the closed loop: plant (12 or 18), delayed copies (12 per sample of ``delay``), translation (15),
    rotation states. ``attitude``: the rotation matrix of the top (and reference) attitude linearised about, default level;
    the rotation law acts in its body frame (errors ``R^T dphi / 2``, ``R^T omega``; torque ``R u_tau``). ``lead``
    [samples]: step 6's pose (:mod:`fmu.hold_pose`), ``x_s`` = the pose seen advanced by ``lead T`` along the twist seen."""
    R0 = np.eye(3) if attitude is None else np.asarray(attitude, dtype=float)
    if not (isinstance(delay, int) and delay >= 0):
        raise ValueError(f"delay must be a whole number of samples >= 0, got {delay}")
    T = params.controller.sample_period
    Phi_p, Gam_w, Gam_g = _plant_transition(plant, T, lag)
    Phi_T, Gam_T, Phi_R, Gam_R = _controller_transitions(params, rot)
    nX, nD, nT, nR = Phi_p.shape[0], 12 * delay, Phi_T.shape[0], Phi_R.shape[0]
    iD, iT, iR = nX, nX + nD, nX + nD + nT
    n = iR + nR
    seen = np.zeros((12, n))  # what the controller measures: [dp, v, dphi, omega] now or one sample ago
    oldest = iD + 12 * (delay - 1) if delay else 0
    seen[:, oldest : oldest + 12] = np.eye(12)
    dp, v = seen[0:3], seen[6:9]
    dphi, omega = R0.T @ seen[3:6], R0.T @ seen[9:12]  # body frame of the linearisation attitude
    wrench = np.zeros((6, n))
    wrench[:3] = K[:, :3] @ dp + K[:, 3:6] @ v
    wrench[:3, iT:iR] = K[:, 6:]
    tau = -np.diag(rot.k1) @ (0.5 * dphi) - np.diag(rot.k2) @ omega
    nr = nR // 3
    for j in range(3):
        tau[j, iR + j * nr : iR + (j + 1) * nr] += rot.K_res[j]
    wrench[3:] = R0 @ tau
    Z = np.zeros((n, n))
    Z[:nX] = Gam_w @ wrench
    Z[:nX, :nX] += Phi_p
    x_s = seen[[0, 1, 2, 3, 4, 5]] + lead * T * seen[[6, 7, 8, 9, 10, 11]]  # the pose J_T was computed at
    Z[:nX] -= Gam_g @ (plant.K_g @ x_s)  # held load on x - x_s
    for k in range(delay):  # copy k holds x_(k-1-k): the newest from the plant, each older from the one before
        Z[iD + 12 * k : iD + 12 * (k + 1), (iD + 12 * (k - 1) if k else 0) : (iD + 12 * k if k else 12)] = np.eye(12)
    Z[iT:iR, iT:iR] = Phi_T
    Z[iT:iR] -= Gam_T @ dp
    Z[iR:, iR:] = Phi_R
    Z[iR:] -= Gam_R @ (0.5 * dphi)
    return Z


def disturbance_response(params: StewartParameters, K: np.ndarray, rot: RotationGains, plant: PlantModel, omegas: np.ndarray) -> np.ndarray:
    """(len(omegas), 6, 6): the top's displacement ``x`` per unit disturbance wrench on it, at each frequency [rad/s],
    through the closed sampled loop (FMU timing; the wrench held over each T, ``x`` at the samples)."""
    T = params.controller.sample_period
    Z = sampled_loop(params, K, rot, plant, lead=params.controller.active.jacobian_lead)
    _, _, Gam_g = _plant_transition(plant, T, 0.0)
    E = np.zeros((Z.shape[0], 6))
    E[: Gam_g.shape[0]] = Gam_g
    eye = np.eye(Z.shape[0])
    return np.array([np.linalg.solve(np.exp(1j * w * T) * eye - Z, E)[:6] for w in np.asarray(omegas, dtype=float)])


def spectral_radius(Z: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(Z))))


def mean_growth(transitions: Iterable[tuple[np.ndarray, int]]) -> float:
    """Mean growth per sample of a time-varying sampled loop: ``rho(Z_m ... Z_1)^(1 / n)`` for the transitions ``Z_j``, each
    over ``n_j`` samples (``n`` their sum); the product is normalised as it goes, its scale carried in logarithms."""
    product: np.ndarray | None = None
    log_scale, samples = 0.0, 0
    for Z, n in transitions:
        product = Z if product is None else Z @ product
        norm = float(np.max(np.abs(product)))
        product = product / norm
        log_scale += math.log(norm)
        samples += n
    if product is None:
        raise ValueError("mean_growth: no transitions")
    return math.exp((log_scale + math.log(spectral_radius(product))) / samples)


def radius_bound(params: StewartParameters) -> float:
    """The largest spectral radius that ships: ``exp(-alpha T)``, the decay the translation's D-region already demands."""
    return math.exp(-params.controller.alpha * params.controller.sample_period)


def uncertainty_grid(params: StewartParameters, n: int = 5, uncertainty: UncertaintySet = PAPER_UNCERTAINTY) -> list[LoopCase]:
    """Supported mass over the translation's ``mass_range`` x the damping range x the leg-mass factors, n values each
    (corners included, and the set's extra damping values), at three base poses, in each of the set's timings."""
    u = uncertainty
    masses = np.linspace(*mass_range(params), n)
    dampings = np.unique(np.concatenate([np.linspace(*u.damping, n), u.extra_dampings]))
    scales = np.unique(np.linspace(*u.leg_mass_factor, n))
    poses = extreme_base_poses(u)
    return [LoopCase(float(m), float(c), float(s), pose, timing) for timing, pose, m, c, s in
            itertools.product(u.timings, poses, masses, dampings, scales)]  # fmt: skip


@dataclass
class LoopCheck:
    """Spectral radius per case; ``passed`` when every one is at most ``bound``."""

    bound: float
    cases: list[LoopCase]
    radii: np.ndarray
    rigid_radius: float = math.nan
    extra: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return bool(np.all(self.radii <= self.bound))

    @property
    def worst(self) -> tuple[LoopCase, float]:
        k = int(np.argmax(self.radii))
        return self.cases[k], float(self.radii[k])

    def worst_by(self, attribute: str) -> dict[object, tuple[LoopCase, float]]:
        """The worst case for each value of one attribute of :class:`LoopCase` (a margin per case family)."""
        return worst_per_key(self.cases, self.radii, lambda case: getattr(case, attribute))


def worst_per_key(
    cases: Sequence[CaseT], radii: Sequence[float] | np.ndarray, key: Callable[[CaseT], KeyT]
) -> dict[KeyT, tuple[CaseT, float]]:
    """The case of largest spectral radius (and that radius) for each value of ``key(case)``."""
    out: dict[KeyT, tuple[CaseT, float]] = {}
    for case, r in zip(cases, radii, strict=True):
        k = key(case)
        if k not in out or r > out[k][1]:
            out[k] = (case, float(r))
    return out


def check_loop(
    params: StewartParameters,
    K: np.ndarray,
    rot: RotationGains,
    cases: list[LoopCase] | None = None,
    uncertainty: UncertaintySet = PAPER_UNCERTAINTY,
    lead: float | None = None,
) -> LoopCheck:
    """Spectral radius of :func:`sampled_loop` for every case (default :func:`uncertainty_grid`), and the rigid plant's;
    the delay and lag cases take ``uncertainty``'s delay steps and lag; ``lead`` defaults to the active configuration's."""
    lead = params.controller.active.jacobian_lead if lead is None else lead
    cases = uncertainty_grid(params, uncertainty=uncertainty) if cases is None else cases
    poses = extreme_base_poses(uncertainty)

    @cache
    def model(mass: float, damping: float, scale: float, pose: str) -> PlantModel:
        return plant_model(params, mass, damping, scale, poses[pose])

    radii = np.array([
        spectral_radius(sampled_loop(params, K, rot, model(c.mass, c.damping, c.leg_scale, c.pose),
                                     *uncertainty.delay_and_lag(c.timing), lead=lead))
        for c in cases
    ])  # fmt: skip
    return LoopCheck(radius_bound(params), cases, radii, rigid_radius=rigid_radius(params, K, rot, lead))


def rigid_radius(params: StewartParameters, K: np.ndarray, rot: RotationGains, lead: float = 0.0) -> float:
    """Worst spectral radius on the rigid plant of eq. (3) (bare top, massless undamped legs) over the supported masses."""
    out = 0.0
    for mass in np.linspace(*mass_range(params), 5):
        plant = PlantModel(block_diag(mass * np.eye(3), np.diag(params.top.inertia)), np.zeros((6, 6)),
                           _holding_stiffness(params, (np.zeros(3), _IDENTITY), mass * params.gravity))  # fmt: skip
        out = max(out, spectral_radius(sampled_loop(params, K, rot, plant, lead=lead)))
    return out
