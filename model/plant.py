"""The interface every plant offers to the co-simulation master.

A plant holds its state at time ``t``; the master reads :meth:`Plant.outputs`, computes
leg forces, and calls :meth:`Plant.step` to integrate ``[t, t + H]`` with the forces
held. ``lock_legs`` switches to the paper's uncontrolled baseline (legs held at a
length), ``lock_legs(None)`` back to force control; ``reset`` returns to the constructed state. The signals themselves
(:class:`model.signals.PlantOutputs`, ...) live in :mod:`model.signals`.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from model.end_stops import contact_tolerance
from model.parameters import StewartParameters
from model.signals import PlantOutputs

__all__ = [
    "EndStopMonitor",
    "Plant",
    "PlantDivergedError",
    "PlantInputError",
    "check_forces",
    "check_step",
    "split_step",
]


class PlantInputError(ValueError):
    """Bad input handed to a plant (names the argument and the value)."""


class PlantDivergedError(FloatingPointError):
    """The plant's state became non-finite during a step (leg forces or step far beyond the model's range); the state is left
    as it was before that step."""


class Plant(Protocol):
    """A Stewart-platform plant, swappable in the master (``multibody`` or ``rigid``)."""

    params: StewartParameters

    @property
    def t(self) -> float:
        """[s] the plant's time (read-only: the plants advance it in :meth:`step`)."""
        ...

    def outputs(self) -> PlantOutputs: ...

    def step(self, forces: np.ndarray, H: float) -> None: ...

    def lock_legs(self, lengths: np.ndarray | None) -> None: ...

    def reset(self) -> None:
        """Back to the state the constructor left: its start time, the legs free, no end-stop entries, nothing of an
        earlier run kept (a campaign runs its next case with the same plant on it)."""
        ...


def check_forces(forces: object) -> np.ndarray:
    """The leg forces as a float array of shape (6,), or a :class:`PlantInputError`."""
    f = np.asarray(forces, dtype=float)
    if f.shape != (6,):
        raise PlantInputError(f"forces: expected shape (6,), got {f.shape}")
    # a NaN or inf makes the sum non-finite (a plain-float sum of six numbers costs a third of numpy's); the elementwise
    # test only then (finite forces can overflow the sum)
    if not math.isfinite(sum(f.tolist())) and not np.all(np.isfinite(f)):
        raise PlantInputError(f"forces: non-finite leg force(s) {f.tolist()}")
    return f


def check_step(H: float) -> float:
    """The communication step as a positive finite float, or a :class:`PlantInputError`."""
    if not (isinstance(H, int | float) and math.isfinite(H) and H > 0):
        raise PlantInputError(f"H: the step must be a positive finite number of seconds, got {H!r}")
    return float(H)


def split_step(H: float, substep: float) -> tuple[int, float]:
    """The fewest equal substeps of at most ``substep`` [s] that cover ``H``: (count, length)."""
    n = max(1, math.ceil(H / substep - 1e-9))
    return n, H / n


class EndStopMonitor:
    """Marks the legs on their end stop (``|l - l0| >= stroke - tolerance``, :func:`model.end_stops.contact_tolerance`: the
    plants put a leg that passes it back on it, :mod:`model.end_stops`) and counts the entries onto a stop."""

    def __init__(self, params: StewartParameters) -> None:
        self._l0 = params.home_leg_lengths.tolist()
        self._stroke = params.legs.stroke - contact_tolerance(params)
        self._now = [False] * 6
        self._any = False
        self.active = np.zeros(6, dtype=bool)
        self.hits = 0
        self.outputs = np.zeros(7)
        """the flags (1.0 on a stop) then the count, as the plant's outputs hold them (:data:`model.signals.PLANT_FIELDS`)."""

    @property
    def any_active(self) -> bool:
        """True while some leg is marked on its stop."""
        return self._any

    def update(self, lengths: np.ndarray) -> None:
        # plain floats: called at every substep, where six numpy calls on 6-vectors cost several times the arithmetic
        stroke, before = self._stroke, self._now
        now = [abs(x - x0) >= stroke for x, x0 in zip(lengths.tolist(), self._l0, strict=True)]
        if now != before:
            self.hits += sum(1 for a, b in zip(now, before, strict=True) if a and not b)
            self._now, self._any = now, any(now)
            self.active = np.array(now)
            self.outputs = np.array([*now, self.hits], dtype=float)
