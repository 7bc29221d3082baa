"""The internal model that follows the sea (fmu/CONTROLLER.md, step 12); the C twin is ``fmu/c/frequency.c``.

The deck's frequency is estimated from its measured motion as the legs see it: the leg rates the deck causes with the top
held (step 7b's ``ldot_B,i``, from the deck's twist) drive one second-order generalised integrator (SOGI) per leg,

    v' = k w (u - v) - w qv,    qv' = w v          (a band-pass around w and its quadrature),

all six at one frequency ``w = sigma_r (1 + dk_fll)``, which a frequency-locked loop (FLL) adapts,

    dk_fll' = -Gamma (w / sigma_r) sum_i (u_i - v_i) qv_i / (sum_i (v_i^2 + qv_i^2) + 6 A^2),

until the band-passed rates carry no quadrature error (a single tone at w_0 gives the equilibrium w = w_0). The
normalisation makes the loop's speed independent of the sea's amplitude; the floor ``6 A^2`` (``A`` =
``freq.min_amplitude``) stops it adapting to noise when the deck is still. ``dk_fll`` is bounded to the design range
``[min_ratio - 1, max_ratio - 1]`` (so a tone outside it, e.g. eq. 25's roll at 0.5 sigma_p, cannot capture it) and
the resonators use ``sigma_hat = sigma_r (1 + dk)``, ``dk`` following ``dk_fll`` at most ``max_rate`` per second: the
bound on the rate of change the loop check assumes. Discretised at T with the SOGI's symplectic Euler step (``qv`` takes
the new ``v``) and the FLL's forward Euler step, in the same order as the C code.

With tracking off the resonators use ``sigma_r`` itself (bit for bit the fixed-frequency controller); with it on and
``dk = 0`` they use ``sigma_r * (1 + 0.0)``, the same number.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from model.parameters import FrequencyTracking

__all__ = ["FrequencyEstimator", "scheduled_gains"]


def scheduled_gains(ratios: tuple[float, ...], K_nodes: np.ndarray, x: float) -> np.ndarray:
    """The rotation resonators' gains (3 x 2n) at ``x`` sigma_r from a schedule: ``K_nodes[m]`` designed at ``ratios[m]``
    (strictly ascending), interpolated linearly and held at the end nodes, as ``(1 - t) a + t b`` so that a node's own
    ratio gives its gains to the bit (the C code's arithmetic, ``frequency_rotation_gains``)."""
    n = len(ratios)
    if n < 2:
        return np.array(K_nodes[0], dtype=float)
    i = 0
    while i < n - 2 and x > ratios[i + 1]:
        i += 1
    t = min(max((x - ratios[i]) / (ratios[i + 1] - ratios[i]), 0.0), 1.0)
    return (1.0 - t) * K_nodes[i] + t * K_nodes[i + 1]


@dataclass
class FrequencyEstimator:
    """The estimator's state and its update over T (``sigma_r`` [rad/s], ``T`` [s], the settings ``tracking``)."""

    sigma_r: float
    T: float
    tracking: FrequencyTracking
    sogi: np.ndarray = field(default_factory=lambda: np.zeros((6, 2)))
    dk_fll: float = 0.0
    dk: float = 0.0

    def reset(self) -> None:
        """Back to the design frequency, the integrators empty."""
        self.sogi = np.zeros((6, 2))
        self.dk_fll = self.dk = 0.0

    @property
    def sigma(self) -> float:
        """[rad/s] the frequency the resonators use at this sample."""
        return self.sigma_r * (1.0 + self.dk) if self.tracking.track else self.sigma_r

    def rotation_gains(self, K_rot: np.ndarray, ratios: tuple[float, ...], K_nodes: np.ndarray | None) -> np.ndarray:
        """The rotation resonators' gains at this sample: ``K_rot`` unless tracking with a schedule (``ratios``,
        ``K_nodes``), else the schedule at ``1 + dk`` (:func:`scheduled_gains`)."""
        if not self.tracking.track or K_nodes is None or not ratios:
            return K_rot
        return scheduled_gains(ratios, K_nodes, 1.0 + self.dk)

    def advance(self, ldot_B: np.ndarray) -> None:
        """One period of the FLL driven by this sample's deck leg rates ``ldot_B`` [m/s] (six)."""
        s = self.tracking
        if not s.track:
            return
        T, w = self.T, self.sigma_r * (1.0 + self.dk_fll)
        norm, error = 6 * s.min_amplitude * s.min_amplitude, 0.0
        for i in range(6):  # in the C code's order, so the sums round alike
            v, qv = float(self.sogi[i, 0]), float(self.sogi[i, 1])
            e = float(ldot_B[i]) - v
            norm += v * v + qv * qv
            error += e * qv
            v += T * (s.bandwidth * w * e - w * qv)
            qv += T * w * v
            self.sogi[i] = (v, qv)
        step = -s.gain * (w / self.sigma_r) * T * error / norm
        self.dk_fll = min(max(self.dk_fll + step, s.min_ratio - 1.0), s.max_ratio - 1.0)
        limit = s.max_rate * T
        self.dk += min(max(self.dk_fll - self.dk, -limit), limit)
