"""SSP 1.0 parameter sets of the controller's configurations and an ``.ssp`` around the FMI 2.0 FMU: ``python -m fmu.ssp``.

The named controller configurations (``paper``, ``mechanism``; :data:`model.parameters.CONFIGURATIONS`) differ only in
parameter values (:func:`fmu.configuration_values.configuration_start_values`), so one FMU serves both: each becomes an SSP
1.0 parameter-value file (``<name>.ssv``, an ``ssv:ParameterSet`` of the FMU's variable names), and
``StewartController.ssp`` holds the FMU (``resources/StewartController.fmu``), both ``.ssv`` files and a
``SystemStructure.ssd`` whose one component, the controller, binds one of them (``--configuration``, default the
parameters' default configuration). An SSP-capable tool switches configurations by pointing the binding's ``source`` at
the other file, without rebuilding the FMU. The SSD declares the component's 35 inputs and 12 outputs as connectors.
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from fmu.archive import write_reproducible_zip
from fmu.configuration_values import configuration_start_values
from fmu.design.gains import GAINS_FILE
from fmu.variables import MODEL_IDENTIFIER
from model.parameters import StewartParameters
from model.signals import INPUTS, OUTPUTS

__all__ = ["DEFAULT_SSP", "SSC", "SSD", "SSV", "build_ssp", "main", "parameter_set_xml", "system_structure_xml"]

SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
DEFAULT_SSP = Path("build") / f"{MODEL_IDENTIFIER}.ssp"
FMU_RESOURCE = f"resources/{MODEL_IDENTIFIER}.fmu"
COMPONENT = "controller"


def _text(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def parameter_set_xml(name: str, values: Mapping[str, float | bool | int], description: str = "") -> str:
    """An SSP 1.0 ``ssv:ParameterSet`` named ``name``: Real values as ``repr`` (they read back bit for bit), Integer,
    Boolean (``true``/``false``) by their Python type."""
    ET.register_namespace("ssv", SSV)
    root = ET.Element(f"{{{SSV}}}ParameterSet", {"version": "1.0", "name": name})
    if description:
        root.set("description", description)
    parameters = ET.SubElement(root, f"{{{SSV}}}Parameters")
    for key, value in values.items():
        p = ET.SubElement(parameters, f"{{{SSV}}}Parameter", {"name": key})
        if isinstance(value, bool):
            ET.SubElement(p, f"{{{SSV}}}Boolean", {"value": "true" if value else "false"})
        elif isinstance(value, int):
            ET.SubElement(p, f"{{{SSV}}}Integer", {"value": str(value)})
        else:
            ET.SubElement(p, f"{{{SSV}}}Real", {"value": repr(float(value))})
    return _text(root)


def system_structure_xml(bound: str, configurations: Sequence[str]) -> str:
    """``SystemStructure.ssd``: a system with the controller FMU as its one component, bound to ``resources/<bound>.ssv``."""
    if bound not in configurations:
        raise ValueError(f"the bound configuration {bound!r} is not one of {list(configurations)}")
    ET.register_namespace("ssc", SSC)
    ET.register_namespace("ssd", SSD)
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", {"version": "1.0", "name": MODEL_IDENTIFIER})
    others = ", ".join(f"resources/{c}.ssv" for c in configurations if c != bound)
    system = ET.SubElement(
        root,
        f"{{{SSD}}}System",
        {"name": "stabiliser", "description": f"the Stewart-platform controller in configuration {bound} (also shipped: {others})"},
    )
    elements = ET.SubElement(system, f"{{{SSD}}}Elements")
    component = ET.SubElement(
        elements, f"{{{SSD}}}Component", {"name": COMPONENT, "type": "application/x-fmu-sharedlibrary", "source": FMU_RESOURCE}
    )
    connectors = ET.SubElement(component, f"{{{SSD}}}Connectors")
    for kind, groups in (("input", INPUTS), ("output", OUTPUTS)):
        for g in groups:
            for i in range(g.size):
                c = ET.SubElement(connectors, f"{{{SSD}}}Connector", {"name": f"{g.name}[{i + 1}]", "kind": kind})
                ET.SubElement(c, f"{{{SSC}}}Real")
    bindings = ET.SubElement(component, f"{{{SSD}}}ParameterBindings")
    ET.SubElement(bindings, f"{{{SSD}}}ParameterBinding", {"type": "application/x-ssp-parameter-set", "source": f"resources/{bound}.ssv"})
    ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", {"startTime": "0.0", "stopTime": "10.0"})
    return _text(root)


def build_ssp(
    fmu: Path, out: Path, params: StewartParameters | None = None, configuration: str | None = None, gains_file: Path = GAINS_FILE
) -> Path:
    """Write ``out`` (an .ssp: the FMU, one .ssv per configuration, the SSD binding ``configuration``) atomically; returns it.

    ``params`` (default :class:`StewartParameters`) gives the configurations, ``gains_file`` (default the committed design)
    their values; ``configuration`` defaults to ``params.controller.configuration``.
    """
    params = StewartParameters() if params is None else params
    names = list(params.controller.configurations)
    bound = params.controller.configuration if configuration is None else configuration
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    ssd = system_structure_xml(bound, names)  # refuses an unknown configuration before anything is written
    members = [("SystemStructure.ssd", ssd.encode())]
    for name in names:
        values = configuration_start_values(params, name, gains_file)
        text = parameter_set_xml(name, values, f"controller configuration {name} (model/parameters.py)")
        members.append((f"resources/{name}.ssv", text.encode()))
    members.append((FMU_RESOURCE, Path(fmu).read_bytes()))  # the FMU's own bytes, unchanged
    return write_reproducible_zip(out, members)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: build (or reuse) the FMI 2.0 FMU, write the .ssp and, beside it, the .ssv files."""
    from fmu.build import ensure_fmu

    parser = argparse.ArgumentParser(prog="python -m fmu.ssp", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_SSP, help=f"the .ssp to write (default {DEFAULT_SSP})")
    parser.add_argument("--configuration", default=None, help="the configuration the SSD binds (default: the parameters' default)")
    args = parser.parse_args(argv)
    params = StewartParameters()
    if args.configuration is not None and args.configuration not in params.controller.configurations:
        parser.exit(1, f"error: --configuration {args.configuration!r}: expected one of {sorted(params.controller.configurations)}\n")
    path = build_ssp(ensure_fmu(params), args.out, params, args.configuration)
    with zipfile.ZipFile(path) as zf:
        for name in zf.namelist():
            if name.endswith(".ssv"):
                (path.parent / Path(name).name).write_bytes(zf.read(name))
                print(f"wrote {path.parent / Path(name).name}")
    print(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
