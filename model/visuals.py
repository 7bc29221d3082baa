"""The drawn geometry: the sizes the URDF, the MJCF and the animation draw that the dynamics never read.

One home for them, so the three drawings agree. The plates are discs of the anchor radius plus
:data:`PLATE_MARGIN`. A leg is drawn as two bodies of one length (:func:`leg_visual`): the cylinder
from the base anchor B_i up, the piston from the top anchor T_i down, each
``VISUAL_LENGTH_FRACTION * min(l0 - stroke)`` long, so that neither pokes through the other plate at
the shortest leg. They overlap over the whole stroke ``l0 +- stroke`` while ``stroke`` is below about
0.31 l0 (``2 * 0.95 (l0 - s) > l0 + s``); a longer stroke (which the dynamics allow up to l0 / 2,
:class:`model.parameters.StewartParameters`) is still drawn, with a visible gap at long extensions
(:attr:`LegVisual.gap_above`): two rigid bodies cannot span a stroke beyond l0 / 3 without one of them
poking through a plate, which looks worse. A drawing never rejects parameters the dynamics accept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.parameters import BasePlatform, StewartParameters, TopPlatform

__all__ = ["MATERIALS", "PLATE_MARGIN", "VISUAL_LENGTH_FRACTION", "LegVisual", "leg_visual", "plate_radius"]

PLATE_MARGIN = 0.015
"""[m] visual plate radius beyond the anchor ring."""
VISUAL_LENGTH_FRACTION = 0.95
"""visual cylinder and piston length as a fraction of the shortest leg ``l0 - stroke``."""
MATERIALS = (("deck", "0.35 0.38 0.42 1"), ("top", "0.85 0.55 0.15 1"), ("cylinder", "0.25 0.45 0.75 1"), ("piston", "0.82 0.82 0.85 1"))
"""(name, RGBA) of the URDF's and the MJCF's materials."""


@dataclass(frozen=True)
class LegVisual:
    """[m] visual lengths of a leg's two bodies (the same for all six legs)."""

    cylinder_length: float
    piston_length: float

    @property
    def gap_above(self) -> float:
        """[m] the leg length above which cylinder and piston no longer overlap (a visible gap)."""
        return self.cylinder_length + self.piston_length

    def overlap(self, leg_length: float | np.ndarray) -> float | np.ndarray:
        """[m] axial overlap of cylinder and piston at a leg length (negative = visible gap)."""
        return self.gap_above - np.asarray(leg_length)


def leg_visual(params: StewartParameters) -> LegVisual:
    """Cylinder and piston lengths: each ``VISUAL_LENGTH_FRACTION`` of the shortest leg ``min(l0 - stroke)``."""
    length = VISUAL_LENGTH_FRACTION * float(np.min(params.home_leg_lengths - params.legs.stroke))
    return LegVisual(length, length)


def plate_radius(plate: BasePlatform | TopPlatform) -> float:
    """[m] the drawn radius of a plate (base or top): its anchor radius plus :data:`PLATE_MARGIN`."""
    return plate.radius + PLATE_MARGIN
