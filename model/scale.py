"""A platform's own scales, to which the plants' and the controller's tolerances are relative.

The pipeline serves platforms from a bench micro-hexapod (centimetres, a fraction of a kilogram, newtons) to a ship's
gangway (metres, tonnes, tens of kilonewtons). A tolerance written in metres or newtons holds at one of those scales
only; each tolerance of :mod:`model` is therefore a dimensionless fraction of one of the scales below, which every
platform derives from its parameter object:

- ``length`` [m]: the mean home leg length, the size of the mechanism (closure residuals, leg lengths within their
  stops, forward kinematics' convergence);
- ``lever`` [m]: the mean distance of the twelve anchors from their ring's centre, ``(r_T + r_B) / 2``, which turns
  J_T's rotation columns (metres per radian) into dimensionless ones like its translation columns
  (:func:`dimensionless_jacobian`): J_T's condition number, which decides whether a pose is near a singularity, is then
  the same for geometrically similar platforms of any size (both rings, not the top's alone: a top shrunk to a point
  stays singular). The controller FMU computes the same lever from its anchor parameters (fmu/CONTROLLER.md, step 6);
- ``stroke`` [m]: the actuators' stroke either side of home (bounded steps of the end-stop projection);
- ``mass`` [kg]: the top, its payload and the six legs, and ``force`` [N] their weight.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the parameter object's own checks use this module
    from model.parameters import StewartParameters

__all__ = ["PlatformScale", "anchor_lever", "dimensionless_jacobian", "jacobian_condition", "platform_scale"]


@dataclass(frozen=True)
class PlatformScale:
    """The characteristic length [m], rotation lever [m], stroke [m], mass [kg] and force [N] of a platform."""

    length: float
    lever: float
    stroke: float
    mass: float
    force: float


def platform_scale(params: StewartParameters) -> PlatformScale:
    """The scales of the platform ``params`` describes (see the module docstring)."""
    legs = params.legs
    mass = params.top.mass + params.payload.mass + 6.0 * (legs.cylinder_mass + legs.piston_mass)
    return PlatformScale(
        length=float(np.mean(params.home_leg_lengths)),
        lever=anchor_lever(params.top_anchors, params.base_anchors),
        stroke=legs.stroke,
        mass=mass,
        force=mass * params.gravity,
    )


def anchor_lever(top_anchors: np.ndarray, base_anchors: np.ndarray) -> float:
    """[m] the mean distance of the anchors (6 x 3 each, in their platform's frame) from their frame's origin."""
    return float(np.mean(np.linalg.norm(np.vstack((top_anchors, base_anchors)), axis=1)))


def dimensionless_jacobian(J_T: np.ndarray, params: StewartParameters) -> np.ndarray:
    """J_T (6 x 6, rows ``[n_i^T, (R_T a_i x n_i)^T]``) with its rotation columns divided by the anchors' lever."""
    scaled = np.array(J_T, dtype=float)
    scaled[:, 3:6] /= platform_scale(params).lever
    return scaled


def jacobian_condition(J_T: np.ndarray, params: StewartParameters, norm: float | None = None) -> float:
    """The condition number of :func:`dimensionless_jacobian` (``norm`` as :func:`numpy.linalg.cond`'s ``p``; inf when
    singular)."""
    cond = float(np.linalg.cond(dimensionless_jacobian(J_T, params), norm))
    return cond if np.isfinite(cond) else float("inf")
