"""The paper's rigid-body reference plant, eq. (3): one rigid top, massless legs.

The legs only transmit their forces: the wrench on the top is ``J_T^T f`` (eq. 4) with
the world-frame angular columns of :mod:`model.kinematics`, so its angular part is a
world torque about the top centre and the body torque is ``R_T^T`` of it. With a
payload the top's centre of mass moves off the centre; the Newton-Euler equations are
then written about the centre (they reduce to eq. 3 when the offset is zero).

Eq. (3) has no actuator dynamics, so neither has this plant: ``params.legs.damping`` is
ignored here (the legs' viscous damping is leg dynamics, modelled by the multibody plant).
This keeps the paper's premise (DESIGN.md): the controller's ``J_T^-T`` uses the same pose,
so the waves reach the top only through the zero-order hold.
"""

from __future__ import annotations

import numpy as np

from model import end_stops
from model import kinematics as kin
from model.base_motion import BaseKinematics, BaseMotion, PaperWaves
from model.parameters import StewartParameters
from model.payload import top_with_payload
from model.plant import EndStopMonitor, PlantInputError, check_forces, check_step, split_step
from model.scale import jacobian_condition
from model.signals import PlantOutputs

__all__ = ["DEFAULT_SUBSTEP", "RigidPlant"]

DEFAULT_SUBSTEP = 1e-2
"""[s] default RK4 substep. With the forces held and no leg damping the equations are not stiff: closed loop with the
reference controller over 4 s of waves, 10 ms stays within 5e-10 m and 1.5e-7 (quaternion) of a 0.25 ms run."""


class _Node:
    """What the equations need at one instant, independent of the top's state: base anchors, top inertia."""

    __slots__ = ("a_B", "base", "com", "inertia", "inertia_com_inv", "mass")

    def __init__(self, params: StewartParameters, base: BaseKinematics, t: float) -> None:
        self.base = base
        self.a_B = params.base_anchors @ base.R.T  # world base anchors relative to p_B
        body = top_with_payload(params, t)
        self.mass, self.com, self.inertia = body.mass, body.com, body.inertia
        Sc = kin.skew(body.com)
        # the inertia about the centre of mass (eq. 3 about the centre, block-eliminated: see RigidPlant.accelerations)
        self.inertia_com_inv = np.linalg.inv(body.inertia + body.mass * Sc @ Sc)


def _quat_rate(q: np.ndarray, omega_body: np.ndarray) -> np.ndarray:
    """Eq. (2): dq/dt = 1/2 [-eps^T; eta I + S(eps)] omega (plain floats: a dozen numpy calls cost more here)."""
    e0, e1, e2, e3 = q.tolist()
    w1, w2, w3 = omega_body.tolist()
    return np.array(
        (
            -0.5 * (e1 * w1 + e2 * w2 + e3 * w3),
            0.5 * (e0 * w1 + e2 * w3 - e3 * w2),
            0.5 * (e0 * w2 + e3 * w1 - e1 * w3),
            0.5 * (e0 * w3 + e1 * w2 - e2 * w1),
        )
    )


class RigidPlant:
    """Eq. (3) plant with the :class:`model.plant.Plant` interface.

    State: top position p and world velocity v of the top centre, scalar-first q, body
    angular velocity omega. Integrated by classical RK4 over ``substep`` [s] with the
    leg forces held; the quaternion is renormalised after each substep. ``end_stops``: a leg
    that passes its stroke is stopped there, inelastically (:mod:`model.end_stops`); with False
    the stops are only counted (free flight of the top, for tests of the equations alone).
    """

    def __init__(
        self,
        params: StewartParameters,
        base_motion: BaseMotion | None = None,
        substep: float = DEFAULT_SUBSTEP,
        t0: float = 0.0,
        *,
        end_stops: bool = True,
    ) -> None:
        self.params = params
        self.end_stops = end_stops
        self.base_motion = base_motion if base_motion is not None else PaperWaves(sigma_p=params.sigma_p)
        self.substep = check_step(substep)
        self._start = float(t0)
        self._g = np.array([0.0, 0.0, -params.gravity])
        self.reset()

    def reset(self) -> None:
        """Back to the constructed state: t0, the top at its home pose carried by the base, the legs free, no end-stop entries."""
        self.t = self._start
        base = self.base_motion(self.t)
        R_B = base.R
        self.p = base.p + R_B @ np.asarray(self.params.home_position)
        self.q = kin.rot_to_quat(R_B)
        self.v = base.v + kin.cross(base.omega, R_B @ np.asarray(self.params.home_position))
        self.omega = R_B.T @ base.omega
        self._locked: np.ndarray | None = None
        self._forces = np.zeros(6)
        self._stops = EndStopMonitor(self.params)
        self._nodes: dict[float, _Node] = {}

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
        n, h = split_step(H, self.substep)
        t_end = self.t + H
        if self._locked is not None:
            self.t = t_end
            self._follow_locked_legs()
            n = 0
        for k in range(n):
            self._rk4(h)
            self.t = t_end if k == n - 1 else self.t + h
            lengths = self._leg_lengths()
            if self.end_stops and end_stops.any_beyond(lengths, self.params):
                lengths = self._stop_legs(lengths)
            self._stops.update(lengths)

    def outputs(self) -> PlantOutputs:
        base = self._node(self.t).base
        J = kin.jacobian(self.params, self.p, self.q, base.p, base.q)
        R = kin.quat_to_rot(self.q)
        rates = J @ np.concatenate([self.v, R @ self.omega, base.v, base.omega])
        body = top_with_payload(self.params, self.t)
        com_w = self.p + R @ body.com
        v_com = self.v + kin.cross(R @ self.omega, R @ body.com)
        energy = (
            0.5 * body.mass * v_com @ v_com
            + 0.5 * self.omega @ (body.inertia - body.mass * kin.skew(body.com).T @ kin.skew(body.com)) @ self.omega
            - body.mass * self._g @ com_w
        )
        return PlantOutputs(
            t=self.t,
            top_p=self.p.copy(),
            top_q=self.q.copy(),
            top_v=self.v.copy(),
            top_omega=self.omega.copy(),
            base_p=base.p,
            base_q=base.q,
            base_v=base.v,
            base_omega=base.R.T @ base.omega,
            base_a=base.a,
            base_omega_dot=base.R.T @ base.alpha,
            leg_lengths=self._leg_lengths(),
            leg_rates=rates,
            closure_residual=0.0,
            deck_wrench=J[:, 6:].T @ self._forces,
            energy=float(energy),
            jacobian_cond=jacobian_condition(J[:, :6], self.params),
            end_stop=self._stops.active.copy(),
            end_stop_hits=self._stops.hits,
        )

    # ---- dynamics -------------------------------------------------------------------
    def accelerations(
        self, t: float, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray, forces: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (3) about the top centre: (world acceleration of the centre, body angular acceleration).

        With M the mass, c the centre of mass (body frame), I_O the inertia about the centre, F and tau the world force
        and body torque about the centre (legs, gravity), the Newton-Euler equations about the centre are

            M a - M R S(c) dw = F - M R (w x (w x c)),    M S(c) R^T a + I_O dw = tau - w x I_O w.

        Eliminating ``b = R^T a`` from the first gives ``(I_O + M S(c)^2) dw = tau - w x I_O w - c x r1`` with
        ``r1 = R^T F - M w x (w x c)``, the inertia about the centre of mass, then ``a = R (r1 / M + c x dw)``.
        """
        node = self._node(t)
        return self._accelerations(
            node,
            np.asarray(p, dtype=float),
            kin.quat_to_rot(q),
            np.asarray(v, dtype=float),
            np.asarray(omega, dtype=float),
            np.asarray(forces, dtype=float),
        )

    def _accelerations(
        self, node: _Node, p: np.ndarray, R: np.ndarray, v: np.ndarray, omega: np.ndarray, forces: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        base = node.base
        a_T = self.params.top_anchors @ R.T  # world top anchors relative to p
        n, J_w = kin.leg_directions(a_T, a_T + (p - base.p) - node.a_B)  # J_T's rows from the legs of eq. (5)
        f = forces
        M, c, I_O = node.mass, node.com, node.inertia
        Mg = M * self._g
        F = f @ n + Mg  # J_T^T f: world force ...
        tau = (f @ J_w + kin.cross(R @ c, Mg)) @ R  # ... and torque about the centre, in the body frame
        r1 = F @ R - M * kin.cross(omega, kin.cross(omega, c))
        dw = node.inertia_com_inv @ (tau - kin.cross(omega, I_O @ omega) - kin.cross(c, r1))
        return R @ (r1 / M + kin.cross(c, dw)), dw

    def _node(self, t: float) -> _Node:
        """Base motion and top inertia at t, cached: RK4 evaluates each instant more than once (t + h is the next t)."""
        node = self._nodes.get(t)
        if node is None:
            if len(self._nodes) > 8:
                self._nodes.clear()
            node = self._nodes[t] = _Node(self.params, self.base_motion(t), t)
        return node

    def _deriv(self, t: float, y: np.ndarray) -> np.ndarray:
        p, q, v, w = y[:3], y[3:7], y[7:10], y[10:]
        a, dw = self._accelerations(self._node(t), p, kin.quat_to_rot(q), v, w, self._forces)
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

    def _stop_legs(self, lengths: np.ndarray) -> np.ndarray:
        """Put the legs past their stop back on it (:mod:`model.end_stops`): the nearest top pose with those legs at their
        stop, then the inelastic impulse in the top's kinetic metric; returns the new leg lengths.

        Velocity coordinates x = (world v of the centre, body omega): the centre of mass moves at ``v - R S(c) omega``, so
        the kinetic energy is ``1/2 x^T (m B^T B + diag(0, I_c)) x`` with ``B = [1, -R S(c)]``, I_c the inertia about the
        centre of mass; the leg rates are ``J_T [v; R omega] + J_B twist_B`` (eq. 4's Jacobian).
        """
        base = self._node(self.t).base
        self.p, self.q = end_stops.stopped_pose(self.params, lengths, self.p, self.q, base.p, base.q)
        R = kin.quat_to_rot(self.q)
        body = top_with_payload(self.params, self.t)
        S = kin.skew(body.com)
        B = np.hstack([np.eye(3), -R @ S])
        M = body.mass * B.T @ B
        M[3:, 3:] += body.inertia + body.mass * S @ S
        J = kin.jacobian(self.params, self.p, self.q, base.p, base.q)
        D = np.hstack([J[:, :3], J[:, 3:6] @ R])
        d0 = J[:, 6:] @ np.concatenate([base.v, base.omega])
        x, _ = end_stops.inelastic_impulse(M, None, D, d0, np.concatenate([self.v, self.omega]), self._leg_lengths(), self.params)
        self.v, self.omega = x[:3], x[3:]
        return self._leg_lengths()

    def _follow_locked_legs(self) -> None:
        """Locked legs: the top pose is forward kinematics, its twist -J_T^-1 J_B twist_B."""
        if self._locked is None:
            raise RuntimeError("_follow_locked_legs: the legs are not locked")
        base = self.base_motion(self.t)
        self.p, self.q = kin.forward_kinematics(self.params, self._locked, base.p, base.q, guess=(self.p, self.q))
        J = kin.jacobian(self.params, self.p, self.q, base.p, base.q)
        twist = np.linalg.solve(J[:, :6], -J[:, 6:] @ np.concatenate([base.v, base.omega]))
        self.v = twist[:3]
        self.omega = kin.quat_to_rot(self.q).T @ twist[3:]

    def _leg_lengths(self) -> np.ndarray:
        base = self._node(self.t).base
        return kin.leg_lengths(self.params, self.p, self.q, base.p, base.q)
