"""The FMU's parameter values of a named controller configuration (its rotation gains and feed-forward).

One FMU serves every configuration: the configuration-dependent parameters are ordinary FMU parameters, and
:func:`configuration_start_values` gives their values by FMU name (the FMU's start values are the default
configuration's; the SSP's parameter sets and a scenario's run of another configuration pass the others).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmu.design.gains import GAINS_FILE, rotation_gains
from fmu.design.rotation import SCHEDULE_NODES, RotationGains
from fmu.feedforward import leg_inertia_estimates
from fmu.workspace import start_values as workspace_start_values
from model.parameters import RESONATORS, RotationDesign, StewartParameters

__all__ = ["BASE_TWIST_SOURCES", "configuration_start_values", "rotation_parameter_values", "schedule_parameter_values"]

BASE_TWIST_SOURCES: tuple[str, ...] = ("off", "poses", "inputs")
"""``FeedForward.base_twist_source`` by its FMU code: ``base_twist_source`` = 0, 1, 2 (fmu/CONTROLLER.md, step 7b)."""


def rotation_parameter_values(
    rotation: RotationGains,
    internal_model: bool | None = None,
    ff_damping: float = 0.0,
    base_twist_source: int = 0,
    ff_cylinder_mass: float = 0.0,
    ff_piston_mass: float = 0.0,
) -> dict[str, float | bool | int]:
    """The rotation and feed-forward parameters by FMU name for these gains (fmu/CONTROLLER.md, steps 5, 7b, 7c, 10).

    ``internal_model`` defaults to whether ``rotation`` has resonators; without them the ratios are the valid
    placeholders ``RotationDesign().ratios`` and ``rot.K`` is zero.
    """
    k1, k2 = np.asarray(rotation.k1, dtype=float).reshape(3), np.asarray(rotation.k2, dtype=float).reshape(3)
    if rotation.ratios:
        ratios, K_res = tuple(rotation.ratios), np.asarray(rotation.K_res, dtype=float).reshape(3, 2 * len(rotation.ratios))
    else:
        ratios, K_res = tuple(RotationDesign().ratios), np.zeros((3, 2 * RESONATORS))
    if len(ratios) != RESONATORS:
        raise ValueError(f"rotation: expected {RESONATORS} resonator ratios or none, got {ratios}")
    values: dict[str, float | bool | int] = {}
    values.update({f"k1[{j + 1}]": float(k1[j]) for j in range(3)})
    values.update({f"k2[{j + 1}]": float(k2[j]) for j in range(3)})
    values["rot.internal_model"] = bool(rotation.internal_model if internal_model is None else internal_model)
    values.update({f"rot.ratio[{h + 1}]": float(ratios[h]) for h in range(RESONATORS)})
    values.update({f"rot.K[{i + 1},{j + 1}]": float(K_res[i, j]) for i in range(3) for j in range(2 * RESONATORS)})
    values.update(schedule_parameter_values(rotation))
    values["ff.damping"] = float(ff_damping)
    values["base_twist_source"] = int(base_twist_source)
    values["ff.cylinder_mass"] = float(ff_cylinder_mass)
    values["ff.piston_mass"] = float(ff_piston_mass)
    return values


def schedule_parameter_values(rotation: RotationGains) -> dict[str, float | bool | int]:
    """``rot.schedule_nodes``, ``rot.schedule_ratio[m]``, ``rot.schedule_K[m,c]`` (``c`` over rot.K's elements, row-major)
    for the gains' schedule over the deck frequency (fmu/CONTROLLER.md, step 5); unused nodes at ratio 1 with zero gains."""
    n = len(rotation.schedule_ratios) if rotation.schedule_K is not None else 0
    ratios = [*rotation.schedule_ratios[:n], *([1.0] * (SCHEDULE_NODES - n))]
    K = np.zeros((SCHEDULE_NODES, 3 * 2 * RESONATORS))
    if n:
        K[:n] = np.asarray(rotation.schedule_K, dtype=float).reshape(n, -1)
    values: dict[str, float | bool | int] = {"rot.schedule_nodes": n}
    values.update({f"rot.schedule_ratio[{m + 1}]": float(ratios[m]) for m in range(SCHEDULE_NODES)})
    values.update({f"rot.schedule_K[{m + 1},{c + 1}]": float(K[m, c]) for m in range(SCHEDULE_NODES) for c in range(K.shape[1])})
    return values


def configuration_start_values(
    params: StewartParameters, configuration: str | None = None, gains_file: Path = GAINS_FILE
) -> dict[str, float | bool | int]:
    """Every configuration-dependent FMU parameter by name for ``configuration`` (default ``params.controller.configuration``).

    The rotation gains of ``gains_file`` (:func:`fmu.design.gains.rotation_gains`; default the committed design), the
    configuration's feed-forward and its workspace management (:func:`fmu.workspace.start_values`); pass the result as
    parameter values to run another configuration on the same FMU.
    """
    name = params.controller.configuration if configuration is None else configuration
    rotation = rotation_gains(params, name, gains_file)
    ff = params.controller.configurations[name].feed_forward
    source = BASE_TWIST_SOURCES.index(ff.base_twist_source)
    values = rotation_parameter_values(rotation, rotation.internal_model, ff.damping, source, ff.cylinder_mass, ff.piston_mass)
    values["ff.leg_inertia"] = bool(ff.leg_inertia)
    values["ff.cylinder_inertia"], values["ff.piston_inertia"] = leg_inertia_estimates(params, ff.cylinder_mass, ff.piston_mass)
    values["jacobian_lead"] = float(params.controller.configurations[name].jacobian_lead)
    return {**values, **workspace_start_values(params, name)}
