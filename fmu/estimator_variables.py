"""The FMU parameters of the controller's online estimators: the deck-frequency estimator (fmu/CONTROLLER.md, step 12),
the feed-forward estimates' adaptation (step 14) and step 7a's blend of the deck's velocity; rows for the variable table
of :mod:`fmu.variables` (which declares their ranges)."""

from __future__ import annotations

from typing import Literal

from model.parameters import StewartParameters

__all__ = ["EstimatorParameter", "estimator_parameters"]

EstimatorParameter = tuple[str, str, float, str | None, str, Literal["Real", "Boolean"]]
"""(FMU name, ControllerParams field, start value, unit, description, type)."""

_FREQUENCY: dict[str, tuple[str | None, str]] = {
    "min_ratio": (None, "lower bound of the deck-frequency estimate, in multiples of sigma_r"),
    "max_ratio": (None, "upper bound of the deck-frequency estimate, in multiples of sigma_r"),
    "gain": (None, "the frequency-locked loop's adaptation gain"),
    "bandwidth": (None, "band-pass damping of each leg's generalised integrator in the frequency-locked loop"),
    "max_rate": ("1/s", "largest rate of change of the resonators' frequency, in multiples of sigma_r per second"),
    "min_amplitude": ("m/s", "deck leg-rate amplitude below which the frequency-locked loop stops adapting"),
}

_ADAPTATION: dict[str, tuple[str | None, str]] = {
    "gain": ("1/s", "rate of the feed-forward estimates' adaptation for a well-excited estimate"),
    "cutoff": ("rad/s", "corner of the high-pass on the adaptation's regressor and asked wrench"),
    "min_ratio": (None, "lower bound of each adapted leg estimate, in multiples of its design value"),
    "max_ratio": (None, "upper bound of each adapted leg estimate, in multiples of its design value"),
    "min_excitation": ("N", "regressor amplitude below which the feed-forward estimates stop adapting"),
}


def estimator_parameters(params: StewartParameters) -> list[EstimatorParameter]:
    """The rows in value-reference order: ``freq.track`` and ``freq.*``, ``adapt.enabled`` and ``adapt.*``, ``ff.velocity_blend``."""
    c = params.controller
    f, a = c.frequency, c.adaptation
    rows: list[EstimatorParameter] = [
        (
            "freq.track",
            "params.freq_track",
            1.0 if f.track else 0.0,
            None,
            "the resonators follow the deck frequency estimated from base.v, base.omega (0: sigma_r, fixed)",
            "Boolean",
        )
    ]
    rows += [(f"freq.{n}", f"params.freq_{n}", float(getattr(f, n)), unit, text, "Real") for n, (unit, text) in _FREQUENCY.items()]
    rows.append(
        (
            "adapt.enabled",
            "params.adapt",
            1.0 if a.enabled else 0.0,
            None,
            "the feed-forward's leg estimates adapt online (0: the ff.* design values)",
            "Boolean",
        )
    )
    rows += [(f"adapt.{n}", f"params.adapt_{n}", float(getattr(a, n)), unit, text, "Real") for n, (unit, text) in _ADAPTATION.items()]
    rows.append(
        (
            "ff.velocity_blend",
            "params.deck_velocity_blend",
            float(c.deck_velocity_blend),
            "rad/s",
            "base_twist_source 2: corner of the blends of base.v with the integrated base.a and base.q with the integrated "
            "base.omega (0 = both as given)",
            "Real",
        )
    )
    return rows
