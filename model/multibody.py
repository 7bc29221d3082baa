"""The closed-chain multibody plant: base, six U-P-S legs with mass, top, in Pinocchio.

Topology (built from :func:`model.urdf.urdf_string` of the plant's parameters, so the
URDF's closure convention is the one used here): the base is a free-flyer held to the
prescribed deck motion by a 6D constraint to the world; the top is a free-flyer; each leg
is a universal joint (two revolutes) at B_i, the cylinder, a prismatic joint along the leg
(the actuator: force f_i, viscous damping ``-c dl/dt``) and the piston, whose tip frame is
held on the top anchor T_i by a 3D point constraint. 6 + 18 constraint rows on 30 velocity
coordinates leave mobility 6.

Dynamics: ``pinocchio.constraintDynamics`` (exact KKT solve) gives the joint accelerations
and the constraint forces. The base's configuration and velocity are not integrated: they
are set from ``base_motion(t)`` before every evaluation and its 6D constraint imposes the
prescribed spatial acceleration (``contact_acceleration_desired``, no Baumgarte term), so the
base follows the deck exactly and the constraint force is the deck's reaction.

Drift control: Baumgarte stabilisation on the 18 closure rows,
``e'' + Kd e' + Kp e = 0`` with ``Kp = w^2``, ``Kd = 2 w`` (critically damped, ``w`` =
``baumgarte_rate``, by default ``BAUMGARTE_STEPS_RATE / substep`` so it stays inside the
integrator's stability region at any substep).

Integration: fixed-step Runge-Kutta on the Lie group (Munthe-Kaas form for the top
free-flyer: the stage increment ``u`` of the top obeys ``u' = Jexp6(u)^-1 v``; the other
coordinates are Euclidean). ``integrator`` is ``"rk4"`` (default), ``"rk2"`` (midpoint) or
``"euler"`` (semi-implicit). The default substep is chosen by ``python -m model.bench``.

Locked legs (the paper's uncontrolled baseline): :meth:`MultibodyPlant.lock_legs` first
re-assembles the mechanism with the requested leg lengths (forward kinematics, velocity
consistent with locked legs), then switches to a reduced model (``pin.buildReducedModel``
with the six prismatic joints frozen; pistons merge into cylinders), integrated the same way.
``lock_legs(None)`` returns to the full model at the current state.

Outputs (:class:`model.plant.PlantOutputs`): deck wrench = the mechanism's wrench on the
base (the base's own inertia and weight removed), world frame, torque about the base
origin; energy = kinetic + gravity potential of top, legs and payload (base excluded).
Pinocchio's ``[x, y, z, w]`` quaternions stay inside this module.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from model import kinematics as kin
from model.base_motion import BaseKinematics, BaseMotion, PaperWaves
from model.parameters import StewartParameters
from model.payload import payload_fraction, top_with_payload
from model.plant import EndStopMonitor, PlantInputError, PlantOutputs, check_forces, check_step
from model.urdf import closure_frame_pairs, urdf_string

__all__ = ["BAUMGARTE_STEPS_RATE", "DEFAULT_INTEGRATOR", "DEFAULT_SUBSTEP", "INTEGRATORS", "LegForceHook", "MultibodyPlant"]

DEFAULT_SUBSTEP = 1e-2
"""[s] default substep: RK4 at 10 ms tracks an RK4 0.5 ms reference to ~5e-9 m closed loop (``python -m model.bench --sweep``)."""
DEFAULT_INTEGRATOR = "rk4"
BAUMGARTE_STEPS_RATE = 0.2
"""default Baumgarte rate times substep: the closure error decays over ~5 substeps."""

LegForceHook = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""``hook(t, leg_lengths, leg_rates) -> extra leg forces [N]``, evaluated at every dynamics evaluation."""

# Butcher tableaux (a rows, b weights, c nodes) of the explicit methods offered
_TABLEAUX = {
    "rk4": ([[], [0.5], [0.0, 0.5], [0.0, 0.0, 1.0]], [1 / 6, 1 / 3, 1 / 3, 1 / 6], [0.0, 0.5, 0.5, 1.0]),
    "rk2": ([[], [0.5]], [0.0, 1.0], [0.0, 0.5]),
}
INTEGRATORS = ("rk4", "rk2", "euler")


def _xyzw(q_wxyz: np.ndarray) -> np.ndarray:
    return np.array([q_wxyz[1], q_wxyz[2], q_wxyz[3], q_wxyz[0]])


def _wxyz(q_xyzw: np.ndarray) -> np.ndarray:
    return np.array([q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]])


@dataclass
class _Joints:
    """Index maps of one Pinocchio model of the mechanism."""

    base: int
    top: int
    base_q: slice
    base_v: slice
    top_q: slice
    top_v: slice
    prismatic_v: np.ndarray  # velocity indices of the six actuators (empty when locked)
    prismatic_q: np.ndarray


class _BaseState:
    """The prescribed base at one instant in Pinocchio's terms (free-flyer q, body twist, spatial acceleration)."""

    __slots__ = ("R", "acceleration", "kin", "q", "v")

    def __init__(self, base: BaseKinematics) -> None:
        R = kin.quat_to_rot(base.q)
        Rt = R.T
        self.kin = base
        self.R = R
        self.q = np.empty(7)
        self.q[:3] = base.p
        self.q[3:6] = base.q[1:]
        self.q[6] = base.q[0]
        self.v = np.empty(6)
        self.v[:3] = Rt @ base.v
        self.v[3:] = Rt @ base.omega
        # the 6D LOCAL constraint prescribes the spatial acceleration in the base frame: (R^T (a - w x v), R^T alpha)
        acc = np.empty(6)
        acc[:3] = Rt @ (base.a - _cross3(base.omega, base.v))
        acc[3:] = Rt @ base.alpha
        self.acceleration = pin.Motion(acc)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (plain floats: several times faster than numpy's on one pair)."""
    a1, a2, a3 = float(a[0]), float(a[1]), float(a[2])
    b1, b2, b3 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1])


class _Mechanism:
    """A Pinocchio model of the mechanism with its constraints: the full one, or with the legs locked."""

    def __init__(self, model: pin.Model, params: StewartParameters, baumgarte: tuple[float, float]) -> None:
        model.gravity = pin.Motion(np.array([0.0, 0.0, -params.gravity, 0.0, 0.0, 0.0]))
        self.model = model
        self.data = model.createData()
        self.joints = self._index(model)
        base_inertia = model.inertias[self.joints.base]
        self.base_inertia = pin.Inertia(base_inertia)
        self.models = pin.StdVec_RigidConstraintModel()
        # the base's constraint is first: its force is lambda_c[:6]
        self.models.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, self.joints.base, pin.SE3.Identity(), 0,
                                                    pin.SE3.Identity(), pin.ReferenceFrame.LOCAL))
        corrector = pin.BaumgarteCorrectorParameters(*baumgarte)
        self.tip_frames, self.anchor_frames = [], []
        for tip, anchor in closure_frame_pairs():
            ft, fa = model.frames[model.getFrameId(tip)], model.frames[model.getFrameId(anchor)]
            self.tip_frames.append(model.getFrameId(tip))
            self.anchor_frames.append(model.getFrameId(anchor))
            cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, ft.parentJoint, ft.placement, fa.parentJoint, fa.placement,
                                          pin.ReferenceFrame.LOCAL)
            cm.setBaumgarteCorrectorParameters(corrector)
            self.models.append(cm)
        self.datas = pin.StdVec_RigidConstraintData()
        for cm in self.models:
            self.datas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.models, self.datas)
        self.settings = pin.ProximalSettings()  # defaults: mu = 0, one iteration = the exact KKT solve
        self._payload_k = None

    @staticmethod
    def _index(model: pin.Model) -> _Joints:
        def q_slice(j: int) -> slice:
            return slice(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])

        def v_slice(j: int) -> slice:
            return slice(model.idx_vs[j], model.idx_vs[j] + model.nvs[j])

        base, top = model.getJointId("base_joint"), model.getJointId("top_joint")
        prism = [model.getJointId(f"leg{i}_prismatic") for i in range(1, 7) if model.existJointName(f"leg{i}_prismatic")]
        return _Joints(base, top, q_slice(base), v_slice(base), q_slice(top), v_slice(top),
                       np.array([model.idx_vs[j] for j in prism], dtype=int), np.array([model.idx_qs[j] for j in prism], dtype=int))

    def set_payload(self, params: StewartParameters, t: float) -> None:
        """Top inertia with the payload share at t (eq. of model.payload); only rebuilt when the share changes."""
        k = payload_fraction(params, t) if params.payload.mass > 0 else 0.0
        if k == self._payload_k:
            return
        body = top_with_payload(params, t)
        S = kin.skew(body.com)
        self.model.inertias[self.joints.top] = pin.Inertia(body.mass, body.com, body.inertia + body.mass * S @ S)
        self._payload_k = k

    def set_base(self, q: np.ndarray, v: np.ndarray, base: _BaseState) -> None:
        """Write the prescribed base pose and body twist into (q, v); set its constraint's spatial acceleration."""
        q[self.joints.base_q] = base.q
        v[self.joints.base_v] = base.v
        self.datas[0].contact_acceleration_desired = base.acceleration

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations from the constrained dynamics; constraint forces left in ``data.lambda_c``."""
        return pin.constraintDynamics(self.model, self.data, q, v, tau, self.models, self.datas, self.settings)


class MultibodyPlant:
    """Closed-chain Pinocchio plant with the :class:`model.plant.Plant` interface.

    ``substep`` [s] is the fixed integration step inside a communication step; ``integrator``
    one of :data:`INTEGRATORS`; ``baumgarte_rate`` [rad/s] the closure drift-control rate
    (default ``BAUMGARTE_STEPS_RATE / substep``); ``leg_force_hook`` adds leg forces evaluated
    at every dynamics evaluation (e.g. a conservative leg spring), on top of the held forces.
    """

    def __init__(self, params: StewartParameters, base_motion: BaseMotion | None = None, substep: float = DEFAULT_SUBSTEP, t0: float = 0.0,
                 *, integrator: str = DEFAULT_INTEGRATOR, baumgarte_rate: float | None = None,
                 leg_force_hook: LegForceHook | None = None) -> None:
        self.params = params
        self.base_motion = base_motion if base_motion is not None else PaperWaves(sigma_p=params.sigma_p)
        self.substep = check_step(substep)
        if integrator not in INTEGRATORS:
            raise PlantInputError(f"integrator: expected one of {INTEGRATORS}, got {integrator!r}")
        self.integrator = integrator
        rate = BAUMGARTE_STEPS_RATE / self.substep if baumgarte_rate is None else baumgarte_rate
        if not (np.isfinite(rate) and rate >= 0):
            raise PlantInputError(f"baumgarte_rate: expected a non-negative finite rate [rad/s], got {baumgarte_rate!r}")
        self._baumgarte = (rate**2, 2.0 * rate)
        self.leg_force_hook = leg_force_hook
        self.t = float(t0)
        self._full = _Mechanism(pin.buildModelFromXML(urdf_string(params)), params, self._baumgarte)
        self._mech = self._full
        self._l0 = self._tip_offsets()
        model = self._full.model
        u1 = [model.getJointId(f"leg{i}_u1") for i in range(1, 7)]
        self._leg_origin = np.array([model.jointPlacements[j].translation for j in u1])  # B_i, base frame
        self._leg_rotation = np.array([model.jointPlacements[j].rotation for j in u1])  # leg frame in the base frame
        self._u_q = np.array([model.idx_qs[j] for j in u1])  # q of (u1, u2, prismatic) are consecutive
        self._damping = params.legs.damping
        self._forces = np.zeros(6)
        self._locked: np.ndarray | None = None
        self._keep_q = self._keep_v = None
        self._stops = EndStopMonitor(params)
        self._base_cache: dict[float, _BaseState] = {}
        base = self._base(self.t).kin
        p_T = base.p + base.R @ np.asarray(params.home_position)
        twist = self._carried_twist(base, p_T)
        self.q, self.v = self.assemble(base, p_T, base.q, twist[:3], base.R.T @ twist[3:])

    # ---- Plant interface ------------------------------------------------------------
    def step(self, forces: np.ndarray, H: float) -> None:
        """Integrate [t, t + H] with the leg forces held (ignored while the legs are locked)."""
        self._forces = check_forces(forces)
        H = check_step(H)
        n = max(1, int(np.ceil(H / self.substep - 1e-9)))
        h = H / n
        t_end = self.t + H
        q, v = self._active_state()
        for k in range(n):
            t1 = t_end if k == n - 1 else self.t + h
            q, v = self._substep(q, v, self.t, h, t1)
            self.t = t1
            if self._locked is None:
                self._stops.update(self._l0 + q[self._full.joints.prismatic_q])
        self._store_state(q, v)

    def lock_legs(self, lengths: np.ndarray | None) -> None:
        """Hold the legs at ``lengths`` [m] (re-assembling the mechanism there), or release them with None."""
        if lengths is None:
            self._locked = None
            self._mech = self._full
            return
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape != (6,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise PlantInputError(f"lengths: expected 6 positive finite leg lengths [m], got {lengths}")
        base = self._base(self.t).kin
        p_T, q_T = self.top_pose()
        try:
            p_T, q_T = kin.forward_kinematics(self.params, lengths, base.p, base.q, guess=(p_T, q_T))
        except kin.KinematicsError as exc:
            raise PlantInputError(f"lengths: cannot lock the legs at {np.round(lengths, 6).tolist()} m: {exc}") from None
        twist = self._carried_twist(base, p_T, q_T)
        self.q, self.v = self.assemble(base, p_T, q_T, twist[:3], kin.quat_to_rot(q_T).T @ twist[3:])
        j = self._full.joints
        reduced = pin.buildReducedModel(self._full.model, [self._full.model.getJointId(f"leg{i}_prismatic") for i in range(1, 7)], self.q)
        self._mech = _Mechanism(reduced, self.params, self._baumgarte)
        self._keep_q = np.setdiff1d(np.arange(self._full.model.nq), j.prismatic_q)
        self._keep_v = np.setdiff1d(np.arange(self._full.model.nv), j.prismatic_v)
        self._locked = lengths.copy()
        self._stops.update(self._l0 + self.q[j.prismatic_q])

    def outputs(self) -> PlantOutputs:
        j = self._full.joints
        q, v = self.q, self.v
        base = self._base(self.t)
        p_T, q_T = self.top_pose()
        R_T = kin.quat_to_rot(q_T)
        wrench = self._reactions()
        # J_T of model.kinematics.top_jacobian (world angular columns), from the rotations already at hand
        a_T = self.params.top_anchors @ R_T.T
        L = a_T + (p_T - base.kin.p) - self.params.base_anchors @ base.R.T
        n = L / np.sqrt(np.einsum("ij,ij->i", L, L))[:, None]
        J_T = np.hstack([n, np.cross(a_T, n)])
        return PlantOutputs(
            t=self.t,
            top_p=p_T,
            top_q=q_T,
            top_v=R_T @ v[j.top_v][:3],
            top_omega=v[j.top_v][3:].copy(),
            base_p=base.kin.p.copy(),
            base_q=base.kin.q.copy(),
            leg_lengths=self._l0 + q[j.prismatic_q],
            leg_rates=v[j.prismatic_v].copy(),
            closure_residual=self._closure_gap(R_T, p_T, base),
            deck_wrench=wrench,
            energy=self.energy(),
            jacobian_cond=float(np.linalg.cond(J_T)),
            end_stop=self._stops.active.copy(),
            end_stop_hits=self._stops.hits,
        )

    # ---- state and assembly ---------------------------------------------------------
    def top_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Top centre position [m] and scalar-first quaternion."""
        x = self.q[self._full.joints.top_q]
        return x[:3].copy(), _wxyz(x[3:])

    def set_top_state(self, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray) -> None:
        """Put the top at pose (p, q) with world velocity v of its centre and body angular velocity omega; legs follow.

        Only while the legs are free (locked legs fix the top's motion).
        """
        if self._locked is not None:
            raise PlantInputError("set_top_state: the legs are locked; release them with lock_legs(None) first")
        self.q, self.v = self.assemble(self._base(self.t).kin, p, q, v, omega)

    def assemble(self, base: BaseKinematics, p_T: np.ndarray, q_T: np.ndarray, v_T: np.ndarray,
                 omega_T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full-model (q, v) with the base at ``base`` and the top at the given pose and twist, all closures satisfied.

        Legs: each universal joint points its leg at the top anchor, the prismatic joint spans the
        distance (exact), and the leg joint rates make every tip move with its anchor (a 3 x 3 solve per leg).
        """
        q_T = np.asarray(q_T, dtype=float)
        q_T = q_T / np.linalg.norm(q_T)
        mech = self._full
        model, data, j = mech.model, mech.data, mech.joints
        q = pin.neutral(model)
        v = np.zeros(model.nv)
        mech.set_base(q, v, _BaseState(base))
        q[j.top_q] = np.concatenate([p_T, _xyzw(q_T)])
        R_T = kin.quat_to_rot(q_T)
        v[j.top_v] = np.concatenate([R_T.T @ np.asarray(v_T, dtype=float), omega_T])
        oMb = pin.XYZQUATToSE3(q[j.base_q])
        anchors = (R_T @ self.params.top_anchors.T).T + p_T
        for leg in range(6):
            u1 = model.getJointId(f"leg{leg + 1}_u1")
            frame = oMb * model.jointPlacements[u1]
            u = frame.rotation.T @ (anchors[leg] - frame.translation)
            length = np.linalg.norm(u)
            ux, uy, uz = u / length
            # leg direction Rx(a) Ry(b) e_z = (sin b, -sin a cos b, cos a cos b)
            q[model.idx_qs[u1]] = np.arctan2(-uy, uz)
            q[model.idx_qs[u1] + 1] = np.arcsin(np.clip(ux, -1.0, 1.0))
            q[model.idx_qs[u1] + 2] = length - self._l0[leg]
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for leg in range(6):
            J_tip = pin.getFrameJacobian(model, data, mech.tip_frames[leg], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            J_anchor = pin.getFrameJacobian(model, data, mech.anchor_frames[leg], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            cols = slice(model.idx_vs[model.getJointId(f"leg{leg + 1}_u1")], model.idx_vs[model.getJointId(f"leg{leg + 1}_u1")] + 3)
            rest = (J_anchor - J_tip) @ v  # leg columns of v are still zero
            v[cols] = np.linalg.solve(J_tip[:, cols], rest)
        return q, v

    def closure_residual(self) -> float:
        """[m] largest distance between a piston tip and its top anchor."""
        mech = self._full
        pin.framesForwardKinematics(mech.model, mech.data, self.q)
        return max(float(np.linalg.norm(mech.data.oMf[a].translation - mech.data.oMf[b].translation))
                   for a, b in zip(mech.tip_frames, mech.anchor_frames, strict=True))

    def energy(self) -> float:
        """[J] kinetic + gravity potential energy of top, legs and payload (the base excluded)."""
        mech = self._full
        mech.set_payload(self.params, self.t)
        model, data, j = mech.model, mech.data, mech.joints
        v_b = pin.Motion(self.v[j.base_v])
        ke = pin.computeKineticEnergy(model, data, self.q, self.v) - 0.5 * v_b.dot(mech.base_inertia * v_b)
        oMb = pin.XYZQUATToSE3(self.q[j.base_q])
        base_pe = -mech.base_inertia.mass * model.gravity.linear @ (oMb * mech.base_inertia.lever)
        pe = pin.computePotentialEnergy(model, data, self.q) - base_pe
        return float(ke + pe)

    def accelerations(self, t: float, p: np.ndarray, q: np.ndarray, v: np.ndarray, omega: np.ndarray,
                      forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """At the state (top pose, world v, body omega; legs assembled) with leg forces: (world acc of the top centre, body angular acc).

        Same contract as :meth:`model.rigid.RigidPlant.accelerations`; uses only Pinocchio's dynamics (damping included).
        """
        forces = check_forces(forces)
        base = self._base(t)
        qq, vv = self.assemble(base.kin, p, q, v, omega)
        mech = self._full
        mech.set_payload(self.params, t)
        mech.set_base(qq, vv, base)
        a = mech.acceleration(qq, vv, self._tau(mech, t, qq, vv, forces))
        j = mech.joints
        a_top, v_top = a[j.top_v], vv[j.top_v]
        R = kin.quat_to_rot(q / np.linalg.norm(q))
        # Pinocchio's free-flyer acceleration is spatial (body frame): classical = dv + w x v
        return R @ (a_top[:3] + _cross3(v_top[3:], v_top[:3])), a_top[3:].copy()

    def holding_forces(self) -> np.ndarray:
        """[N] leg forces that hold the current configuration at rest (zero velocities, base still): g(q) = S f + J_c^T lambda."""
        mech = self._full
        mech.set_payload(self.params, self.t)
        model, data, j = mech.model, mech.data, mech.joints
        v0 = np.zeros(model.nv)
        mech.datas[0].contact_acceleration_desired = pin.Motion.Zero()
        mech.acceleration(self.q, v0, np.zeros(model.nv))  # runs each constraint's calc so the Jacobian is valid
        Jc = pin.getConstraintsJacobian(model, data, mech.models, mech.datas)
        g = pin.computeGeneralizedGravity(model, data, self.q)
        S = np.zeros((model.nv, 6))
        S[j.prismatic_v, np.arange(6)] = 1.0
        return np.linalg.solve(np.hstack([S, Jc.T]), g)[:6]

    # ---- internals ------------------------------------------------------------------
    def _tip_offsets(self) -> np.ndarray:
        """[m] home leg length of each leg as built in the model (tip frame height on the prismatic axis)."""
        model = self._full.model
        return np.array([model.frames[f].placement.translation[2] for f in self._full.tip_frames])

    def _carried_twist(self, base: BaseKinematics, p_T: np.ndarray, q_T: np.ndarray | None = None) -> np.ndarray:
        """World twist [v; w] of the top that keeps every leg length constant while the base moves (-J_T^-1 J_B twist_B)."""
        q_T = base.q if q_T is None else q_T
        J = kin.jacobian(self.params, p_T, q_T, base.p, base.q)
        return np.linalg.solve(J[:, :6], -J[:, 6:] @ np.concatenate([base.v, base.omega]))

    def _base(self, t: float) -> _BaseState:
        """The base at t, cached: a Runge-Kutta substep asks for the same instants several times."""
        state = self._base_cache.get(t)
        if state is None:
            if len(self._base_cache) > 8:
                self._base_cache.clear()
            state = self._base_cache[t] = _BaseState(self.base_motion(t))
        return state

    def _active_state(self) -> tuple[np.ndarray, np.ndarray]:
        if self._locked is None:
            return self.q.copy(), self.v.copy()
        return self.q[self._keep_q], self.v[self._keep_v]

    def _store_state(self, q: np.ndarray, v: np.ndarray) -> None:
        if self._locked is None:
            self.q, self.v = q, v
        else:
            self.q[self._keep_q] = q
            self.v[self._keep_v] = v

    def _tau(self, mech: _Mechanism, t: float, q: np.ndarray, v: np.ndarray, forces: np.ndarray) -> np.ndarray:
        tau = np.zeros(mech.model.nv)
        if self._locked is None or mech is self._full:
            j = mech.joints
            rates = v[j.prismatic_v]
            f = forces - self._damping * rates
            if self.leg_force_hook is not None:
                f = f + np.asarray(self.leg_force_hook(t, self._l0 + q[j.prismatic_q], rates), dtype=float)
            tau[j.prismatic_v] = f
        return tau

    def _derivative(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint accelerations at (t, q, v); writes the prescribed base state into q and v first."""
        mech = self._mech
        mech.set_payload(self.params, t)
        mech.set_base(q, v, self._base(t))
        return mech.acceleration(q, v, self._tau(mech, t, q, v, self._forces))

    def _substep(self, q0: np.ndarray, v0: np.ndarray, t: float, h: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
        """One Runge-Kutta (Munthe-Kaas on the top free-flyer) or semi-implicit Euler step from t to t1 = t + h."""
        mech = self._mech
        model, top_v = mech.model, mech.joints.top_v
        if self.integrator == "euler":
            a = self._derivative(t, q0, v0)
            v1 = v0 + h * a
            q1 = pin.integrate(model, q0, h * v1)
            mech.set_base(q1, v1, self._base(t1))
            return q1, v1
        A, b, c = _TABLEAUX[self.integrator]
        du, dv = [], []  # stage derivatives of the Lie-algebra increment u and of v
        for i, row in enumerate(A):
            if row:
                u = h * sum(a_ij * du[k] for k, a_ij in enumerate(row) if a_ij)
                vi = v0 + h * sum(a_ij * dv[k] for k, a_ij in enumerate(row) if a_ij)
                qi = pin.integrate(model, q0, u)
            else:
                u, qi, vi = None, q0.copy(), v0.copy()
            ai = self._derivative(t1 if c[i] == 1.0 else t + c[i] * h, qi, vi)
            if u is not None:
                # Munthe-Kaas: the top's body velocity is v = Jexp6(u) u' (the other coordinates are Euclidean)
                vi[top_v] = np.linalg.solve(pin.Jexp6(u[top_v]), vi[top_v])
            du.append(vi)
            dv.append(ai)
        q1 = pin.integrate(model, q0, h * sum(bi * x for bi, x in zip(b, du, strict=True) if bi))
        v1 = v0 + h * sum(bi * x for bi, x in zip(b, dv, strict=True) if bi)
        mech.set_base(q1, v1, self._base(t1))
        return q1, v1

    def _reactions(self) -> np.ndarray:
        """The deck wrench [N, N m] (world, torque about the base origin), from one dynamics evaluation at the current state.

        The wrench follows from the base's Newton-Euler equations in its own frame, with the constraint force f_c the
        world applies to it: f_mech = I_B (a_B - a_g) + v_B x* I_B v_B - f_c (the base's own inertia and weight removed).
        """
        mech = self._mech
        q, v = self._active_state()
        self._derivative(self.t, q, v)
        f_c = pin.Force(mech.data.lambda_c[:6].copy())
        base = self._base(self.t)
        v_b = pin.Motion(base.v)
        a_g = pin.Motion(np.concatenate([base.R.T @ mech.model.gravity.linear, np.zeros(3)]))
        f_mech = mech.base_inertia * (base.acceleration - a_g) + v_b.cross(mech.base_inertia * v_b) - f_c
        return np.concatenate([base.R @ f_mech.linear, base.R @ f_mech.angular])

    def _closure_gap(self, R_T: np.ndarray, p_T: np.ndarray, base: _BaseState) -> float:
        """[m] largest tip-to-anchor distance from the joint coordinates (vectorised; :meth:`closure_residual` uses Pinocchio's frames)."""
        x = self.q[self._u_q[:, None] + np.arange(3)]  # (6, 3): u1 angle a, u2 angle b, extension d
        sa, ca, sb, cb = np.sin(x[:, 0]), np.cos(x[:, 0]), np.sin(x[:, 1]), np.cos(x[:, 1])
        axis = np.einsum("kij,kj->ki", self._leg_rotation, np.column_stack([sb, -sa * cb, ca * cb]))  # Rx(a) Ry(b) e_z
        tip = (self._leg_origin + (self._l0 + x[:, 2])[:, None] * axis) @ base.R.T + base.kin.p
        gap = tip - (self.params.top_anchors @ R_T.T + p_T)
        return float(np.sqrt(np.max(np.einsum("ij,ij->i", gap, gap))))
