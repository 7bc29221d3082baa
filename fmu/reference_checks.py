"""The reference controller's checks, worded as the FMU words them (fmu/CONTROLLER.md, "Parameter checks"): the inputs at a
sample (step 1) and the parameters, each against :data:`fmu.variables.PARAMETER_RANGES`, with the rules across them that the
FMU applies at fmi2ExitInitializationMode (a usable leg range, the resonators below the Nyquist frequency)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fmu.variables import check_parameter
from fmu.workspace import GovernorParameters
from model import kinematics as kin
from model.signals import INPUTS, ControllerInputs

__all__ = [
    "QUATERNION_TOLERANCE",
    "ControllerInputError",
    "check_all",
    "check_nyquist",
    "check_tracked_nyquist",
    "check_value",
    "checked_schedule",
    "checked_workspace",
    "leg_values",
    "validated_inputs",
]

QUATERNION_TOLERANCE = kin.UNIT_QUATERNION_TOLERANCE  # | |q| - 1 | accepted (and renormalised) at the inputs


class ControllerInputError(ValueError):
    """An input the controller cannot use; the message names the FMU variable and its value."""


def validated_inputs(inputs: ControllerInputs) -> dict[str, np.ndarray]:
    """Step 1: finite values of the right size; quaternions renormalised within the tolerance."""
    out = {}
    for g in INPUTS:
        attr, name, size = g.attr, g.name, g.size
        try:
            x = np.asarray(getattr(inputs, attr), dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ControllerInputError(f"{name}: not a vector of numbers: {getattr(inputs, attr)!r}") from None
        if x.size != size:
            raise ControllerInputError(f"{name}: expected {size} values, got {x.size}: {x.tolist()}")
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise ControllerInputError(f"{name}[{bad[0] + 1}] = {x[bad[0]]} is not finite ({name} = {x.tolist()})")
        if g.quaternion:
            norm = float(np.linalg.norm(x))
            if abs(norm - 1.0) > QUATERNION_TOLERANCE:
                raise ControllerInputError(
                    f"{name} = {x.tolist()} has norm {norm:.6g}; a unit quaternion within {QUATERNION_TOLERANCE:g} is required"
                )
            x = x / norm
        out[attr] = x
    return out


def check_value(name: str, x: float) -> None:
    """The FMU's own range check of a parameter (fmi2SetReal / fmi2SetInteger, :data:`fmu.variables.PARAMETER_RANGES`),
    with its wording."""
    try:
        check_parameter(name, x)
    except ValueError as exc:
        raise ControllerInputError(str(exc)) from None


def check_all(name: str, values: np.ndarray) -> None:
    """:func:`check_value` of every element of a parameter group, named as in the FMU (``K[2,7]``, ``anchor.top[3,1]``)."""
    values = np.asarray(values, dtype=float)
    for index in np.ndindex(values.shape):
        check_value(f"{name}[{','.join(str(i + 1) for i in index)}]", float(values[index]))


def leg_values(name: str, values: np.ndarray) -> np.ndarray:
    """Six per-leg values of the parameter group ``name``, each checked as the FMU does."""
    x = np.asarray(values, dtype=float).reshape(-1)
    if x.size != 6:
        raise ControllerInputError(f"{name}: expected 6 values (one per leg), got {x.size}: {x.tolist()}")
    check_all(name, x)
    return x


def checked_workspace(g: GovernorParameters) -> GovernorParameters:
    """The governor's parameters, each checked as the FMU does, and the rule across them (a usable range left)."""
    check_value("ws.priority", g.priority)
    check_all("ws.length_min", g.length_min)
    check_all("ws.length_max", g.length_max)
    for name in ("margin", "look_ahead", "rate", "release_rate", "acceleration", "cond_limit", "velocity_limit"):
        check_value(f"ws.{name}", getattr(g, name))
    for i in range(6):
        if not g.length_min[i] + g.margin < g.length_max[i] - g.margin:
            raise ControllerInputError(
                f"ws.length_min[{i + 1}] = {g.length_min[i]:.16g} m and ws.length_max[{i + 1}] = {g.length_max[i]:.16g} m leave no "
                f"usable range with ws.margin = {g.margin:.16g} m"
            )
    return g


def checked_schedule(ratios: Sequence[float], K_nodes: np.ndarray | None) -> tuple[tuple[float, ...], np.ndarray | None]:
    """The rotation gains' schedule (fmu/CONTROLLER.md, step 5), each value checked as the FMU does and its nodes ascending
    strictly (the FMU's rule at fmi2ExitInitializationMode, same wording); ((), None) without one."""
    if K_nodes is None or not len(ratios):
        return (), None
    K = np.asarray(K_nodes, dtype=float).reshape(len(ratios), 3, -1)
    check_all("rot.schedule_ratio", np.asarray(ratios, dtype=float))
    check_all("rot.schedule_K", K.reshape(len(ratios), -1))
    check_value("rot.schedule_nodes", len(ratios))
    for i in range(1, len(ratios)):
        if not ratios[i] > ratios[i - 1]:
            raise ControllerInputError(
                f"rot.schedule_ratio[{i + 1}] = {ratios[i]:.16g} must be above rot.schedule_ratio[{i}] = {ratios[i - 1]:.16g}: the "
                f"schedule's {len(ratios)} nodes must ascend strictly"
            )
    return tuple(float(r) for r in ratios), K


def check_velocity_blend(T: float, blend: float) -> None:
    """ff.velocity_blend T <= 1 (step 7a's blend takes at most the whole measurement; the FMU's check, same wording)."""
    if not blend * T <= 1.0:
        raise ControllerInputError(
            f"ff.velocity_blend = {blend:.16g} rad/s: ff.velocity_blend * T = {blend * T:.16g} must be <= 1 (T = {T:.16g} s)"
        )


def check_nyquist(T: float, ratios: Sequence[float], sigma_r: float) -> None:
    """sigma_r <= 0.5 pi / T and rot.ratio[h] sigma_r < pi / T (the FMU's checks at fmi2ExitInitializationMode, same wording)."""
    nyquist = math.pi / T
    if not sigma_r <= 0.5 * math.pi / T:
        raise ControllerInputError(
            f"sigma_r = {sigma_r:.16g} rad/s must be <= 0.5 pi / T = {0.5 * math.pi / T:.16g} rad/s: the resonator at "
            f"2 sigma_r would be above the Nyquist frequency (T = {T:.16g} s)"
        )
    for h, r in enumerate(ratios):
        if not r * sigma_r < nyquist:
            raise ControllerInputError(
                f"rot.ratio[{h + 1}] = {r:.16g}: rot.ratio[{h + 1}] * sigma_r = {r * sigma_r:.16g} rad/s is at or above the Nyquist "
                f"frequency pi / T = {nyquist:.16g} rad/s (sigma_r = {sigma_r:.16g} rad/s, T = {T:.16g} s)"
            )


def check_tracked_nyquist(T: float, ratios: Sequence[float], sigma_r: float, max_ratio: float) -> None:
    """The same rules at the top of the deck-frequency estimate's range, ``freq.max_ratio * sigma_r`` (the FMU's wording)."""
    top, nyquist = max_ratio * sigma_r, math.pi / T
    if not top <= 0.5 * nyquist:
        raise ControllerInputError(
            f"freq.max_ratio = {max_ratio:.16g}: freq.max_ratio * sigma_r = {top:.16g} rad/s must be <= 0.5 pi / T = "
            f"{0.5 * nyquist:.16g} rad/s: the resonator at 2 freq.max_ratio sigma_r would be above the Nyquist frequency "
            f"(sigma_r = {sigma_r:.16g} rad/s, T = {T:.16g} s)"
        )
    for h, r in enumerate(ratios):
        if not r * max_ratio * sigma_r < nyquist:
            raise ControllerInputError(
                f"rot.ratio[{h + 1}] = {r:.16g} with freq.max_ratio = {max_ratio:.16g}: rot.ratio[{h + 1}] * freq.max_ratio * "
                f"sigma_r = {r * max_ratio * sigma_r:.16g} rad/s is at or above the Nyquist frequency pi / T = {nyquist:.16g} "
                f"rad/s (sigma_r = {sigma_r:.16g} rad/s, T = {T:.16g} s)"
            )
