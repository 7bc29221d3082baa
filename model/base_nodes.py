"""The prescribed base at the Runge-Kutta nodes of the plant's time grid, batched and keyed by integers.

The plant's time is a grid ``t_k = t0 + k H`` (k counted, never a float sum). A step of n substeps of
length ``h = H / n`` evaluates the base at the nodes of each substep's stages and at its end:
``t0 + (k + (j + c_i) / n) H`` for substep j, stage i (``c`` of the method's :class:`model.integrators.Tableau`),
then ``t0 + (k + (j + 1) / n) H``. The same formula gives the end of a substep and the start of the next, so they
are the same float. :class:`NodeGrid` evaluates the base motion at the nodes of :data:`BATCH_STEPS` steps in one
vectorised call and keeps them by batch number: rows of :data:`NODE_SIZE` numbers, the compiled stepper's format.

:class:`BaseNode` is one row in Pinocchio's terms (the full model's base coordinates, the base's body twist and
spatial acceleration, gravity in the base frame), what :mod:`model.mechanism` evaluates the dynamics with.
"""

from __future__ import annotations

import numpy as np

from model import kinematics as kin
from model.base_motion import BaseKinematics, BaseMotion, sample
from model.integrators import Tableau
from model.parameters import StewartParameters
from model.payload import payload_fraction

__all__ = ["BATCH_STEPS", "NODE_SIZE", "BaseNode", "NodeGrid", "base_part", "body_vector", "body_vectors", "node_row", "payload_law"]

NODE_SIZE = 20
"""numbers per node row: p[3], q[4] (scalar first), v[3], omega[3], a[3], alpha[3] (world), payload share."""
BATCH_STEPS = 200
"""communication steps whose nodes are evaluated in one vectorised call of the base motion."""


def payload_shares(params: StewartParameters, times: np.ndarray) -> np.ndarray:
    """The payload's share at each time (:func:`model.payload.payload_fraction`); zero without a payload."""
    if params.payload.mass <= 0:
        return np.zeros_like(times)
    return payload_fraction(params, times)


def payload_law(params: StewartParameters) -> tuple[int, float]:
    """:func:`payload_shares` as the compiled stepper's waves take it: (0, 0) no payload (share 0), (1, 0) attached at once
    (share 1), (2, ramp) a linear ramp over ``ramp`` [s] (:func:`model.payload.payload_fraction`)."""
    if params.payload.mass <= 0:
        return 0, 0.0
    ramp = float(params.payload.ramp_time)
    return (1, 0.0) if ramp <= 0.0 else (2, ramp)


def node_row(motion: BaseMotion, params: StewartParameters, t: float) -> np.ndarray:
    """The node row at one time t."""
    row = np.empty(NODE_SIZE)
    row[:19] = sample(motion, np.array([t]))[0]
    row[19] = payload_shares(params, np.array([t]))[0]
    return row


class BaseNode:
    """One node row in Pinocchio's terms: ``q`` the base free-flyer configuration ``[p, x y z w]``, ``v`` its body twist
    ``(R^T v, R^T omega)``, ``a`` its spatial acceleration in its own frame ``(R^T (a - omega x v), R^T alpha)``,
    ``gravity`` the gravity vector in the base frame, ``R`` the rotation, ``share`` the payload share."""

    __slots__ = ("R", "a", "gravity", "kinematics", "q", "row", "share", "v")

    def __init__(self, row: np.ndarray, gravity: float) -> None:
        self.row = row
        p, quat, lin, omega, acc, alpha = row[0:3], row[3:7], row[7:10], row[10:13], row[13:16], row[16:19]
        self.kinematics = BaseKinematics(p, quat, lin, omega, acc, alpha)
        self.R = kin.quat_to_rot(quat)
        Rt = self.R.T
        self.q = np.concatenate((p, quat[1:], quat[:1]))
        self.v = np.concatenate((Rt @ lin, Rt @ omega))
        self.a = np.concatenate((Rt @ (acc - np.cross(omega, lin)), Rt @ alpha))
        self.gravity = Rt @ np.array([0.0, 0.0, -gravity])
        self.share = float(row[19])


class NodeGrid:
    """The node rows of the steps ``k = 0, 1, ...`` of the grid ``t0 + k H`` (n substeps a step, method ``method``)."""

    def __init__(self, motion: BaseMotion, params: StewartParameters, method: Tableau, t0: float, H: float, n: int) -> None:
        self.motion, self.params, self.t0, self.H, self.n = motion, params, t0, H, n
        # per step: for each substep j, its stages' fractions of H then its end's, (j + c_i) / n and (j + 1) / n
        fractions = [[(j + ci) / n for ci in method.c] + [(j + 1) / n] for j in range(n)]
        self.fractions = np.array(fractions).reshape(-1)
        self.rows_per_substep = method.stages + 1
        self._batches: dict[int, np.ndarray] = {}
        self._bases = np.zeros((0, 12))  # start_base()'s of the batch in _batches

    def time(self, k: int) -> float:
        """[s] the grid's time at step k."""
        return self.t0 + k * self.H

    def block(self, k: int) -> np.ndarray:
        """The rows of step k: per substep, its stages' rows then its end row (n (s + 1) x :data:`NODE_SIZE`; read-only)."""
        batch, i = divmod(k, BATCH_STEPS)
        rows = self._batches.get(batch)
        if rows is None:
            self._batches = {}  # one batch at a time: the plant moves forward
            steps = np.arange(batch * BATCH_STEPS, (batch + 1) * BATCH_STEPS)
            times = self.t0 + (steps[:, None] + self.fractions[None, :]) * self.H
            # each distinct instant evaluated once: a substep's end is the next one's start (the same float), and with
            # Kutta's RK3 the last stage's instant is the end's; elementwise numpy gives an instant the same bits wherever
            # it sits in the array
            instants, where = np.unique(times, return_inverse=True)
            rows = np.empty((*times.shape, NODE_SIZE))
            rows[..., :19] = sample(self.motion, instants)[where.reshape(-1)].reshape(*times.shape, 19)
            rows[..., 19] = payload_shares(self.params, instants)[where.reshape(times.shape)]
            rows.setflags(write=False)
            self._batches[batch] = rows
            self._bases = base_parts(rows[:, 0])  # each step's first row: its base twist and acceleration for the outputs
            self._bases.setflags(write=False)
        return rows[i]

    def start_base(self, k: int) -> np.ndarray:
        """The base's twist and acceleration at the grid's time of step k, :func:`base_part` of :meth:`start` (the same bits,
        evaluated for a batch at once; read-only): world velocity, body angular velocity, world acceleration, body angular
        acceleration."""
        self.block(k)
        return self._bases[k % BATCH_STEPS]

    def run_batch(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step k's batch at once (:mod:`model.compiled_run`): its steps' rows (:meth:`block` of each, one contiguous array),
        each step's end time (:meth:`time` of the next step, the same bits) and the base's twist and acceleration there
        (:func:`base_part` of the step's end row: the next step's :meth:`start_base`, the same instant)."""
        self.block(k)
        rows = self._batches[k // BATCH_STEPS]
        steps = np.arange(rows.shape[0]) + (k // BATCH_STEPS * BATCH_STEPS + 1)
        return rows, self.t0 + steps * self.H, base_parts(rows[:, -1])

    def start(self, k: int) -> np.ndarray:
        """The row at the grid's time of step k (the first node of that step)."""
        return self.block(k)[0]

    def substep(self, k: int, j: int) -> np.ndarray:
        """The rows of substep j of step k: its stages' then its end."""
        m = self.rows_per_substep
        return self.block(k)[j * m : (j + 1) * m]


def base_parts(rows: np.ndarray) -> np.ndarray:
    """:func:`base_part` of each of ``rows`` (m x :data:`NODE_SIZE`) at once, the same bits (elementwise arithmetic)."""
    quat = rows[:, 3:7]
    return np.concatenate((rows[:, 7:10], body_vectors(quat, rows[:, 10:13]), rows[:, 13:16], body_vectors(quat, rows[:, 16:19])), axis=1)


def body_vectors(quat: np.ndarray, x: np.ndarray) -> np.ndarray:
    """:func:`body_vector` of rows of quaternions (N x 4) and vectors (N x 3), the same operations in the same order on
    float64 arrays, so the same bits (each elementwise numpy operation is one IEEE operation, as on Python floats)."""
    w, a, b, c = quat.T
    x0, x1, x2 = x.T
    u0, u1, u2 = -a, -b, -c
    t0, t1, t2 = 2.0 * (u1 * x2 - u2 * x1), 2.0 * (u2 * x0 - u0 * x2), 2.0 * (u0 * x1 - u1 * x0)
    return np.stack((x0 + w * t0 + u1 * t2 - u2 * t1, x1 + w * t1 + u2 * t0 - u0 * t2, x2 + w * t2 + u0 * t1 - u1 * t0), axis=1)


def base_part(row: np.ndarray) -> np.ndarray:
    """The base's twist and acceleration of a node row as the plant reports them (12 numbers): world velocity
    ``row[7:10]``, body angular velocity, world acceleration ``row[13:16]``, body angular acceleration."""
    quat = row[3:7]
    return np.concatenate((row[7:10], body_vector(quat, row[10:13]), row[13:16], body_vector(quat, row[16:19])))


def body_vector(quat: np.ndarray, x: np.ndarray) -> np.ndarray:
    """R(quat)^T x for a scalar-first unit quaternion, in plain floats (a dozen numpy calls on 3-vectors cost more)."""
    w, a, b, c = quat.tolist()
    x0, x1, x2 = x.tolist()
    # t = 2 (u x x) with u = -(a, b, c) (the inverse rotation); result x + w t + u x t
    u0, u1, u2 = -a, -b, -c
    t0, t1, t2 = 2.0 * (u1 * x2 - u2 * x1), 2.0 * (u2 * x0 - u0 * x2), 2.0 * (u0 * x1 - u1 * x0)
    return np.array((x0 + w * t0 + u1 * t2 - u2 * t1, x1 + w * t1 + u2 * t0 - u0 * t2, x2 + w * t2 + u0 * t1 - u1 * t0))
