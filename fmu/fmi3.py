"""The FMI 3.0 variant's interface: ``modelDescription.xml``, ``buildDescription.xml`` and the C array table.

Generated from the same scalar table as the FMI 2.0 FMU (:func:`fmu.variables.fmu_variables`): each run of
consecutive scalars that live in one field of the C ``ModelData`` struct (``top.p[1..3]``, ``K[1,1]..K[3,21]``) becomes
one FMI 3 array variable (``top.p`` a Float64 array of 3, ``K`` of 3 x 21, row-major as in FMI 3.0), a lone scalar stays
a scalar; Real becomes Float64, Integer Int32. Value reference 0 is the independent variable ``time``, the others are
1, 2, ... in the FMI 2 order, so ``fmu/c/fmi3_variables.c`` maps FMI 3 variable ``vr`` to the scalars
``MODEL_VARIABLES[first .. first + count - 1]`` and the FMI 2 model hooks run unchanged.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

from fmu.fmi2 import add_shared_elements, xml_number
from fmu.variables import MODEL_IDENTIFIER, FmuVariable

__all__ = ["Fmi3Variable", "build_description_xml", "fmi3_variables", "model_description3_xml", "variables3_source"]

_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


@dataclass(frozen=True)
class Fmi3Variable:
    """One FMI 3 variable: a scalar or an array over consecutive rows of the scalar table."""

    name: str
    vr: int
    rows: tuple[FmuVariable, ...]
    shape: tuple[int, ...]  # () for a scalar

    @property
    def type(self) -> str:
        return _TYPES[self.rows[0].type]

    @property
    def causality(self) -> str:
        return self.rows[0].causality


def _base_and_index(name: str) -> tuple[str, tuple[int, ...]]:
    match = re.fullmatch(r"(.+)\[([0-9,]+)\]", name)
    if match is None:
        return name, ()
    return match.group(1), tuple(int(i) for i in match.group(2).split(","))


def fmi3_variables(variables: Sequence[FmuVariable]) -> list[Fmi3Variable]:
    """The scalar table grouped into FMI 3 variables (value references 1, 2, ...; 0 is ``time``)."""
    groups: list[list[FmuVariable]] = []
    for v in variables:
        if groups and groups[-1][0].field == v.field and _base_and_index(groups[-1][0].name)[1]:
            groups[-1].append(v)
        else:
            groups.append([v])
    out = []
    for i, rows in enumerate(groups):
        base, first = _base_and_index(rows[0].name)
        _, last = _base_and_index(rows[-1].name)
        shape = last if first else ()
        count = 1
        for n in shape:
            count *= n
        if count != len(rows) or (first and any(k != 1 for k in first)):
            raise ValueError(f"{base}: the scalars {rows[0].name} .. {rows[-1].name} do not form a full array of shape {shape}")
        out.append(Fmi3Variable(base, i + 1, tuple(rows), shape))
    return out


def _start(v: Fmi3Variable) -> str | None:
    starts = [r.start for r in v.rows if r.start is not None]
    if not starts:
        return None
    if len(starts) != len(v.rows):
        raise ValueError(f"{v.name}: start values for only {len(starts)} of its {len(v.rows)} elements")
    if v.type == "Boolean":
        return " ".join("true" if s else "false" for s in starts)
    if v.type == "Int32":
        return " ".join(str(int(s)) for s in starts)
    return " ".join(xml_number(s) for s in starts)


def model_description3_xml(variables: Sequence[Fmi3Variable], token: str, sample_period: float) -> str:
    """The text of the FMI 3.0 ``modelDescription.xml`` (Co-Simulation only, no event mode).

    ModelStructure as the FMI 2.0 FMU's (:func:`fmu.fmi2.model_description_xml`): every output depends on
    every input; as an initial unknown also on every parameter.
    """
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "3.0",
            "modelName": MODEL_IDENTIFIER,
            "instantiationToken": token,
            "description": "Decoupled Stewart-platform controller (FMI 3.0 variant of StewartController.fmu, the same C model): LMI state "
            "feedback with resonant and integral states for translation, per-axis quaternion PD law with optional resonators for rotation, "
            "leg forces through the top Jacobian (sampled at T)",
            "generationTool": "stewart-stabiliser fmu.build",
            "variableNamingConvention": "structured",
        },
    )
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": MODEL_IDENTIFIER,
            "canGetAndSetFMUState": "true",
            "canSerializeFMUState": "true",
            "canHandleVariableCommunicationStepSize": "true",
            "hasEventMode": "false",
        },
    )
    add_shared_elements(root, sample_period)

    model_variables = ET.SubElement(root, "ModelVariables")
    time = {"name": "time", "valueReference": "0", "causality": "independent", "variability": "continuous"}
    ET.SubElement(model_variables, "Float64", time)
    for v in variables:
        first = v.rows[0]
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": first.description, "causality": v.causality}
        attrs["variability"] = {"parameter": "fixed", "input": "continuous", "output": "discrete"}[v.causality]
        if v.causality == "output":
            attrs["initial"] = "calculated"
        start = _start(v)
        if start is not None:
            attrs["start"] = start
        if first.unit is not None:
            attrs["unit"] = first.unit
        if first.lower is not None and not first.lower_strict:
            attrs["min"] = str(int(first.lower)) if v.type == "Int32" else xml_number(first.lower)
        if first.upper is not None:
            attrs["max"] = str(int(first.upper)) if v.type == "Int32" else xml_number(first.upper)
        element = ET.SubElement(model_variables, v.type, attrs)
        for n in v.shape:
            ET.SubElement(element, "Dimension", {"start": str(n)})

    inputs = " ".join(str(v.vr) for v in variables if v.causality == "input")
    knowns = " ".join(str(v.vr) for v in variables if v.causality in ("parameter", "input"))
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    for v in outputs:
        ET.SubElement(structure, "Output", {"valueReference": str(v.vr), "dependencies": inputs})
    for v in outputs:
        ET.SubElement(structure, "InitialUnknown", {"valueReference": str(v.vr), "dependencies": knowns})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def build_description_xml(c_files: Sequence[str]) -> str:
    """``sources/buildDescription.xml``: the C99 files that make the FMU (FMI 3.0 puts the source list here)."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": MODEL_IDENTIFIER})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in c_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def variables3_source(variables: Sequence[Fmi3Variable], scalars: Sequence[FmuVariable]) -> str:
    """``model_variables3.c``: FMI 3 value reference -> first scalar of MODEL_VARIABLES and element count."""
    position = {id(v): i for i, v in enumerate(scalars)}
    rows = "\n".join(f'    {{"{v.name}", {v.vr}, {position[id(v.rows[0])]}, {len(v.rows)}}},' for v in variables)
    return f"""/* Generated by fmu/build.py from fmu/fmi3.py: do not edit. */
#include "fmi3_glue.h"

/* Indexed by value reference - 1 (value reference 0 is time). */
const Fmi3Variable MODEL_FMI3_VARIABLES[] = {{
{rows}
}};

const size_t MODEL_FMI3_NUMBER_OF_VARIABLES = sizeof MODEL_FMI3_VARIABLES / sizeof MODEL_FMI3_VARIABLES[0];
"""
