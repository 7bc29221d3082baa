"""Python reference of the controller FMU: fmu/CONTROLLER.md, step by step.

The C FMU implements the same algorithm and is tested against this class to round-off, so
the code follows CONTROLLER.md's numbered steps literally. Translation: ``u_F = K x_a``
(eq. 20, state order of eq. 16) plus the gravity feed-forward; rotation: the quaternion PD
law eq. (22); leg forces ``f = J_T^{-T} [u_F; R_T u_tau]`` (eq. 10 with world-frame angular
columns, so the body torque is rotated to the world frame first). The resonant (eq. 14-15)
and integral states are advanced exactly over T with the error held; at a saturated sample
their inputs are dropped (conditional integration anti-windup).

Usage at each sample instant ``t_k = k T``::

    out = ctrl.sample(inputs)   # steps 1-8: outputs from the inputs at t_k
    ...                         # apply out.f over [t_k, t_k + T]
    ctrl.advance()              # the internal states to t_k + T
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from model import kinematics as kin
from model.parameters import StewartParameters
from model.signals import INPUTS, ControllerInputs

__all__ = ["QUATERNION_TOLERANCE", "ControllerInputError", "ControllerOutputs", "ReferenceController"]

QUATERNION_TOLERANCE = kin.UNIT_QUATERNION_TOLERANCE  # | |q| - 1 | accepted (and renormalised) at the inputs


class ControllerInputError(ValueError):
    """An input the controller cannot use; the message names the FMU variable and its value."""


@dataclass(frozen=True)
class ControllerOutputs:
    """f [N] leg forces, u_F [N] world force, u_tau [N m] body torque (after saturation scaling)."""

    f: np.ndarray
    u_F: np.ndarray
    u_tau: np.ndarray
    saturated: bool


def _validated(inputs: ControllerInputs) -> dict[str, np.ndarray]:
    """Step 1: finite values of the right size; quaternions renormalised within the tolerance."""
    out = {}
    for g in INPUTS:
        attr, name, size = g.attr, g.name, g.size
        try:
            x = np.asarray(getattr(inputs, attr), dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ControllerInputError(f"{name}: not a vector of numbers: {getattr(inputs, attr)!r}") from None
        if x.size != size:
            raise ControllerInputError(f"{name}: expected {size} values, got {x.size}: {x.tolist()}")
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise ControllerInputError(f"{name}[{bad[0] + 1}] = {x[bad[0]]} is not finite ({name} = {x.tolist()})")
        if g.quaternion:
            norm = float(np.linalg.norm(x))
            if abs(norm - 1.0) > QUATERNION_TOLERANCE:
                raise ControllerInputError(
                    f"{name} = {x.tolist()} has norm {norm:.6g}; a unit quaternion within {QUATERNION_TOLERANCE:g} is required"
                )
            x = x / norm
        out[attr] = x
    return out


class ReferenceController:
    """The decoupled controller at the sample period T (CONTROLLER.md).

    ``state`` (15,) = ``[xr_x (2), xh_x (2), xr_y, xh_y, xr_z, xh_z, xi (3)]``: resonant pairs at
    sigma_r and 2 sigma_r per axis, then the three integrators (x_a[6:] of eq. 16).
    ``K`` (3 x 21) defaults to :func:`fmu.design.gains.translation_gain`.
    """

    def __init__(self, params: StewartParameters, K: np.ndarray | None = None) -> None:
        if K is None:
            from fmu.design.gains import translation_gain

            K = translation_gain(params)
        K = np.asarray(K, dtype=float)
        if K.shape != (3, 21) or not np.all(np.isfinite(K)):
            raise ControllerInputError(f"K: expected a finite 3 x 21 gain, got shape {K.shape}")
        self.params = params
        self.K = K
        c = params.controller
        self.T = c.sample_period
        self._gff = np.array([0.0, 0.0, params.top.mass * params.gravity]) if c.gravity_feedforward else np.zeros(3)
        self._resonators = [self._exact_resonator(h * params.sigma_r, self.T) for h in (1, 2)]
        self.state = np.zeros(15)
        self._e: np.ndarray | None = None
        self._saturated = False

    @staticmethod
    def _exact_resonator(w: float, T: float) -> tuple[np.ndarray, np.ndarray]:
        """Transition and held-input column of x'' = -w^2 x + e over T (eq. 14-15, exact)."""
        c, s = math.cos(w * T), math.sin(w * T)
        return np.array([[c, s / w], [-w * s, c]]), np.array([(1.0 - c) / w**2, s / w])

    def reset(self) -> None:
        """Back to zero internal states; the next call must be :meth:`sample`."""
        self.state = np.zeros(15)
        self._e = None
        self._saturated = False

    def sample(self, inputs: ControllerInputs) -> ControllerOutputs:
        """Steps 1-8 of CONTROLLER.md at a sample instant."""
        x = _validated(inputs)
        p, q, v, omega = x["top_p"], x["top_q"], x["top_v"], x["top_omega"]
        e = x["ref_p"] - p  # step 2
        x_a = np.concatenate([p - x["ref_p"], v, self.state])  # step 3
        u_F = self.K @ x_a + self._gff  # step 4
        sgn = 1.0 if q[0] >= 0.0 else -1.0
        c = self.params.controller
        rot = c.configurations["paper"].rotation
        u_tau = -rot.k1 * sgn * q[1:] - rot.k2 * omega  # step 5, eq. (22)
        J = self._checked_jacobian(p, q, x["base_p"], x["base_q"])  # step 6
        f = np.linalg.solve(J.T, np.concatenate([u_F, kin.quat_to_rot(q) @ u_tau]))  # step 7
        s = float(np.max(np.abs(f))) / self.params.legs.force_limit  # step 8
        saturated = s > 1.0
        if saturated:
            f, u_F, u_tau = f / s, u_F / s, u_tau / s
        self._e, self._saturated = e, saturated
        return ControllerOutputs(f=f, u_F=u_F, u_tau=u_tau, saturated=saturated)

    def _checked_jacobian(self, p: np.ndarray, q: np.ndarray, p_B: np.ndarray, q_B: np.ndarray) -> np.ndarray:
        J = kin.top_jacobian(self.params, p, q, p_B, q_B)
        try:
            cond = float(np.linalg.norm(J, 1) * np.linalg.norm(np.linalg.inv(J), 1))
        except np.linalg.LinAlgError:
            cond = math.inf
        cond_max = self.params.controller.jacobian_cond_max
        if not (math.isfinite(cond) and cond <= cond_max):
            raise ControllerInputError(
                f"J_T is singular or ill-conditioned at top.p = {p.tolist()}, top.q = {q.tolist()}, base.p = {p_B.tolist()}, "
                f"base.q = {q_B.tolist()}: 1-norm condition number {cond:.4g} > cond_max = {cond_max:g}"
            )
        return J

    def advance(self) -> None:
        """One T of the state update with the last sample's error held (anti-windup: inputs dropped if saturated)."""
        if self._e is None:
            raise RuntimeError("advance() needs a sample() at the current instant first")
        gain = 0.0 if self._saturated else 1.0
        for j in range(3):
            for h, (Phi, B) in enumerate(self._resonators):
                k = 4 * j + 2 * h
                self.state[k : k + 2] = Phi @ self.state[k : k + 2] + gain * B * self._e[j]
            self.state[12 + j] += gain * self.T * self._e[j]
