"""States of the multibody plant's mechanism: assembled from a top pose and twist, held at rest, stopped by end stops.

Each works on a :class:`model.mechanism.Mechanism` with free legs and a base node (:class:`model.base_nodes.BaseNode`);
the state ``(q, v)`` is the fixed model's (base frame). Used by :class:`model.multibody.MultibodyPlant`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from model import end_stops
from model import kinematics as kin
from model.base_motion import BaseKinematics
from model.base_nodes import BaseNode
from model.mechanism import Mechanism
from model.parameters import StewartParameters
from model.plant import PlantInputError

__all__ = ["assemble", "carried_twist", "holding_forces", "stop_legs"]


def assemble(
    mech: Mechanism, params: StewartParameters, node: BaseNode, p_T: np.ndarray, q_T: np.ndarray, v_T: np.ndarray, omega_T: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) with the base at ``node`` and the top at world pose (p_T, scalar-first q_T), world centre velocity v_T and
    body angular velocity omega_T, every closure satisfied.

    Legs: each universal joint points its leg at the top anchor, the prismatic joint spans the distance (exact), and the
    leg joint rates make every tip move with its anchor relative to the base (a 3 x 3 solve per leg).
    """
    q_T = np.asarray(q_T, dtype=float)
    q_T = q_T / np.linalg.norm(q_T)
    model, data = mech.fixed, mech.data
    q, v = pin.neutral(model), np.zeros(model.nv)
    q[mech.top_q], v[mech.top_v] = mech.relative_top(node, p_T, q_T, v_T, omega_T)
    bMt = pin.XYZQUATToSE3(q[mech.top_q])
    anchors = (bMt.rotation @ params.top_anchors.T).T + bMt.translation  # in the base frame
    columns = []
    for leg in range(6):
        u1 = model.getJointId(f"leg{leg + 1}_u1")
        frame = model.jointPlacements[u1]
        u = frame.rotation.T @ (anchors[leg] - frame.translation)
        length = np.linalg.norm(u)
        ux, uy, uz = u / length
        # leg direction Rx(a) Ry(b) e_z = (sin b, -sin a cos b, cos a cos b)
        i = model.idx_qs[u1]
        q[i], q[i + 1], q[i + 2] = np.arctan2(-uy, uz), np.arcsin(np.clip(ux, -1.0, 1.0)), length - mech.leg_offsets[leg]
        columns.append(slice(model.idx_vs[u1], model.idx_vs[u1] + 3))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    aligned = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for leg, cols in enumerate(columns):
        J_tip = pin.getFrameJacobian(model, data, mech.tip_frames[leg], aligned)[:3]
        J_anchor = pin.getFrameJacobian(model, data, mech.anchor_frames[leg], aligned)[:3]
        v[cols] = np.linalg.solve(J_tip[:, cols], (J_anchor - J_tip) @ v)  # the leg's columns of v are still zero
    return q, v


def carried_home(mech: Mechanism, params: StewartParameters, node: BaseNode) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) of the free mechanism with the top at its home pose over the base at ``node``, carried by the base's motion."""
    p_T = node.kinematics.p + node.R @ np.asarray(params.home_position)
    twist = carried_twist(params, node.kinematics, p_T, node.kinematics.q)
    return assemble(mech, params, node, p_T, node.kinematics.q, twist[:3], node.R.T @ twist[3:])


def carried_twist(params: StewartParameters, base: BaseKinematics, p_T: np.ndarray, q_T: np.ndarray) -> np.ndarray:
    """World twist [v; w] of the top that keeps every leg length constant while the base moves (-J_T^-1 J_B twist_B)."""
    J = kin.jacobian(params, p_T, q_T, base.p, base.q)
    return np.linalg.solve(J[:, :6], -J[:, 6:] @ np.concatenate([base.v, base.omega]))


def holding_forces(mech: Mechanism, node: BaseNode, q: np.ndarray) -> np.ndarray:
    """[N] leg forces that hold q at rest (zero velocities, base still at the node's pose): ``g(q) = S f + J_c^T lambda``,
    with g the generalised gravity in the base frame."""
    model, data = mech.fixed, mech.data
    mech.set_payload(node.share)
    model.gravity = pin.Motion(np.concatenate((node.gravity, np.zeros(3))))
    g = pin.computeGeneralizedGravity(model, data, q)
    S = np.zeros((model.nv, 6))
    S[mech.prismatic_v, np.arange(6)] = 1.0
    return np.linalg.solve(np.hstack([S, mech.closure_jacobian(q).T]), g)[:6]


def stop_legs(mech: Mechanism, params: StewartParameters, node: BaseNode, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) with every leg past its stop put back on it (:mod:`model.end_stops`); as given when none is.

    Position: the nearest top pose with those legs at their stop, then :func:`assemble` with the top's twist.
    Velocity: the inelastic impulse in the mass metric of the tree's coordinates, keeping the closures (the base's
    velocity is prescribed: it is no coordinate).
    """
    lengths = mech.leg_offsets + q[mech.prismatic_q]
    if not end_stops.any_beyond(lengths, params):
        return q, v
    base = node.kinematics
    p_T, q_T, v_T, omega_T = mech.top_world(node, q, v)
    p_T, q_T = end_stops.stopped_pose(params, lengths, p_T, q_T, base.p, base.q)
    q, v = assemble(mech, params, node, p_T, q_T, v_T, omega_T)
    mech.set_payload(node.share)
    D = np.eye(mech.fixed.nv)[mech.prismatic_v]
    lengths = mech.leg_offsets + q[mech.prismatic_q]
    v, _ = end_stops.inelastic_impulse(mech.mass_matrix(q), mech.closure_jacobian(q), D, np.zeros(6), v, lengths, params)
    return q, v


def top_accelerations(
    mech: Mechanism, node: BaseNode, q: np.ndarray, v: np.ndarray, a: np.ndarray, q_T: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(world acceleration of the top centre, body angular acceleration) at the fixed model's (q, v) with its acceleration a,
    the base at ``node``; ``q_T`` the top's quaternion (scalar first, normalised here)."""
    qf, vf = mech.world_state(node, q, v)
    pin.forwardKinematics(mech.full, mech.full_data, qf, vf, np.concatenate((node.a, a)))
    top = mech.top_joint + 1
    a_top, v_top = mech.full_data.a[top], mech.full_data.v[top]
    R = kin.quat_to_rot(q_T / np.linalg.norm(q_T))
    # Pinocchio's spatial acceleration (body frame): classical = dv + w x v
    return R @ (a_top.linear + np.cross(v_top.angular, v_top.linear)), a_top.angular.copy()


def locked_state(
    mech: Mechanism, params: StewartParameters, node: BaseNode, lengths: np.ndarray, guess: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) of the free mechanism with the legs at ``lengths`` [m] (the top where they put it, from ``guess``: its pose
    now) moving with the base at ``node``, or a :class:`model.plant.PlantInputError` when no pose has those lengths."""
    if lengths.shape != (6,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise PlantInputError(f"lengths: expected 6 positive finite leg lengths [m], got {lengths}")
    base = node.kinematics
    try:
        p_T, q_T = kin.forward_kinematics(params, lengths, base.p, base.q, guess=guess)
    except kin.KinematicsError as exc:
        raise PlantInputError(f"lengths: cannot lock the legs at {np.round(lengths, 6).tolist()} m: {exc}") from None
    twist = carried_twist(params, base, p_T, q_T)
    return assemble(mech, params, node, p_T, q_T, twist[:3], kin.quat_to_rot(q_T).T @ twist[3:])
