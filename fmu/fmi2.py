"""The FMU's ``modelDescription.xml`` in FMI 2.0 (Co-Simulation), written from the variable table
(:func:`fmu.variables.fmu_variables`); the FMI 3.0 one is :mod:`fmu.fmi3`, which shares the elements both versions spell
alike (:func:`add_shared_elements`).

FMI indices in ``<ModelStructure>`` are 1-based positions in ``<ModelVariables>``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence

from fmu.variables import MODEL_IDENTIFIER, FmuVariable

__all__ = ["LOG_CATEGORIES", "add_shared_elements", "model_description_xml", "xml_number"]

LOG_CATEGORIES: tuple[tuple[str, str], ...] = (
    ("logEvents", "sample-grid changes, resets"),
    ("logSaturation", "start and end of each leg-force saturation episode"),
    ("logStatusWarning", "warnings, e.g. a communication step of several sample periods"),
    ("logStatusDiscard", "rejected communication points or step sizes (always logged)"),
    ("logStatusError", "errors (always logged): bad inputs, parameters, Jacobian, FMI call sequence"),
    ("logFmiCalls", "every FMI function call"),
    ("logAll", "all of the above"),
)

_UNITS: dict[str, dict[str, int]] = {
    "s": {"s": 1},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
    "N.s/m": {"kg": 1, "s": -1},
}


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
