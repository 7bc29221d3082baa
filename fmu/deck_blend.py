"""Step 7a (fmu/CONTROLLER.md): the deck's velocity and attitude as the controller uses them, each measurement blended
with its prediction from the deck's measured rates (a complementary filter at the corner ``k = ff.velocity_blend``):

    v_k = v_pred + k T (base.v - v_pred),                v_pred = v_(k-1) + T base.a_(k-1),
    q_k = q_pred exp(k T log(q_pred^* base.q) / 2),      q_pred = q_(k-1) exp((T w + T^2 w_dot / 2) / 2),

``w``, ``w_dot`` the deck's body rates ``base.omega``, ``base.omega_dot`` at the last sample, the attitude renormalised.
The measurements' noise is low-passed at ``k`` while the integrated rates carry the deck's motion without lag: a motion
reference unit's attitude (its roll and pitch accuracy) is far noisier over a sample than its gyro's integral, and the
attitude reaches J_T and the feed-forwards' leg geometry. On with the deck's twist from the inputs (twist source 2) and
``k > 0``; the first sample takes the measurements as given. The C twins are ``deck_velocity`` in fmu/c/controller.c and
fmu/c/deck_attitude.c, in the same arithmetic order.
"""

from __future__ import annotations

import math

import numpy as np

from model import kinematics as kin

__all__ = ["DeckBlend"]


class DeckBlend:
    """Step 7a's state: the predictions for the next sample (module docstring)."""

    def __init__(self, T: float, corner: float, on: bool) -> None:
        self.T, self.corner, self.on = T, corner, on and corner > 0.0
        self.reset()

    def reset(self) -> None:
        """No prediction: the next sample takes the measurements as given."""
        self.v_pred: np.ndarray | None = None
        self.q_pred: np.ndarray | None = None

    def velocity(self, base_v: np.ndarray) -> np.ndarray:
        """[m/s] this sample's deck velocity (world)."""
        if not self.on or self.v_pred is None:
            return base_v
        return self.v_pred + self.corner * self.T * (base_v - self.v_pred)

    def attitude(self, base_q: np.ndarray) -> np.ndarray:
        """This sample's deck attitude (unit, scalar first) from the unit measurement ``base_q``."""
        if not self.on or self.q_pred is None:
            return base_q
        error = kin.quat_multiply(self.q_pred * np.array([1.0, -1.0, -1.0, -1.0]), base_q)
        sign = 1.0 if error[0] >= 0.0 else -1.0  # the rotation vector of the short way round
        n = math.sqrt(float(error[1:] @ error[1:]))
        factor = 2.0 / (sign * error[0]) if n < 1e-12 else 2.0 * math.atan2(n, sign * error[0]) / n
        return kin.quat_turned(self.q_pred, self.corner * self.T * factor * sign * error[1:])

    def predict(self, v: np.ndarray, a: np.ndarray, q: np.ndarray, w: np.ndarray, w_dot: np.ndarray) -> None:
        """The next sample's predictions from this sample's blended ``v``, ``q`` and the measured ``base.a``, body rates."""
        if self.on:
            T = self.T
            self.v_pred = v + T * a
            self.q_pred = kin.quat_turned(q, T * w + 0.5 * T * T * w_dot)
