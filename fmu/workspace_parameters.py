"""The workspace governor's parameters (the FMU's ``ws.*``, fmu/CONTROLLER.md step 0) and their start values from a
platform's parameters; the governor itself is :mod:`fmu.workspace`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.parameters import StewartParameters

__all__ = ["PRIORITIES", "GovernorParameters", "start_values"]

PRIORITIES: tuple[str, ...] = ("translation", "rotation")
"""``WorkspaceManagement.priority`` by its FMU code ``ws.priority`` = 0, 1: what rides with the deck first."""


@dataclass(frozen=True)
class GovernorParameters:
    """The FMU's ``ws.*`` parameters: on/off, priority code, usable leg range [m], margin [m], look-ahead [s],
    the fractions' rate limits rising and falling [1/s] and acceleration limit [1/s^2], the condition limit and the leg velocity
    limit [m/s] (0 = none)."""

    enabled: bool
    priority: int
    length_min: np.ndarray
    length_max: np.ndarray
    margin: float
    look_ahead: float
    rate: float
    release_rate: float
    acceleration: float
    cond_limit: float
    velocity_limit: float

    @classmethod
    def from_fmu(cls, values: dict[str, float | bool | int]) -> GovernorParameters:
        """From FMU names (:func:`start_values`' keys)."""
        return cls(
            enabled=bool(values["ws.enabled"]),
            priority=int(values["ws.priority"]),
            length_min=np.array([float(values[f"ws.length_min[{i + 1}]"]) for i in range(6)]),
            length_max=np.array([float(values[f"ws.length_max[{i + 1}]"]) for i in range(6)]),
            margin=float(values["ws.margin"]),
            look_ahead=float(values["ws.look_ahead"]),
            rate=float(values["ws.rate"]),
            release_rate=float(values["ws.release_rate"]),
            acceleration=float(values["ws.acceleration"]),
            cond_limit=float(values["ws.cond_limit"]),
            velocity_limit=float(values["ws.velocity_limit"]),
        )


def start_values(params: StewartParameters, configuration: str | None = None) -> dict[str, float | bool | int]:
    """The governor's FMU parameters for ``configuration`` (default ``params.controller.configuration``): the usable range is
    the home leg length +- ``legs.stroke``, the velocity limit ``legs.velocity_limit`` (0 when there is none)."""
    name = params.controller.configuration if configuration is None else configuration
    ws = params.controller.configurations[name].workspace
    l0, stroke = params.home_leg_lengths, params.legs.stroke
    values: dict[str, float | bool | int] = {"ws.enabled": ws.enabled, "ws.priority": PRIORITIES.index(ws.priority)}
    values.update({f"ws.length_min[{i + 1}]": float(l0[i] - stroke) for i in range(6)})
    values.update({f"ws.length_max[{i + 1}]": float(l0[i] + stroke) for i in range(6)})
    values.update(
        {
            "ws.margin": ws.margin,
            "ws.look_ahead": ws.look_ahead,
            "ws.rate": ws.rate,
            "ws.release_rate": ws.release_rate,
            "ws.acceleration": ws.acceleration,
            "ws.cond_limit": ws.cond_limit,
            "ws.velocity_limit": 0.0 if params.legs.velocity_limit is None else params.legs.velocity_limit,
        }
    )
    return values
