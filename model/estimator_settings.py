"""Settings of the controller's online estimators (part of :class:`model.parameters.ControllerDesign`): the deck-frequency
estimator (fmu/CONTROLLER.md, step 12) and the feed-forward estimates' adaptation (step 14)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["FeedForwardAdaptation", "FrequencyTracking"]


class _Settings(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class FrequencyTracking(_Settings):
    """The internal model that follows the sea (fmu/CONTROLLER.md, step 12; :mod:`fmu.frequency`): a frequency-locked loop on
    the deck's leg rates re-tunes the translation and rotation resonators at every sample, within a design range of
    sigma_r and at a bounded rate. ``track = False`` keeps the fixed sigma_r (bit for bit the fixed-frequency controller).
    The loop needs the deck's twist (a configuration's ``base_twist_source``); without one it stays at sigma_r."""

    track: bool = Field(True, description="re-tune the resonators to the estimated deck frequency")
    min_ratio: float = Field(0.7, ge=0.01, le=1.0, description="lower bound of the estimate, in multiples of sigma_r")
    max_ratio: float = Field(1.4, ge=1.0, le=100.0, description="upper bound of the estimate, in multiples of sigma_r")
    gain: float = Field(0.2, ge=0.0, le=100.0, description="the frequency-locked loop's adaptation gain")
    bandwidth: float = Field(0.3, ge=1e-3, le=10.0, description="band-pass damping k of each leg's generalised integrator")
    max_rate: float = Field(0.03, ge=0.0, le=10.0, description="[1/s] largest rate of change of sigma_hat / sigma_r")
    min_amplitude: float = Field(2e-3, ge=1e-9, le=1e3, description="[m/s] leg-rate amplitude below which the loop stops adapting")


class FeedForwardAdaptation(_Settings):
    """The feed-forward's leg estimates adapted online (fmu/CONTROLLER.md, step 14; :mod:`fmu.adaptation`), within
    ``[min_ratio, max_ratio]`` x the design; ``enabled = False`` or ``gain = 0``: the design feed-forward, bit for bit."""

    enabled: bool = Field(True, description="adapt the feed-forward's leg estimates online")
    gain: float = Field(0.1, ge=0.0, le=100.0, description="[1/s] the adaptation's rate for a well-excited estimate")
    cutoff: float = Field(0.5, gt=0.0, le=1e3, description="[rad/s] corner of the high-pass on the regressor and the asked wrench")
    min_ratio: float = Field(0.25, gt=0.0, le=1.0, description="lower bound of each estimate, in multiples of its design value")
    max_ratio: float = Field(4.0, ge=1.0, le=100.0, description="upper bound of each estimate, in multiples of its design value")
    min_excitation: float = Field(0.03, ge=1e-12, le=1e9, description="[N] regressor amplitude below which the estimates stop adapting")
