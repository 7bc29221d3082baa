"""The top platform's inertia with the added payload (unknown to the controller)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import overload

import numpy as np

from model.kinematics import skew
from model.parameters import StewartParameters

__all__ = ["BodyInertia", "payload_fraction", "top_with_payload"]


@dataclass(frozen=True)
class BodyInertia:
    """mass [kg], com [m] in the top frame, inertia [kg m^2] about the top centre, top frame."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@overload
def payload_fraction(params: StewartParameters, t: float) -> float: ...
@overload
def payload_fraction(params: StewartParameters, t: np.ndarray) -> np.ndarray: ...
def payload_fraction(params: StewartParameters, t: float | np.ndarray) -> float | np.ndarray:
    """Share of the payload attached at time t [s] (a float, or an array of times): a linear ramp over ``payload.ramp_time``."""
    ramp = params.payload.ramp_time
    if isinstance(t, np.ndarray):
        return np.ones_like(t, dtype=float) if ramp <= 0.0 else np.clip(t / ramp, 0.0, 1.0)
    return 1.0 if ramp <= 0.0 else float(np.clip(t / ramp, 0.0, 1.0))


def top_with_payload(params: StewartParameters, t: float) -> BodyInertia:
    """Top platform plus the payload share at t, as one rigid body (parallel-axis theorem)."""
    k = payload_fraction(params, t)
    m_top = params.top.mass
    m_pl = k * params.payload.mass
    c_pl = np.asarray(params.payload.offset, dtype=float)
    mass = m_top + m_pl
    com = m_pl * c_pl / mass
    S = skew(c_pl)
    inertia = np.diag(params.top.inertia) + k * np.diag(params.payload.inertia) - m_pl * S @ S
    return BodyInertia(mass, com, inertia)
