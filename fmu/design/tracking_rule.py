"""The deck-frequency estimator's settings for a platform file (fmu/CONTROLLER.md, step 12; fmu/DESIGN_NOTES.md).

* **range**: ``sea.frequency_range`` in multiples of ``sigma_p`` (``min_ratio = lo / sigma_p``,
  ``max_ratio = hi / sigma_p``); the schema's default, the point ``[sigma_p, sigma_p]``, says the sea does not move
  off its design frequency, so tracking is off (the fixed-frequency controller, bit for bit; the settings below are
  still this platform's, for a user who turns ``freq.track`` on with a range of their own);
* **scale**: the estimator's floor ``min_amplitude`` [m/s] is a leg rate, so it is taken as
  :data:`MIN_AMPLITUDE_FRACTION` of the peak leg rate this platform's design sea causes with the top held
  (:func:`fmu.design.feasibility.check_feasibility`'s leg lengths); the adaptation gain and the rate bound are
  rates [1/s], so they scale with ``sigma_p`` (:data:`GAIN_PER_SIGMA`, :data:`RATE_PER_SIGMA`): the same speed per
  radian of sea phase on every platform. The band-pass damping is dimensionless and kept.

The three constants are the shipped estimator's (:class:`model.parameters.FrequencyTracking`) on the paper platform's
sea, so that platform gets the shipped settings back.
"""

from __future__ import annotations

import numpy as np

from fmu.design.feasibility import Feasibility
from fmu.design.platform import Platform
from model.parameters import FrequencyTracking

__all__ = ["GAIN_PER_SIGMA", "MIN_AMPLITUDE_FRACTION", "RATE_PER_SIGMA", "frequency_tracking", "sea_leg_rate"]

_SHIPPED = FrequencyTracking()
_PAPER_SIGMA_P = 0.4 * np.pi  # [rad/s] the sea the shipped settings were tuned on
MIN_AMPLITUDE_FRACTION = 0.0345
"""the floor as a fraction of the sea's peak deck leg rate (the shipped 2 mm/s over the paper sea's 58 mm/s)."""
GAIN_PER_SIGMA = _SHIPPED.gain / _PAPER_SIGMA_P
"""the FLL's adaptation gain [1/s] per rad/s of sigma_p."""
RATE_PER_SIGMA = _SHIPPED.max_rate / _PAPER_SIGMA_P
"""the bound on the rate of change of sigma_hat / sigma_r [1/s] per rad/s of sigma_p."""


def sea_leg_rate(feasibility: Feasibility) -> float:
    """[m/s] the largest leg rate the design sea causes with the top held at home."""
    return float(np.max(np.abs(np.gradient(feasibility.excursion, feasibility.times, axis=0))))


def frequency_tracking(platform: Platform, feasibility: Feasibility) -> FrequencyTracking:
    """The estimator's settings for this platform and its sea (module docstring)."""
    sea = platform.sea
    lo, hi = sea.band
    return FrequencyTracking(
        track=hi > lo,
        min_ratio=min(1.0, lo / sea.sigma_p),  # min / max: rounding of a bound given as sigma_p itself
        max_ratio=max(1.0, hi / sea.sigma_p),
        gain=GAIN_PER_SIGMA * sea.sigma_p,
        bandwidth=_SHIPPED.bandwidth,
        max_rate=RATE_PER_SIGMA * sea.sigma_p,
        min_amplitude=MIN_AMPLITUDE_FRACTION * sea_leg_rate(feasibility),
    )
