"""The rotation controller designed on the mechanism: per-axis PD plus resonators, by pole placement.

Eq. (22) alone is a PD law on the bare top's inertia I_m. On the mechanism the legs make the top
about 25 times heavier in rotation and the actuators' damping drags it with the deck; the deck's
rotation is periodic at known multiples of sigma_r (eq. 25), so, as the translation already does,
the rotation gets an internal model of those frequencies (fmu/CONTROLLER.md, steps 5 and 9):

    u_tau_j = -k1_j sgn(eta) eps_j - k2_j omega_j + K_rot[j] x_rot,j,
    x_rot,j'' = -(r_h sigma_r)^2 x_rot,j + e_rot,j    for each ratio r_h,   e_rot = -sgn(eta) eps.

Each axis j is designed alone on ``I_j theta'' = u - d_j theta'`` (``eps ~ theta / 2``), where I_j
is the top's I_m plus the legs' effective inertia at home (:func:`legs_effective_inertia`, the
payload is a point mass at the centre and adds none) and d_j the actuators' rotational damping
(:func:`leg_damping_matrix`), sampled with ZOH at T with the resonators advanced exactly with the
error held, exactly as the FMU runs them. The closed-loop poles are placed (``scipy.signal.place_poles``):
the PD pair at ``natural_frequency`` with ``damping_ratio``, each resonator pair at its own frequency
with the decay rate ``resonator_decay``. Pole placement, not an LMI, because the axis model is single
input and the uncertainty (payload, damping, leg masses, delay) is checked afterwards on the whole
six-axis loop (:mod:`fmu.design.loop_check`), which is what decides whether the gains ship.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.signal import place_poles

from fmu.design.effective_inertia import leg_damping_matrix, legs_effective_inertia
from fmu.frequency import scheduled_gains
from model.parameters import RotationDesign, StewartParameters

__all__ = ["SCHEDULE_NODES", "RotationGains", "axis_model", "design_rotation", "mechanism_axes", "resonator_chain"]

SCHEDULE_NODES = 8
"""Most nodes of the resonator gains' schedule over the deck frequency (the C code's ``CONTROLLER_SCHEDULE``)."""


@dataclass(frozen=True)
class RotationGains:
    """Per-axis gains of the rotation law (x, y, z).

    ``k1`` [N m] on sgn(eta) eps, ``k2`` [N m s] on the body rate, ``K_res`` 3 x 2n [N m, N m s per
    resonator state] on the resonator states ordered (x, x') per ratio, ``ratios`` the resonator
    frequencies in multiples of sigma_r (empty: eq. 22 alone). ``schedule_ratios`` and ``schedule_K`` (nodes x 3 x 2n):
    the resonator gains designed at each of those multiples of sigma_r, which the resonators use, interpolated, while they
    follow the deck frequency (:mod:`fmu.design.rotation_schedule`; none: ``K_res`` at every frequency).
    """

    k1: np.ndarray
    k2: np.ndarray
    K_res: np.ndarray
    ratios: tuple[float, ...]
    schedule_ratios: tuple[float, ...] = ()
    schedule_K: np.ndarray | None = None

    @property
    def internal_model(self) -> bool:
        return bool(self.ratios)

    def at(self, ratio: float) -> RotationGains:
        """These gains with the resonators' at ``ratio`` sigma_r as the FMU interpolates them (``K_res`` unscheduled)."""
        if self.schedule_K is None or not self.schedule_ratios:
            return self
        return RotationGains(self.k1, self.k2, scheduled_gains(self.schedule_ratios, self.schedule_K, ratio), self.ratios)


def resonator_chain(omegas: list[float] | tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the resonators ``x'' = -w^2 x + e`` for each w, states (x, x') per w (eq. 14-15)."""
    n = 2 * len(omegas)
    A, B = np.zeros((n, n)), np.zeros((n, 1))
    for i, w in enumerate(omegas):
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[0.0, 1.0], [-(w**2), 0.0]]
        B[2 * i + 1, 0] = 1.0
    return A, B


def zoh(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation with the input held over T: (expm(A T), int_0^T expm(A s) ds B)."""
    n, m = B.shape
    E = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * T)
    return E[:n, :n], E[:n, n:]


def axis_model(inertia: float, damping: float, T: float, omegas: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Sampled model of one axis: state ``[theta, omega, x_rot]``, input the torque held over T.

    ``inertia`` [kg m^2], ``damping`` [N m s]; the resonators take ``e = -theta / 2`` held over T.
    """
    Phi_p, Gam_p = zoh(np.array([[0.0, 1.0], [0.0, -damping / inertia]]), np.array([[0.0], [1.0 / inertia]]), T)
    Phi_r, Gam_r = zoh(*resonator_chain(omegas), T)
    nr = Phi_r.shape[0]
    Phi = np.zeros((2 + nr, 2 + nr))
    Phi[:2, :2] = Phi_p
    Phi[2:, 2:] = Phi_r
    Phi[2:, :1] = -0.5 * Gam_r
    return Phi, np.vstack([Gam_p, np.zeros((nr, 1))])


def mechanism_axes(params: StewartParameters) -> tuple[np.ndarray, np.ndarray]:
    """[kg m^2], [N m s] per axis: I_m plus the legs' effective inertia, and the actuators' rotational damping, at home."""
    legs = legs_effective_inertia(params).matrix
    inertia = np.asarray(params.top.inertia, dtype=float) + np.diag(legs[3:, 3:])
    return inertia, np.diag(leg_damping_matrix(params)[3:, 3:]).copy()


def _poles(spec: RotationDesign, omegas: tuple[float, ...], T: float) -> np.ndarray:
    wn, zeta = spec.natural_frequency, spec.damping_ratio
    s = [complex(-zeta * wn, wn * np.sqrt(1.0 - zeta**2))] + [complex(-spec.resonator_decay, w) for w in omegas]
    s += [x.conjugate() for x in s]
    return np.exp(np.array(s) * T)


def design_rotation(params: StewartParameters, spec: RotationDesign) -> RotationGains:
    """Per-axis gains placing each axis' sampled closed-loop poles as ``spec`` says (module docstring)."""
    T = params.controller.sample_period
    omegas = tuple(r * params.sigma_r for r in spec.ratios)
    inertia, damping = mechanism_axes(params)
    k1, k2, K_res = np.empty(3), np.empty(3), np.empty((3, 2 * len(omegas)))
    for j in range(3):
        Phi, Gam = axis_model(float(inertia[j]), float(damping[j]), T, omegas)
        G = place_poles(Phi, Gam, _poles(spec, omegas, T)).gain_matrix[0]  # u = -G z
        k1[j], k2[j], K_res[j] = 2.0 * G[0], G[1], -G[2:]  # theta = 2 eps
    return RotationGains(k1, k2, K_res, tuple(spec.ratios))
