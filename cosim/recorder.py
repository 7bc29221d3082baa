"""Recording a run: an observer of the master loop that fills preallocated arrays.

:class:`Recorder` is called by :func:`cosim.master.run_cosimulation` once per
communication point; :meth:`Recorder.record` gives the filled part as a :class:`RunRecord`
(every array has one row per communication point ``t_k`` that was reached).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from cosim.master import StepSample

__all__ = ["Recorder", "RunRecord", "rotation_angle", "to_euler"]


@dataclass(frozen=True)
class RunRecord:
    """Time series of one run, one row per communication point ``t_k`` [s].

    Poses and velocities as in :class:`model.signals.PlantOutputs` (world frame, scalar-first
    quaternions, ``top_omega`` body frame). ``f_cmd`` is the controller's leg force [N],
    ``f_applied`` what the plant got over ``[t_k, t_k + H]`` (differs only with an actuator lag);
    ``u_F`` [N] (world) and ``u_tau`` [N m] (body) are NaN for a controller that does not report them.
    """

    t: np.ndarray
    base_p: np.ndarray
    base_q: np.ndarray
    top_p: np.ndarray
    top_q: np.ndarray
    top_v: np.ndarray
    top_omega: np.ndarray
    leg_lengths: np.ndarray
    leg_rates: np.ndarray
    f_cmd: np.ndarray
    f_applied: np.ndarray
    u_F: np.ndarray
    u_tau: np.ndarray
    closure_residual: np.ndarray
    jacobian_cond: np.ndarray
    end_stop_hits: np.ndarray
    deck_wrench: np.ndarray
    energy: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])


_WIDTHS = {
    "t": 0,
    "base_p": 3,
    "base_q": 4,
    "top_p": 3,
    "top_q": 4,
    "top_v": 3,
    "top_omega": 3,
    "leg_lengths": 6,
    "leg_rates": 6,
    "f_cmd": 6,
    "f_applied": 6,
    "u_F": 3,
    "u_tau": 3,
    "closure_residual": 0,
    "jacobian_cond": 0,
    "end_stop_hits": 0,
    "deck_wrench": 6,
    "energy": 0,
}


class Recorder:
    """Observer for the master loop: stores every :class:`StepSample` (up to ``capacity`` rows)."""

    def __init__(self, capacity: int) -> None:
        self._n = 0
        self._a = {name: np.full((capacity, w) if w else capacity, np.nan) for name, w in _WIDTHS.items()}

    def __call__(self, s: StepSample) -> None:
        a, i, y = self._a, self._n, s.plant
        a["t"][i] = s.t
        a["base_p"][i] = y.base_p
        a["base_q"][i] = y.base_q
        a["top_p"][i] = y.top_p
        a["top_q"][i] = y.top_q
        a["top_v"][i] = y.top_v
        a["top_omega"][i] = y.top_omega
        a["leg_lengths"][i] = y.leg_lengths
        a["leg_rates"][i] = y.leg_rates
        a["f_cmd"][i] = s.command.f
        a["f_applied"][i] = s.applied
        a["u_F"][i] = s.command.u_F
        a["u_tau"][i] = s.command.u_tau
        a["closure_residual"][i] = y.closure_residual
        a["jacobian_cond"][i] = y.jacobian_cond
        a["end_stop_hits"][i] = y.end_stop_hits
        a["deck_wrench"][i] = y.deck_wrench
        a["energy"][i] = y.energy
        self._n = i + 1

    def record(self) -> RunRecord:
        """The rows recorded so far (copies)."""
        return RunRecord(**{f.name: self._a[f.name][: self._n].copy() for f in fields(RunRecord)})


def to_euler(q: np.ndarray) -> np.ndarray:
    """[rad] (N, 3) Euler angles ``[alpha, beta, gamma]`` (R = Rz Ry Rx) of (N, 4) scalar-first quaternions.

    Vectorised :func:`model.kinematics.rot_to_euler` of :func:`model.kinematics.quat_to_rot`,
    with the five matrix entries it needs written out from eq. (6).
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    w, x, y, z = q.T
    r00 = 1.0 - 2.0 * (y * y + z * z)
    r10 = 2.0 * (x * y + w * z)
    r20 = 2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return np.column_stack([np.arctan2(r21, r22), -np.arcsin(np.clip(r20, -1.0, 1.0)), np.arctan2(r10, r00)])


def rotation_angle(q: np.ndarray) -> np.ndarray:
    """[rad] (N,) angle of each rotation from the identity, ``2 atan2(|eps|, |eta|)`` (sign-invariant)."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    return 2.0 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), np.abs(q[:, 0]))
