"""The top platform's inertia with the added payload (unknown to the controller)."""

from __future__ import annotations

from dataclasses import dataclass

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


def payload_fraction(params: StewartParameters, t: float) -> float:
    """Share of the payload attached at time t: a linear ramp over ``payload.ramp_time``."""
    ramp = params.payload.ramp_time
    if ramp <= 0.0:
        return 1.0
    return float(np.clip(t / ramp, 0.0, 1.0))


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
