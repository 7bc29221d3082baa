"""The paper's rigid-body reference plant, eq. (3): one rigid top, massless legs.

The legs only transmit their forces: the wrench on the top is ``J_T^T f`` (eq. 4) with
the world-frame angular columns of :mod:`model.kinematics`, so its angular part is a
world torque about the top centre and the body torque is ``R_T^T`` of it. With a
payload the top's centre of mass moves off the centre; the Newton-Euler equations are
then written about the centre (they reduce to eq. 3 when the offset is zero). Viscous
leg damping ``-c dl/dt`` acts along each leg like the actuator force.
"""

from __future__ import annotations

import numpy as np

from model import kinematics as kin
from model.base_motion import BaseMotion, PaperWaves
from model.parameters import StewartParameters
from model.payload import top_with_payload
from model.plant import EndStopMonitor, PlantInputError, PlantOutputs, check_forces, check_step

__all__ = ["RigidPlant"]


def _quat_rate(q: np.ndarray, omega_body: np.ndarray) -> np.ndarray:
    """Eq. (2): dq/dt = 1/2 [-eps^T; eta I + S(eps)] omega."""
    eta, eps = q[0], q[1:]
    return 0.5 * np.concatenate([[-eps @ omega_body], eta * omega_body + kin.cross(eps, omega_body)])


class RigidPlant:
    """Eq. (3) plant with the :class:`model.plant.Plant` interface.

    State: top position p and world velocity v of the top centre, scalar-first q, body
    angular velocity omega. Integrated by classical RK4 over ``substep`` [s] with the
    leg forces held; the quaternion is renormalised after each substep.
    """

    def __init__(self, params: StewartParameters, base_motion: BaseMotion | None = None, substep: float = 1e-3, t0: float = 0.0) -> None:
        self.params = params
        self.base_motion = base_motion if base_motion is not None else PaperWaves(sigma_p=params.sigma_p)
        self.substep = check_step(substep)
        self.t = float(t0)
        base = self.base_motion(self.t)
        R_B = base.R
        self.p = base.p + R_B @ np.asarray(params.home_position)
        self.q = kin.rot_to_quat(R_B)
        self.v = base.v + kin.cross(base.omega, R_B @ np.asarray(params.home_position))
        self.omega = R_B.T @ base.omega
        self._g = np.array([0.0, 0.0, -params.gravity])
        self._locked: np.ndarray | None = None
        self._forces = np.zeros(6)
        self._stops = EndStopMonitor(params)

    # ---- Plant interface ------------------------------------------------------------
    def lock_legs(self, lengths: np.ndarray | None) -> None:
        """Hold the legs at ``lengths`` (the uncontrolled baseline), or release them with None."""
        if lengths is None:
            self._locked = None
            return
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape != (6,) or not np.all(np.isfinite(lengths)):
            raise PlantInputError(f"lengths: expected 6 finite leg lengths, got {lengths}")
        self._locked = lengths.copy()
        self._follow_locked_legs()

    def step(self, forces: np.ndarray, H: float) -> None:
        """Integrate [t, t + H] with the leg forces held (ignored while the legs are locked)."""
        self._forces = check_forces(forces)
        H = check_step(H)
        n = max(1, int(np.ceil(H / self.substep - 1e-9)))
        h = H / n
        t_end = self.t + H
        if self._locked is not None:
            self.t = t_end
            self._follow_locked_legs()
            n = 0
        for k in range(n):
            self._rk4(h)
            self.t = t_end if k == n - 1 else self.t + h
            self._stops.update(self._leg_lengths())

    def outputs(self) -> PlantOutputs:
        base = self.base_motion(self.t)
        J = kin.jacobian(self.params, self.p, self.q, base.p, base.q)
        R = kin.quat_to_rot(self.q)
        rates = J @ np.concatenate([self.v, R @ self.omega, base.v, base.omega])
        f_eff = self._forces - self.params.legs.damping * rates
        body = top_with_payload(self.params, self.t)
        com_w = self.p + R @ body.com
        v_com = self.v + kin.cross(R @ self.omega, R @ body.com)
        energy = 0.5 * body.mass * v_com @ v_com + 0.5 * self.omega @ (
            body.inertia - body.mass * kin.skew(body.com).T @ kin.skew(body.com)) @ self.omega - body.mass * self._g @ com_w
        return PlantOutputs(
            t=self.t,
            top_p=self.p.copy(),
            top_q=self.q.copy(),
            top_v=self.v.copy(),
            top_omega=self.omega.copy(),
            base_p=base.p,
            base_q=base.q,
            leg_lengths=self._leg_lengths(),
            leg_rates=rates,
            closure_residual=0.0,
            deck_wrench=J[:, 6:].T @ f_eff,
            energy=float(energy),
            jacobian_cond=float(np.linalg.cond(J[:, :6])),
            end_stop=self._stops.active.copy(),
            end_stop_hits=self._stops.hits,
        )

    # ---- dynamics -------------------------------------------------------------------
    def accelerations(
        self, t: float, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray, forces: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (3) about the top centre: (world acceleration of the centre, body angular acceleration)."""
        base = self.base_motion(t)
        J = kin.jacobian(self.params, p, q, base.p, base.q)
        R = kin.quat_to_rot(q)
        rates = J @ np.concatenate([v, R @ omega, base.v, base.omega])
        wrench = J[:, :6].T @ (forces - self.params.legs.damping * rates)
        body = top_with_payload(self.params, t)
        M, c, I_O = body.mass, body.com, body.inertia
        F = wrench[:3] + M * self._g
        tau = R.T @ wrench[3:] + kin.cross(c, R.T @ (M * self._g))
        Sc = kin.skew(c)
        A = np.block([[M * np.eye(3), -M * R @ Sc], [M * Sc @ R.T, I_O]])
        rhs = np.concatenate([F - M * R @ kin.cross(omega, kin.cross(omega, c)), tau - kin.cross(omega, I_O @ omega)])
        acc = np.linalg.solve(A, rhs)
        return acc[:3], acc[3:]

    def _deriv(self, t: float, y: np.ndarray) -> np.ndarray:
        p, q, v, w = y[:3], y[3:7], y[7:10], y[10:]
        a, dw = self.accelerations(t, p, q, v, w, self._forces)
        return np.concatenate([v, _quat_rate(q, w), a, dw])

    def _rk4(self, h: float) -> None:
        y = np.concatenate([self.p, self.q, self.v, self.omega])
        t = self.t
        k1 = self._deriv(t, y)
        k2 = self._deriv(t + h / 2, y + h / 2 * k1)
        k3 = self._deriv(t + h / 2, y + h / 2 * k2)
        k4 = self._deriv(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.p, self.q, self.v, self.omega = y[:3], y[3:7] / np.linalg.norm(y[3:7]), y[7:10], y[10:]

    def _follow_locked_legs(self) -> None:
        """Locked legs: the top pose is forward kinematics, its twist -J_T^-1 J_B twist_B."""
        base = self.base_motion(self.t)
        self.p, self.q = kin.forward_kinematics(self.params, self._locked, base.p, base.q, guess=(self.p, self.q))
        J = kin.jacobian(self.params, self.p, self.q, base.p, base.q)
        twist = np.linalg.solve(J[:, :6], -J[:, 6:] @ np.concatenate([base.v, base.omega]))
        self.v = twist[:3]
        self.omega = kin.quat_to_rot(self.q).T @ twist[3:]

    def _leg_lengths(self) -> np.ndarray:
        base = self.base_motion(self.t)
        return kin.leg_lengths(self.params, self.p, self.q, base.p, base.q)
