"""The feed-forward estimates' adaptation settings for a platform file (fmu/CONTROLLER.md, step 14; fmu/DESIGN_NOTES.md).

* **rates**: the adaptation gain [1/s] and the high-pass corner [rad/s] scale with ``sigma_p``
  (:data:`GAIN_PER_SIGMA`, :data:`CUTOFF_PER_SIGMA`): the same speed and the same filtering per radian of sea phase on
  every platform;
* **scale**: the excitation floor ``min_excitation`` [N] is a force on the regressor's scale, which grows with the legs'
  weight, so it is :data:`MIN_EXCITATION_PER_LEG_WEIGHT` of the six legs' weight ``6 (m_c + m_p) g``;
* the bounds ``[min_ratio, max_ratio]`` are multiples of the design estimates and kept.

The constants are the shipped settings (:class:`model.parameters.FeedForwardAdaptation`) on the paper platform (its sea's
sigma_p = 0.4 pi rad/s, its legs' 0.3 kg each), so that platform gets the shipped settings back.
"""

from __future__ import annotations

import math

from fmu.design.platform import Platform
from model.parameters import FeedForwardAdaptation, StewartParameters

__all__ = ["CUTOFF_PER_SIGMA", "GAIN_PER_SIGMA", "MIN_EXCITATION_PER_LEG_WEIGHT", "feed_forward_adaptation"]

_SHIPPED = FeedForwardAdaptation()
_PAPER_SIGMA_P = 0.4 * math.pi  # [rad/s] the sea the shipped settings were tuned on
_PAPER = StewartParameters()
GAIN_PER_SIGMA = _SHIPPED.gain / _PAPER_SIGMA_P
"""the adaptation gain [1/s] per rad/s of sigma_p."""
CUTOFF_PER_SIGMA = _SHIPPED.cutoff / _PAPER_SIGMA_P
"""the high-pass corner in multiples of sigma_p."""
MIN_EXCITATION_PER_LEG_WEIGHT = _SHIPPED.min_excitation / (6.0 * (_PAPER.legs.cylinder_mass + _PAPER.legs.piston_mass) * _PAPER.gravity)
"""the excitation floor as a fraction of the six legs' weight."""


def feed_forward_adaptation(platform: Platform) -> FeedForwardAdaptation:
    """The adaptation's settings for this platform and its sea (module docstring)."""
    sigma_p = platform.sea.sigma_p
    params = platform.parameters()
    legs = params.legs
    return FeedForwardAdaptation(
        gain=GAIN_PER_SIGMA * sigma_p,
        cutoff=CUTOFF_PER_SIGMA * sigma_p,
        min_ratio=_SHIPPED.min_ratio,
        max_ratio=_SHIPPED.max_ratio,
        min_excitation=MIN_EXCITATION_PER_LEG_WEIGHT * 6.0 * (legs.cylinder_mass + legs.piston_mass) * params.gravity,
    )
