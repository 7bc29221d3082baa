"""The FMU's variables: one table, generated from the parameter object, with the parameters' ranges.

One table (:func:`fmu_variables`, its inputs and outputs from :mod:`model.signals`) is the
source of truth for the FMI interface: the XMLs (:mod:`fmu.fmi2`, :mod:`fmu.fmi3`) and the C
variable table written by :mod:`fmu.build` all come from it, so value references, names and
start values cannot drift apart (``tests/test_fmu_build.py`` still cross-checks the built
binary against the XML).

Value references are the positions in the table (0-based). Names follow DESIGN.md
"Conventions": ``top.q[1]`` is eta, ``K[i,j]`` is row i (force axis x, y, z), column j
(augmented state, eq. 16 order) of the gain of eq. (20). The configuration-dependent start
values come from :mod:`fmu.configuration_values`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from fmu.configuration_values import configuration_start_values
from fmu.design.gains import GAINS_FILE, translation_gain
from fmu.design.rotation import SCHEDULE_NODES
from fmu.estimator_variables import estimator_parameters
from fmu.leg_gravity import leg_com_distances
from model.parameters import RESONATORS, StewartParameters
from model.signals import INPUTS, OUTPUTS

__all__ = ["MODEL_IDENTIFIER", "PARAMETER_RANGES", "FmuVariable", "check_parameter", "fmu_variables"]

MODEL_IDENTIFIER = "StewartController"

PARAMETER_RANGES: dict[str, tuple[float, float]] = {
    "T": (1e-5, 1.0),
    "K": (-1e15, 1e15),
    "sigma_r": (1e-3, 0.5 * math.pi / 1e-5),
    "k1": (0.0, 1e15),
    "k2": (0.0, 1e15),
    "rot.ratio": (1e-3, 1e3),
    "rot.K": (-1e15, 1e15),
    "rot.schedule_nodes": (0, SCHEDULE_NODES),
    "rot.schedule_ratio": (1e-3, 1e3),
    "rot.schedule_K": (-1e15, 1e15),
    "ff.damping": (0.0, 1e12),
    "base_twist_source": (0, 2),
    "ff.cylinder_mass": (0.0, 1e6),
    "ff.piston_mass": (0.0, 1e6),
    "ff.cylinder_com_from_base": (0.0, 100.0),
    "ff.piston_com_from_top": (0.0, 100.0),
    "ff.cylinder_inertia": (0.0, 1e6),
    "ff.piston_inertia": (0.0, 1e6),
    "freq.min_ratio": (0.01, 1.0),
    "freq.max_ratio": (1.0, 100.0),
    "freq.gain": (0.0, 100.0),
    "freq.bandwidth": (1e-3, 10.0),
    "freq.max_rate": (0.0, 10.0),
    "freq.min_amplitude": (1e-9, 1e3),
    "ff.velocity_blend": (0.0, 1e3),
    "adapt.gain": (0.0, 100.0),
    "adapt.cutoff": (1e-9, 1e3),
    "adapt.min_ratio": (1e-9, 1.0),
    "adapt.max_ratio": (1.0, 100.0),
    "adapt.min_excitation": (1e-12, 1e9),
    "m_design": (1e-3, 1e6),
    "g": (0.0, 100.0),
    "f_max": (1e-3, 1e9),
    "cond_max": (1.0, 1e12),
    "jacobian_lead": (0.0, 2.0),
    "anchor.top": (-100.0, 100.0),
    "anchor.base": (-100.0, 100.0),
    "ws.priority": (0, 1),
    "ws.length_min": (0.0, 100.0),
    "ws.length_max": (0.0, 100.0),
    "ws.margin": (0.0, 10.0),
    "ws.look_ahead": (0.0, 10.0),
    "ws.rate": (1e-6, 1e6),
    "ws.release_rate": (1e-6, 1e6),
    "ws.acceleration": (1e-6, 1e9),
    "ws.cond_limit": (1.0, 1e12),
    "ws.velocity_limit": (0.0, 1e3),
}
"""Inclusive [min, max] of every Real and Integer parameter (by group name): the XML's ``min``/``max`` and the FMU's check at
fmi2SetReal/fmi2SetInteger and fmi2DeSerializeFMUstate (fmu/CONTROLLER.md, "Parameter checks").

Practical bounds, wide enough for any Stewart platform from a desk model to a ship's gangway, that keep every step of the
algorithm finite. The gains grow with the platform's mass and inertia and with the loop's speed (a 3.5 t gangway's rotation
resonator gains reach ~1e9 at T = 10 ms), so their bounds leave many orders of magnitude above that and stay far below
overflow (a gain times any state the FMU accepts is caught by its output checks, never a NaN with fmi2OK); the masses'
bounds are 200 times the 5 t the pipeline is designed for. ``T`` and ``sigma_r`` are bounded away from 0 (the resonator
update divides by (r sigma_r)^2), ``m_design g`` far from overflow, ``f_max > 0`` (the saturation scale divides by it).
``sigma_r``'s max is ``0.5 pi / T`` at the smallest ``T``; the rule ``sigma_r <= 0.5 pi / T`` for the actual ``T`` (and
``rot.ratio[h] sigma_r < pi / T``) is checked across parameters.
"""


def check_parameter(name: str, value: float) -> None:
    """Raise ``ValueError`` with the FMU's wording if the parameter ``name`` (``"k1[2]"``) is not finite or outside
    :data:`PARAMETER_RANGES`; names without a range (Booleans) only need a finite value."""
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value:.16g} is not finite")
    bounds = PARAMETER_RANGES.get(name.split("[")[0])
    if bounds is None:
        return
    lower, upper = bounds
    if not value >= lower:
        raise ValueError(f"{name} = {value:.16g} must be >= {lower:.16g}")
    if not value <= upper:
        raise ValueError(f"{name} = {value:.16g} must be <= {upper:.16g}")


Causality = Literal["parameter", "input", "output"]


@dataclass(frozen=True)
class FmuVariable:
    """One scalar FMI variable and where the C code keeps it.

    ``field`` is the member of the C ``ModelData`` struct (``params.K``) and ``element``
    the flat (row-major) index inside it; ``lower`` and ``upper`` are the inclusive range of
    :data:`PARAMETER_RANGES` that the XML declares and the FMU enforces on fmi2SetReal/fmi2SetInteger
    (a value outside it is an fmi2Error naming the variable); ``lower_strict`` (a bound the XML
    cannot express) is no longer used by any variable.
    """

    name: str
    vr: int
    type: Literal["Real", "Boolean", "Integer"]
    causality: Causality
    field: str
    element: int
    start: float | None
    unit: str | None
    description: str
    lower: float | None = None
    lower_strict: bool = False
    upper: float | None = None


class _Table:
    def __init__(self) -> None:
        self.rows: list[FmuVariable] = []

    def add(
        self,
        name: str,
        causality: Causality,
        field: str,
        values: Sequence[float] | np.ndarray | None,
        count: int,
        unit: str | None,
        description: str,
        *,
        shape: tuple[int, ...] | None = None,
        kind: Literal["Real", "Boolean", "Integer"] = "Real",
    ) -> None:
        flat = None if values is None else np.asarray(values, dtype=float).ravel()
        for element in range(count):
            if shape is None:
                full = name
            elif len(shape) == 1:
                full = f"{name}[{element + 1}]"
            else:
                full = f"{name}[{element // shape[1] + 1},{element % shape[1] + 1}]"
            start = None if flat is None else float(flat[element])
            lower, upper = PARAMETER_RANGES.get(name, (None, None)) if causality == "parameter" else (None, None)
            if start is not None and lower is not None:
                check_parameter(full, start)
            row = FmuVariable(full, len(self.rows), kind, causality, field, element, start, unit, description, lower, False, upper)
            self.rows.append(row)


_WORKSPACE: tuple[tuple[str, str, int, str | None, str, str], ...] = (
    ("ws.enabled", "ws.enabled", 1, None, "Boolean", "workspace governor on (off: the set reference is used as given)"),
    ("ws.priority", "ws.priority", 1, None, "Integer", "what rides with the deck first: 0 = translation, 1 = rotation"),
    ("ws.length_min", "ws.length_min", 6, "m", "Real", "usable leg length range, lower end (leg i)"),
    ("ws.length_max", "ws.length_max", 6, "m", "Real", "usable leg length range, upper end (leg i)"),
    ("ws.margin", "ws.margin", 1, "m", "Real", "kept from each end of the usable leg range"),
    ("ws.look_ahead", "ws.look_ahead", 1, "s", "Real", "horizon of the leg-length prediction from the deck's twist and acceleration"),
    ("ws.rate", "ws.rate", 1, None, "Real", "largest rate [1/s] of a riding fraction while it rises"),
    ("ws.release_rate", "ws.release_rate", 1, None, "Real", "largest rate [1/s] of a riding fraction while it falls"),
    ("ws.acceleration", "ws.acceleration", 1, None, "Real", "largest acceleration [1/s^2] of the riding fractions"),
    ("ws.cond_limit", "ws.cond_limit", 1, None, "Real", "largest cond_1(J_T) accepted at the governed reference pose"),
    ("ws.velocity_limit", "ws.velocity_limit", 1, "m/s", "Real", "largest leg rate the governed reference may ask (0 = none)"),
)
"""The workspace governor's parameters (fmu/CONTROLLER.md, step 0): FMU name, ControllerParams field, size, unit, type, description."""


_LEAD = "samples: J_T and the legs' geometry (steps 6-7d) at the measured top and deck poses advanced along their twists by this"
_FF_MASS = "estimate of each leg's {} mass for the feed-forward of the legs' weight (0 with the other leg mass 0 = off)"


def fmu_variables(params: StewartParameters, K: np.ndarray | None = None, gains_file: Path = GAINS_FILE) -> list[FmuVariable]:
    """All scalar variables in value-reference order: parameters, inputs, outputs.

    Start values come from ``params``, the 3 x 21 gain ``K`` (default
    :func:`fmu.design.gains.translation_gain` of ``gains_file``) and :func:`configuration_start_values` of the default
    configuration in ``gains_file`` (default the committed design); the inputs and outputs are the groups of
    :data:`model.signals.INPUTS` and :data:`model.signals.OUTPUTS`.
    """
    K = translation_gain(params, gains_file) if K is None else np.asarray(K, dtype=float)
    if K.shape != (3, 21) or not np.all(np.isfinite(K)):
        raise ValueError(f"K must be a finite 3 x 21 matrix, got shape {K.shape}")
    c = params.controller
    t = _Table()
    t.add("T", "parameter", "params.T", [c.sample_period], 1, "s", "sample period of the controller")
    t.add(
        "K",
        "parameter",
        "params.K",
        K,
        63,
        None,
        "translation gain K = Y Q^-1 of eq. (20): row = force axis x, y, z; column = augmented state of eq. (16) "
        "[p - r (3), v (3), resonant x, y, z (4 each), integrators (3)]",
        shape=(3, 21),
    )
    t.add(
        "sigma_r",
        "parameter",
        "params.sigma_r",
        [params.sigma_r],
        1,
        "rad/s",
        "resonant frequency; internal-model modes at sigma_r and 2 sigma_r",
    )
    cfg = configuration_start_values(params, None, gains_file)

    def starts(prefix: str) -> list[float]:
        return [float(v) for k, v in cfg.items() if k.startswith(prefix + "[")]

    t.add("k1", "parameter", "params.k1", starts("k1"), 3, "N.m", "per-axis (x, y, z) quaternion gain of eq. (22)", shape=(3,))
    t.add("k2", "parameter", "params.k2", starts("k2"), 3, "N.m.s", "per-axis (x, y, z) rate gain of eq. (22)", shape=(3,))
    t.add(
        "rot.internal_model",
        "parameter",
        "params.internal_model",
        [1.0 if cfg["rot.internal_model"] else 0.0],
        1,
        None,
        "rotation resonators on (off: their states stay zero and add nothing to u_tau)",
        kind="Boolean",
    )
    t.add(
        "rot.ratio",
        "parameter",
        "params.rot_ratio",
        starts("rot.ratio"),
        RESONATORS,
        None,
        "rotation resonator frequencies in multiples of sigma_r (each below pi / T)",
        shape=(RESONATORS,),
    )
    t.add(
        "rot.K",
        "parameter",
        "params.rot_K",
        starts("rot.K"),
        3 * 2 * RESONATORS,
        None,
        "rotation resonator gains: row = torque axis x, y, z; columns (x, x') of ratio 1, then ratio 2, ...",
        shape=(3, 2 * RESONATORS),
    )
    schedule_K = SCHEDULE_NODES * 3 * 2 * RESONATORS
    for name, size, shape, kind, text in (
        ("nodes", 1, None, "Integer", "nodes used of the resonator gains' schedule over the tracked frequency (0: rot.K throughout)"),
        ("ratio", SCHEDULE_NODES, (SCHEDULE_NODES,), "Real", "the schedule's nodes in multiples of sigma_r, ascending strictly"),
        ("K", schedule_K, (SCHEDULE_NODES, 6 * RESONATORS), "Real", "resonator gains at node (row) m: rot.K's elements, row-major"),
    ):
        schedule = [float(cfg["rot.schedule_nodes"])] if size == 1 else starts(f"rot.schedule_{name}")
        t.add(f"rot.schedule_{name}", "parameter", f"params.rot_schedule_{name}", schedule, size, None, text, shape=shape, kind=kind)  # type: ignore[arg-type]
    t.add(
        "ff.damping",
        "parameter",
        "params.ff_damping",
        [cfg["ff.damping"]],
        1,
        "N.s/m",
        "estimate of the actuators' viscous damping for the feed-forward of the deck's leg rates (0 = off)",
    )
    t.add(
        "base_twist_source",
        "parameter",
        "params.base_twist_source",
        [cfg["base_twist_source"]],
        1,
        None,
        "deck twist for the damping feed-forward: 0 = off, 1 = from consecutive base poses, 2 = inputs base.v, base.omega",
        kind="Integer",
    )
    t.add("ff.cylinder_mass", "parameter", "params.ff_cylinder_mass", [cfg["ff.cylinder_mass"]], 1, "kg", _FF_MASS.format("cylinder"))
    t.add("ff.piston_mass", "parameter", "params.ff_piston_mass", [cfg["ff.piston_mass"]], 1, "kg", _FF_MASS.format("piston"))
    t.add(
        "ff.leg_inertia",
        "parameter",
        "params.ff_leg_inertia",
        [1.0 if cfg["ff.leg_inertia"] else 0.0],
        1,
        None,
        "with a leg mass > 0: feed forward the legs' inertia too, from the deck's twist and base.a, base.omega_dot",
        kind="Boolean",
    )
    for inertia in ("cylinder", "piston"):
        t.add(
            f"ff.{inertia}_inertia",
            "parameter",
            f"params.ff_{inertia}_inertia",
            [cfg[f"ff.{inertia}_inertia"]],
            1,
            "kg.m2",
            f"estimate of the {inertia}'s inertia across the leg about its CoM (legs' inertia feed-forward)",
        )
    d_c, e_p = leg_com_distances(params)
    for name, field, values, where in (
        ("ff.cylinder_com_from_base", "params.ff_cylinder_com_from_base", d_c, "cylinder's CoM from the base anchor B_i"),
        ("ff.piston_com_from_top", "params.ff_piston_com_from_top", e_p, "piston's CoM from the top anchor T_i"),
    ):
        t.add(name, "parameter", field, values, 6, "m", f"leg-mass feed-forward: distance along leg i of the {where}", shape=(6,))
    for name, field, start, unit, text, est_kind in estimator_parameters(params):
        t.add(name, "parameter", field, [start], 1, unit, text, kind=est_kind)
    t.add(
        "m_design",
        "parameter",
        "params.m_design",
        [params.top.mass],
        1,
        "kg",
        "design mass of the top platform (gravity feedforward)",
    )
    t.add("g", "parameter", "params.g", [params.gravity], 1, "m/s2", "gravity; the world z axis points up")
    t.add(
        "gravity_feedforward",
        "parameter",
        "params.gravity_feedforward",
        [1.0 if c.gravity_feedforward else 0.0],
        1,
        None,
        "add m_design g e_z to u_F",
        kind="Boolean",
    )
    t.add(
        "f_max",
        "parameter",
        "params.f_max",
        [params.legs.force_limit],
        1,
        "N",
        "actuator force limit: above it f, u_F and u_tau are scaled down together (direction preserved)",
    )
    t.add(
        "cond_max",
        "parameter",
        "params.cond_max",
        [c.jacobian_cond_max],
        1,
        None,
        "largest accepted 1-norm condition number of J_T with its rotation columns over the anchors' mean radius "
        "(dimensionless); above it the FMU reports an error",
    )
    t.add("jacobian_lead", "parameter", "params.jacobian_lead", [cfg["jacobian_lead"]], 1, None, _LEAD)
    t.add(
        "anchor.top",
        "parameter",
        "params.anchor_top",
        params.top_anchors,
        18,
        "m",
        "leg anchors T_i in the top-platform frame (row i = leg)",
        shape=(6, 3),
    )
    t.add(
        "anchor.base",
        "parameter",
        "params.anchor_base",
        params.base_anchors,
        18,
        "m",
        "leg anchors B_i in the base frame (row i = leg)",
        shape=(6, 3),
    )
    for name, field, size, unit, kind, text in _WORKSPACE:
        ws_values = [float(cfg[name])] if size == 1 else starts(name)
        t.add(name, "parameter", f"params.{field}", ws_values, size, unit, text, shape=(size,) if size > 1 else None, kind=kind)  # type: ignore[arg-type]
    for g in INPUTS:
        t.add(g.name, "input", g.c_field, g.start_values(params), g.size, g.unit, g.description, shape=(g.size,))
    for g in OUTPUTS:
        t.add(g.name, "output", g.c_field, None, g.size, g.unit, g.description, shape=(g.size,))
    return t.rows
