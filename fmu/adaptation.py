"""The feed-forward's leg estimates adapted online (fmu/CONTROLLER.md, step 14); the C twin is ``fmu/c/adaptation.c``.

Steps 7b-7d are linear in the legs' estimates. With ``Phi_0`` the wrench (world, about the top centre) of step 7b's damping
feed-forward at the design ``ff.damping`` and ``Phi_1`` that of steps 7c-7d at the design masses and inertias (the cylinder's
and the piston's together: the deck's motion cannot tell them apart, their regressors correlate to -0.99995 on eq. 25),
the plant's legs need ``sum_k rho*_k Phi_k`` besides constants, ``rho*_k`` the plant's value over the design's. Whatever the
feed-forward misses the feedback carries, so the wrench the legs were asked for, ``Z = W_fb + sum_k (Phi_k + dr_k (Phi_k -
Phi_k,0))`` (``W_fb = [u_F; R_T u_tau]``, ``Phi_k,0`` the regressor at the first sample), is a measurement of it, and a
normalised gradient on the prediction error of the high-passed signals estimates ``rho_k = 1 + dr_k``:

    eps = HP(Z) - sum_k rho_k Psi_k,   Psi_k = HP(Phi_k),   dr_k' = gamma Psi_k . eps / (P_k + F^2),

``HP`` two first-order high-passes in cascade at ``adapt.cutoff`` (a ramp, e.g. a payload coming in, leaves nothing),
``P_k`` the low-passed ``|Psi_k|^2``, ``F = adapt.min_excitation`` (the deck still: no adaptation), each element of ``eps``
bounded by ``max_ratio sqrt(sum_k P_k) + F`` (what the legs at the largest estimates could explain), ``dr_k`` projected onto
``[min_ratio - 1, max_ratio - 1]``; torques are divided by the anchors' lever so that every element is a force. The
correction the controller adds is ``sum_k dr_k (Phi_k - Phi_k,0)``: the legs' weight at the start pose stays the design
feed-forward's (its constant is the integrators', as any load's), so an estimate on the move does not shift the top.

Forward Euler at T in the C code's order (the filters, then the power, then the step; no step at a saturated sample nor
while the workspace governor rides, when the top moves with the deck and its own inertia is in ``Z``).
With ``dr = 0`` (``adapt.gain = 0``, or before the deck moves) the correction is skipped: the design feed-forward bit for
bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from model.parameters import FeedForwardAdaptation

__all__ = ["ADAPTED", "EstimateAdaptation"]

ADAPTED = 2
"""the adapted estimates: the damping; the legs' masses and inertias together."""


def _zeros() -> np.ndarray:
    return np.zeros((ADAPTED + 1, 6, 2))


@dataclass
class EstimateAdaptation:
    """The adaptation's state and its update over ``T`` [s] with the settings ``settings``."""

    T: float
    settings: FeedForwardAdaptation
    dr: np.ndarray = field(default_factory=lambda: np.zeros(ADAPTED))
    lp: np.ndarray = field(default_factory=_zeros)
    power: np.ndarray = field(default_factory=lambda: np.zeros(ADAPTED))
    phi0: np.ndarray = field(default_factory=lambda: np.zeros((ADAPTED, 6)))
    primed: bool = False

    def reset(self) -> None:
        """The design estimates, the filters empty."""
        self.dr, self.lp, self.power = np.zeros(ADAPTED), _zeros(), np.zeros(ADAPTED)
        self.phi0, self.primed = np.zeros((ADAPTED, 6)), False

    def correction(self, phi: np.ndarray, lever: float) -> np.ndarray | None:
        """``sum_k dr_k (Phi_k - Phi_k,0)`` (6,) as a wrench [N, N m] for this sample's regressor ``phi`` (2 x 6, torques over
        ``lever``), or ``None`` while every ``dr_k`` is 0 (the design feed-forward, bit for bit)."""
        if not self.primed or not np.any(self.dr != 0.0):
            return None
        W = np.zeros(6)
        for j in range(6):  # in the C code's order, so the sums round alike
            s = 0.0
            for k in range(ADAPTED):
                s += float(self.dr[k]) * (float(phi[k, j]) - float(self.phi0[k, j]))
            W[j] = s * lever if j >= 3 else s
        return W

    def advance(self, phi: np.ndarray, fb: np.ndarray, hold: bool) -> None:
        """One period from this sample's regressor ``phi`` (2 x 6) and feedback wrench ``fb`` (6,), torques over the lever;
        ``hold``: no step (a saturated sample, or the workspace governor riding: the top then moves with the deck)."""
        s = self.settings
        if not s.enabled:
            return
        a, floor = s.cutoff * self.T, s.min_excitation * s.min_excitation
        dr = [float(x) for x in self.dr]
        Z = np.zeros(6)
        for j in range(6):
            z = float(fb[j])
            for k in range(ADAPTED):
                z += float(phi[k, j]) + dr[k] * (float(phi[k, j]) - float(self.phi0[k, j]))
            Z[j] = z
        if not self.primed:
            self.lp[ADAPTED, :, 0] = Z
            self.lp[:ADAPTED, :, 0] = phi
            self.phi0 = np.array(phi, dtype=float)
            self.primed = True
            return
        E = np.array([self._high_pass(ADAPTED, j, float(Z[j]), a) for j in range(6)])
        psi = np.zeros((ADAPTED, 6))
        bound = 0.0
        for k in range(ADAPTED):
            power = 0.0
            for j in range(6):
                psi[k, j] = self._high_pass(k, j, float(phi[k, j]), a)
                power += psi[k, j] * psi[k, j]
            self.power[k] += a * (power - self.power[k])
            bound += float(self.power[k])
        bound = s.max_ratio * float(np.sqrt(bound)) + s.min_excitation
        for j in range(6):
            eps = float(E[j])
            for k in range(ADAPTED):
                eps -= (1.0 + dr[k]) * psi[k, j]
            E[j] = min(max(eps, -bound), bound)
        if hold:
            return
        for k in range(ADAPTED):
            corr = 0.0
            for j in range(6):
                corr += psi[k, j] * E[j]
            step = dr[k] + s.gain * self.T * corr / (float(self.power[k]) + floor)
            self.dr[k] = min(max(step, s.min_ratio - 1.0), s.max_ratio - 1.0)

    def _high_pass(self, k: int, j: int, x: float, a: float) -> float:
        lp = self.lp[k, j]
        h1 = x - float(lp[0])
        lp[0] += a * h1
        h2 = h1 - float(lp[1])
        lp[1] += a * h2
        return h2
