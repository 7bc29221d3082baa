"""Seeded Gaussian noise on the controller's inputs, drawn a block of steps at a time: what the master's measurement
channel (``cosim.master.MeasurementChannel``) adds to the inputs it hands the controller.

Each step takes, in the inputs' order, one 3-vector ``N(0, sigma^2 I)`` per noisy group: added to a vector group
(position, velocity, ...), or the body-frame small rotation ``dphi`` of a quaternion group, which becomes
``q exp(dphi / 2)`` renormalised. The numbers are those of one ``rng.normal(0.0, sigma, 3)`` call per group and step:
the generator fills a block of :data:`BLOCK_STEPS` steps with ``standard_normal`` (the same draws in the same order: one
bit-generator stream, no state between draws) and each is scaled as ``normal`` scales it, ``0.0 + sigma z``. The
rotation is :func:`perturbed`, in plain floats. Drawing per step cost about 50 us of the Monte Carlo's step (six
generator calls and two quaternion products on small numpy arrays); the bits are the same
(``tests/test_input_noise.py`` compares with the per-step reference).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["BLOCK_STEPS", "InputNoise", "perturbed"]

BLOCK_STEPS = 256
"""steps whose draws are made in one call of the generator."""


def perturbed(q: np.ndarray, dphi: np.ndarray) -> list[float]:
    """``q exp(dphi / 2)``, normalised: the scalar-first unit quaternion ``q`` turned by the body-frame small rotation ``dphi``.

    The operations, in order, of ``dq = [cos(|dphi| / 2), sin(|dphi| / 2) / |dphi| dphi]`` (``|dphi|`` the 2-norm),
    ``model.kinematics.quat_multiply(q, dq)`` and the division by its norm, on plain floats: numpy's 2-norm and dot
    product of these short vectors add the squares and products left to right, as here (the test checks the bits)."""
    d0, d1, d2 = dphi.tolist()
    angle = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    c = math.cos(angle / 2)
    k = math.sin(angle / 2) / angle if angle > 0 else 0.5
    b1, b2, b3 = k * d0, k * d1, k * d2
    a0, a1, a2, a3 = q.tolist()
    w = a0 * c - (a1 * b1 + a2 * b2 + a3 * b3)
    x = a0 * b1 + c * a1 + (a2 * b3 - a3 * b2)
    y = a0 * b2 + c * a2 + (a3 * b1 - a1 * b3)
    z = a0 * b3 + c * a3 + (a1 * b2 - a2 * b1)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return [w / n, x / n, y / n, z / n]


class InputNoise:
    """The noise of the groups ``(part, sigma, rotation)`` of an inputs' vector, in draw order: ``part`` the group's slice
    (3 numbers, or 4 for a quaternion), ``sigma`` its level (groups with 0 draw nothing), ``rotation`` True for a quaternion."""

    def __init__(self, groups: Sequence[tuple[slice, float, bool]], rng: np.random.Generator) -> None:
        noisy = [(part, sigma, rotation) for part, sigma, rotation in groups if sigma > 0]
        self._sigmas = np.repeat([sigma for _, sigma, _ in noisy], 3)  # the draws' columns: 3 per noisy group, in order
        # the vector groups' elements and their columns (one gather and add a step), the quaternions' one by one
        self._add_at = np.array([i for part, _, rot in noisy if not rot for i in range(part.start, part.stop)], dtype=np.intp)
        self._add_cols = np.array([3 * j + i for j, (_, _, rot) in enumerate(noisy) if not rot for i in range(3)], dtype=np.intp)
        self._rotations = [(part, slice(3 * j, 3 * j + 3)) for j, (part, _, rot) in enumerate(noisy) if rot]
        self._rng = rng
        self._block = np.zeros((0, self._sigmas.size))
        self._row = 0
        self.any = bool(self._sigmas.size)
        """True when some group is noisy."""

    def apply(self, v: np.ndarray) -> np.ndarray:
        """A copy of the inputs' vector ``v`` with this step's noise."""
        if self._row == len(self._block):
            self._block = 0.0 + self._rng.standard_normal((BLOCK_STEPS, self._sigmas.size)) * self._sigmas
            self._row = 0
        draws = self._block[self._row]
        self._row += 1
        x = v.copy()
        if self._add_at.size:
            x[self._add_at] += draws[self._add_cols]  # elementwise: each element's one IEEE addition, as group by group
        for part, cols in self._rotations:
            x[part] = perturbed(x[part], draws[cols])
        return x
