"""Checks of a controller FMU before anything is instantiated: :func:`fmu_check` lists every problem (as fmpy's
``validate_fmu`` does), each naming the file or the scenario field and what is wrong; the scenario, the sweep and the
FMU adapter (``cosim.fmu_controller``) all call it.

The file, in order (each needs the one before): a zip archive; ``modelDescription.xml`` present and well-formed;
``fmiVersion`` 2.0 with a CoSimulation element; the binary ``binaries/<platform>/<modelIdentifier>.so`` present,
loadable (``ctypes.CDLL`` of a copy in a temporary folder, removed again) and exporting ``fmi2Instantiate``; the GUID of
modelDescription.xml the one compiled into the binary (when the binary carries a GUID string, as the project's FMU
does: ``MODEL_GUID``). Then the controller interface (the inputs of ``model.signals.INPUTS``, the output ``f``) and each
parameter override: a parameter of that name (else the closest names), of a type that takes the value (a boolean only
for a Boolean variable: ``T: true`` is not 1 s). The time grid (H a whole multiple of the FMU's T or T a whole multiple
of H) is the FMU's own rule: the master asks it (``FMUController.probe``). :func:`sha256` is the content hash
summary.json records.
"""

from __future__ import annotations

import ctypes
import hashlib
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path

from model.signals import INPUTS, OUTPUTS

__all__ = ["FmuFileError", "file_check", "fmu_binary_path", "fmu_check", "parameter_problems", "sha256"]

_GUID = re.compile(rb"\{[0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12}\}")


class FmuFileError(ValueError):
    """A controller FMU that cannot be used: ``problems`` as :func:`fmu_check` lists them (the message joins them)."""

    def __init__(self, problems: list[str] | str) -> None:
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("; ".join(self.problems))


def fmu_binary_path(model_identifier: str) -> str:
    """The archive member of the binary for this platform (FMI 2.0: ``binaries/<platform>/<id>.<ext>``)."""
    from fmpy import platform, sharedLibraryExtension

    return f"binaries/{platform}/{model_identifier}{sharedLibraryExtension}"


def sha256(path: Path) -> str:
    """Hex sha256 of a file's content."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def fmu_check(path: Path, parameters: Mapping[str, float | bool] | None = None) -> list[str]:
    """Every problem of the FMU at ``path`` with these parameter overrides (none: it can be used)."""
    root, problems = file_check(path)
    return problems if root is None else problems + parameter_problems(root, parameters)


def file_check(path: Path) -> tuple[ET.Element | None, list[str]]:
    """The file's and the controller interface's checks of :func:`fmu_check` (the costly part: the archive read, the binary
    loaded): (modelDescription's root, or None when the file itself is unusable; the problems found)."""
    try:
        root = _read_file(Path(path))
    except FmuFileError as exc:
        return None, exc.problems
    return root, _interface_problems(root, Path(path))


def parameter_problems(root: ET.Element, parameters: Mapping[str, float | bool] | None) -> list[str]:
    """The parameter overrides' checks of :func:`fmu_check` on a modelDescription root that :func:`file_check` read."""
    return _parameter_problems(root, dict(parameters or {}))


def _read_file(path: Path) -> ET.Element:
    """Raise :class:`FmuFileError` for the first defect that stops the FMU from loading; return the parsed modelDescription root."""
    path = Path(path)
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise FmuFileError(f"{path}: not an FMU: the file is not a zip archive") from None
    except OSError as exc:
        raise FmuFileError(f"{path}: cannot read the FMU: {exc.strerror or exc}") from None
    with archive:
        names = set(archive.namelist())
        if "modelDescription.xml" not in names:
            raise FmuFileError(f"{path}: not an FMU: the archive has no modelDescription.xml")
        try:
            root = ET.fromstring(archive.read("modelDescription.xml"))
        except ET.ParseError as exc:
            raise FmuFileError(f"{path}: modelDescription.xml is not well-formed XML: {exc}") from None
        except (zipfile.BadZipFile, OSError, RuntimeError) as exc:
            raise FmuFileError(f"{path}: cannot read modelDescription.xml from the archive: {exc}") from None
        version = root.get("fmiVersion")
        if version != "2.0":
            raise FmuFileError(f"{path}: fmiVersion = {version!r}: need an FMI 2.0 FMU (the master speaks FMI 2.0 only)")
        cs = root.find("CoSimulation")
        if cs is None or not cs.get("modelIdentifier"):
            raise FmuFileError(f"{path}: modelDescription.xml has no CoSimulation element with a modelIdentifier (need co-simulation)")
        member = fmu_binary_path(cs.get("modelIdentifier", ""))
        if member not in names:
            have = sorted(n for n in names if n.startswith("binaries/") and not n.endswith("/"))
            raise FmuFileError(f"{path}: no binary for this platform: {member} is missing (the archive has {have or 'no binaries'})")
        binary = archive.read(member)
    _check_loadable(path, member, binary)
    guid = root.get("guid", "")
    found = {m.decode() for m in _GUID.findall(binary)}
    if found and guid not in found:
        raise FmuFileError(
            f"{path}: modelDescription.xml guid {guid} is not the GUID compiled into {member} ({', '.join(sorted(found))}): "
            "the description and the binary come from different builds"
        )
    return root


def _check_loadable(path: Path, member: str, binary: bytes) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="stewart-fmu-check-"))
    try:
        so = tmp / Path(member).name
        so.write_bytes(binary)
        try:
            lib = ctypes.CDLL(str(so))
        except OSError as exc:
            raise FmuFileError(f"{path}: {member} cannot be loaded: {exc}") from None
        if not hasattr(lib, "fmi2Instantiate"):
            raise FmuFileError(f"{path}: {member} does not export fmi2Instantiate (not an FMI 2.0 binary)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _variables(root: ET.Element) -> dict[str, ET.Element]:
    mv = root.find("ModelVariables")
    return {} if mv is None else {v.get("name", ""): v for v in mv.findall("ScalarVariable")}


def _type(var: ET.Element) -> str:
    for child in var:
        if child.tag in ("Real", "Integer", "Boolean", "String", "Enumeration"):
            return child.tag
    return "?"


def _interface_problems(root: ET.Element, path: Path) -> list[str]:
    variables = _variables(root)
    need = [(n, "input") for g in INPUTS for n in g.names] + [(n, "output") for n in OUTPUTS[0].names]
    missing = [f"{n} ({c})" for n, c in need if n not in variables or variables[n].get("causality", "local") != c]
    return [f"{path}: the FMU lacks the controller interface variables {missing}"] if missing else []


def _parameter_problems(root: ET.Element, parameters: dict[str, float | bool]) -> list[str]:
    variables = _variables(root)
    problems = []
    for name, value in parameters.items():
        where = f"controller.parameters.{name} = {value!r}"
        var = variables.get(name)
        if var is None:
            problems.append(f"{where}: the FMU has no such variable{_suggestion(name, variables)}")
            continue
        causality = var.get("causality", "local")
        kind = _type(var)
        if causality != "parameter":
            problems.append(f"{where}: '{name}' is an {causality}, not a parameter")
        elif isinstance(value, bool) and kind != "Boolean":
            problems.append(f"{where}: the variable is of type {kind}; give a number, not a boolean")
        elif not isinstance(value, bool) and kind == "Boolean":
            problems.append(f"{where}: the variable is Boolean; give true or false")
        elif kind == "Integer" and not float(value).is_integer():
            problems.append(f"{where}: the variable is an Integer")
        elif kind not in ("Real", "Integer", "Boolean"):
            problems.append(f"{where}: the variable is of type {kind}, which the master does not set")
    return problems


def _suggestion(name: str, variables: dict[str, ET.Element]) -> str:
    """`` (did you mean ...?)`` with the closest parameter names; indexed parameters (``k1[1]``, ``rot.K[1,2]``) are
    offered by group name too, so that ``k_1`` finds ``k1[...]``."""
    import difflib

    names = [n for n, v in variables.items() if v.get("causality") == "parameter"]
    groups = {n.split("[", 1)[0]: f"{n.split('[', 1)[0]}[...]" for n in names if "[" in n}
    matches = difflib.get_close_matches(name, list(dict.fromkeys(names + list(groups))), n=3)
    close = list(dict.fromkeys(groups.get(c, c) for c in matches))
    return f" (did you mean {', '.join(close)}?)" if close else ""


if __name__ == "__main__":  # python -m cosim.fmu_check FILE.fmu
    found = fmu_check(Path(sys.argv[1]))
    if found:
        raise SystemExit("\n".join(f"error: {p}" for p in found))
    print(f"{sys.argv[1]}: ok")
