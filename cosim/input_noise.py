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

__all__ = ["BLOCK_STEPS", "InputNoise", "perturbed", "rotation", "turned"]

BLOCK_STEPS = 256
"""steps whose draws are made in one call of the generator."""


def rotation(d0: float, d1: float, d2: float) -> tuple[float, float, float, float]:
    """``dq = exp(dphi / 2) = [cos(|dphi| / 2), sin(|dphi| / 2) / |dphi| dphi]`` of the body-frame small rotation ``dphi``
    (``|dphi|`` the 2-norm, its squares added left to right as numpy's 2-norm of a 3-vector adds them), in plain floats."""
    angle = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    c = math.cos(angle / 2)
    k = math.sin(angle / 2) / angle if angle > 0 else 0.5
    return c, k * d0, k * d1, k * d2


def turned(q: list[float], dq: tuple[float, float, float, float]) -> list[float]:
    """``q dq`` normalised: ``model.kinematics.quat_multiply(q, dq)`` and the division by its norm, the operations in
    numpy's order (its dot products of these short vectors add left to right, as here), on plain floats."""
    c, b1, b2, b3 = dq
    a0, a1, a2, a3 = q
    w = a0 * c - (a1 * b1 + a2 * b2 + a3 * b3)
    x = a0 * b1 + c * a1 + (a2 * b3 - a3 * b2)
    y = a0 * b2 + c * a2 + (a3 * b1 - a1 * b3)
    z = a0 * b3 + c * a3 + (a1 * b2 - a2 * b1)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return [w / n, x / n, y / n, z / n]


def perturbed(q: np.ndarray, dphi: np.ndarray) -> list[float]:
    """``q exp(dphi / 2)``, normalised: the scalar-first unit quaternion ``q`` turned by the body-frame small rotation ``dphi``
    (:func:`rotation`, then :func:`turned`; the test checks the bits against numpy's norm and quaternion product)."""
    return turned(q.tolist(), rotation(*dphi.tolist()))


class InputNoise:
    """The noise of the groups ``(part, sigma, rotation)`` of an inputs' vector, in draw order: ``part`` the group's slice
    (3 numbers, or 4 for a quaternion), ``sigma`` its level (groups with 0 draw nothing), ``rotation`` True for a quaternion.

    A block's draws are arranged once for its steps: the vector groups' draws at their places in a row as wide as the
    inputs' vector, -0.0 elsewhere (``x + -0.0`` is ``x`` for every ``x``, -0.0 and NaN included: one vector addition a
    step, each noisy element's one IEEE addition as group by group), the quaternions' rotations ``dq`` computed for the
    whole block (:func:`rotation`; the same operations on the same draws as step by step)."""

    def __init__(self, groups: Sequence[tuple[slice, float, bool]], rng: np.random.Generator) -> None:
        noisy = [(part, sigma, rotation) for part, sigma, rotation in groups if sigma > 0]
        self._sigmas = np.repeat([sigma for _, sigma, _ in noisy], 3)  # the draws' columns: 3 per noisy group, in order
        self._add_at = [i for part, _, rot in noisy if not rot for i in range(part.start, part.stop)]
        self._add_cols = [3 * j + i for j, (_, _, rot) in enumerate(noisy) if not rot for i in range(3)]
        self._width = max((part.stop for part, _, _ in groups), default=0)
        self._rotations = [(part.start, 3 * j) for j, (part, _, rot) in enumerate(noisy) if rot]
        self._rng = rng
        self._block = self._adds = np.zeros((0, self._sigmas.size))
        self._turns: list[list[tuple[float, float, float, float]]] = []
        self._turn_array: np.ndarray | None = None
        self._row = 0
        self.any = bool(self._sigmas.size)
        """True when some group is noisy."""

    def _draw(self) -> None:
        """The next block's draws, arranged for its steps."""
        self._block = block = 0.0 + self._rng.standard_normal((BLOCK_STEPS, self._sigmas.size)) * self._sigmas
        self._arrange(self._width)
        self._turns = [[rotation(*d) for d in block[:, c : c + 3].tolist()] for _, c in self._rotations]
        self._turn_array = None  # the same rotations as one array, made when a compiled loop asks
        self._row = 0

    def _arrange(self, width: int) -> None:
        """The vector groups' draws of the block at their places in rows of ``width`` (the inputs' vector's length)."""
        self._width = width
        self._adds = np.full((len(self._block), width), -0.0)
        self._adds[:, self._add_at] = self._block[:, self._add_cols]

    def ahead(self, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
        """For a loop that adds the noise itself, as :meth:`apply` would at this step and the next ones (inputs' vectors of
        ``width``): the block's additions from this step on (rows of ``width``, -0.0 where nothing is added), the quaternion
        groups' places, their rotations ``dq`` (groups x :data:`BLOCK_STEPS` x 4, each the float of :func:`rotation`'s
        tuple), this step's row in them and how many steps are drawn; :meth:`advance` then counts the steps it took."""
        if self._row == len(self._adds):
            self._draw()
        if width != self._width:
            self._arrange(width)
        if self._turn_array is None:
            self._turn_array = np.array(self._turns, dtype=float).reshape(len(self._turns), len(self._adds), 4)
        places = np.array([at for at, _ in self._rotations], dtype=np.int64)
        return self._adds[self._row :], places, self._turn_array, self._row, len(self._adds) - self._row

    def advance(self, n: int) -> None:
        """``n`` steps' noise taken by the caller of :meth:`ahead` (at most its count)."""
        self._row += n

    def apply(self, v: np.ndarray) -> np.ndarray:
        """A copy of the inputs' vector ``v`` with this step's noise."""
        if self._row == len(self._adds):
            self._draw()
        if v.size != self._width:  # a longer vector than the groups (the reference after them): its rows widened
            self._arrange(v.size)
        row = self._row
        self._row = row + 1
        x = v + self._adds[row] if self._add_at else v.copy()
        for (at, _), turns in zip(self._rotations, self._turns, strict=True):
            x[at : at + 4] = turned(x[at : at + 4].tolist(), turns[row])
        return x
