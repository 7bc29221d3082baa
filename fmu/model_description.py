"""The FMU's variables and its ``modelDescription.xml``, generated from the parameter object.

One table (:func:`fmu_variables`, its inputs and outputs from :mod:`model.signals`) is the
source of truth for the FMI interface: the XML written here and the C variable table
written by :mod:`fmu.build` both come from it, so value references, names and start values
cannot drift apart (``tests/test_fmu_build.py`` still cross-checks the built binary
against the XML).

Value references are the positions in the table (0-based); FMI indices in
``<ModelStructure>`` are 1-based positions in ``<ModelVariables>``. Names follow
DESIGN.md "Conventions": ``top.q[1]`` is eta, ``K[i,j]`` is row i (force axis x, y, z),
column j (augmented state, eq. 16 order) of the gain of eq. (20).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from fmu.design.gains import GAINS_FILE, rotation_gains, translation_gain
from fmu.design.rotation import RotationGains
from fmu.leg_gravity import leg_com_distances
from model.parameters import RESONATORS, RotationDesign, StewartParameters
from model.signals import INPUTS, OUTPUTS

__all__ = [
    "BASE_TWIST_SOURCES",
    "LOG_CATEGORIES",
    "MODEL_IDENTIFIER",
    "PARAMETER_RANGES",
    "FmuVariable",
    "add_shared_elements",
    "check_parameter",
    "configuration_start_values",
    "fmu_variables",
    "model_description_xml",
    "rotation_parameter_values",
    "xml_number",
]

MODEL_IDENTIFIER = "StewartController"

BASE_TWIST_SOURCES: tuple[str, ...] = ("off", "poses", "inputs")
"""``FeedForward.base_twist_source`` by its FMU code: ``base_twist_source`` = 0, 1, 2 (fmu/CONTROLLER.md, step 7b)."""

LOG_CATEGORIES: tuple[tuple[str, str], ...] = (
    ("logEvents", "sample-grid changes, resets"),
    ("logSaturation", "start and end of each leg-force saturation episode"),
    ("logStatusWarning", "warnings, e.g. a communication step of several sample periods"),
    ("logStatusDiscard", "rejected communication points or step sizes (always logged)"),
    ("logStatusError", "errors (always logged): bad inputs, parameters, Jacobian, FMI call sequence"),
    ("logFmiCalls", "every FMI function call"),
    ("logAll", "all of the above"),
)

PARAMETER_RANGES: dict[str, tuple[float, float]] = {
    "T": (1e-5, 1.0),
    "K": (-1e15, 1e15),
    "sigma_r": (1e-3, 0.5 * math.pi / 1e-5),
    "k1": (0.0, 1e15),
    "k2": (0.0, 1e15),
    "rot.ratio": (1e-3, 1e3),
    "rot.K": (-1e15, 1e15),
    "ff.damping": (0.0, 1e12),
    "base_twist_source": (0, 2),
    "ff.cylinder_mass": (0.0, 1e6),
    "ff.piston_mass": (0.0, 1e6),
    "ff.cylinder_com_from_base": (0.0, 100.0),
    "ff.piston_com_from_top": (0.0, 100.0),
    "m_design": (1e-3, 1e6),
    "g": (0.0, 100.0),
    "f_max": (1e-3, 1e9),
    "cond_max": (1.0, 1e12),
    "anchor.top": (-100.0, 100.0),
    "anchor.base": (-100.0, 100.0),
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


_UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
    "N.s/m": {"kg": 1, "s": -1},
}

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
    values["ff.damping"] = float(ff_damping)
    values["base_twist_source"] = int(base_twist_source)
    values["ff.cylinder_mass"] = float(ff_cylinder_mass)
    values["ff.piston_mass"] = float(ff_piston_mass)
    return values


def configuration_start_values(
    params: StewartParameters, configuration: str | None = None, gains_file: Path = GAINS_FILE
) -> dict[str, float | bool | int]:
    """Every configuration-dependent FMU parameter by name for ``configuration`` (default ``params.controller.configuration``).

    The rotation gains of ``gains_file`` (:func:`fmu.design.gains.rotation_gains`; default the committed design) and the
    configuration's feed-forward; pass the result as parameter values to run another configuration on the same FMU.
    """
    name = params.controller.configuration if configuration is None else configuration
    rotation = rotation_gains(params, name, gains_file)
    ff = params.controller.configurations[name].feed_forward
    source = BASE_TWIST_SOURCES.index(ff.base_twist_source)
    return rotation_parameter_values(rotation, rotation.internal_model, ff.damping, source, ff.cylinder_mass, ff.piston_mass)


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
    d_c, e_p = leg_com_distances(params)
    for name, field, values, where in (
        ("ff.cylinder_com_from_base", "params.ff_cylinder_com_from_base", d_c, "cylinder's CoM from the base anchor B_i"),
        ("ff.piston_com_from_top", "params.ff_piston_com_from_top", e_p, "piston's CoM from the top anchor T_i"),
    ):
        t.add(name, "parameter", field, values, 6, "m", f"leg-mass feed-forward: distance along leg i of the {where}", shape=(6,))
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
    for g in INPUTS:
        t.add(g.name, "input", g.c_field, g.start_values(params), g.size, g.unit, g.description, shape=(g.size,))
    for g in OUTPUTS:
        t.add(g.name, "output", g.c_field, None, g.size, g.unit, g.description, shape=(g.size,))
    return t.rows


def xml_number(x: float) -> str:
    """A real as modelDescription.xml writes it: the shortest text that reads back to the same double (inf/nan spelled out)."""
    return repr(float(x)) if math.isfinite(x) else str(x)


def add_shared_elements(root: ET.Element, sample_period: float) -> None:
    """The elements FMI 2.0 and 3.0 spell alike, in their order: unit definitions, log categories, default experiment."""
    units = ET.SubElement(root, "UnitDefinitions")
    for name, exponents in _UNITS.items():
        unit = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    categories = ET.SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", {"name": name, "description": description})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": "10.0", "stepSize": xml_number(sample_period)})


def model_description_xml(variables: Sequence[FmuVariable], guid: str, source_files: Sequence[str], sample_period: float) -> str:
    """The text of ``modelDescription.xml`` (FMI 2.0, Co-Simulation only).

    ModelStructure: every output depends on every input. ``f`` depends on the whole pose
    through J_T; ``u_F`` (which otherwise needs only ``top.p``, ``top.v``, ``ref.p``) and
    ``u_tau`` (``top.q``, ``top.omega``) depend on all inputs through the common
    saturation scale ``max |f_i| / f_max``. As initial unknowns the outputs also depend on
    every parameter.
    """
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": MODEL_IDENTIFIER,
            "guid": guid,
            "description": "Decoupled Stewart-platform controller: LMI state feedback with resonant and integral states for translation, "
            "per-axis quaternion PD law with optional resonators for rotation, leg forces through the top Jacobian with optional "
            "feed-forwards of the actuators' damping of the deck's motion and of the legs' weight (sampled at T)",
            "generationTool": "stewart-stabiliser fmu.build",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    cs = ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": MODEL_IDENTIFIER,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        },
    )
    files = ET.SubElement(cs, "SourceFiles")
    for name in source_files:
        ET.SubElement(files, "File", {"name": name})

    add_shared_elements(root, sample_period)

    model_variables = ET.SubElement(root, "ModelVariables")
    for v in variables:
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description, "causality": v.causality}
        attrs["variability"] = {"parameter": "fixed", "input": "continuous", "output": "discrete"}[v.causality]
        if v.causality == "output":
            attrs["initial"] = "calculated"
        sv = ET.SubElement(model_variables, "ScalarVariable", attrs)
        type_attrs: dict[str, str] = {}
        if v.start is not None:
            if v.type == "Boolean":
                type_attrs["start"] = "true" if v.start else "false"
            elif v.type == "Integer":
                type_attrs["start"] = str(int(v.start))
            else:
                type_attrs["start"] = xml_number(v.start)
        if v.unit is not None:
            type_attrs["unit"] = v.unit
        if v.lower is not None and not v.lower_strict:
            type_attrs["min"] = str(int(v.lower)) if v.type == "Integer" else xml_number(v.lower)
        if v.upper is not None:
            type_attrs["max"] = str(int(v.upper)) if v.type == "Integer" else xml_number(v.upper)
        ET.SubElement(sv, v.type, type_attrs)

    index = {v.vr: i + 1 for i, v in enumerate(variables)}
    inputs = [str(index[v.vr]) for v in variables if v.causality == "input"]
    knowns = [str(index[v.vr]) for v in variables if v.causality in ("parameter", "input")]
    structure = ET.SubElement(root, "ModelStructure")
    outputs_el = ET.SubElement(structure, "Outputs")
    initial_el = ET.SubElement(structure, "InitialUnknowns")
    for v in variables:
        if v.causality != "output":
            continue
        ET.SubElement(
            outputs_el,
            "Unknown",
            {"index": str(index[v.vr]), "dependencies": " ".join(inputs), "dependenciesKind": " ".join(["dependent"] * len(inputs))},
        )
        ET.SubElement(
            initial_el,
            "Unknown",
            {"index": str(index[v.vr]), "dependencies": " ".join(knowns), "dependenciesKind": " ".join(["dependent"] * len(knowns))},
        )
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
