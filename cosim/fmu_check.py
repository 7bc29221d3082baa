"""Checks of a controller FMU file before anything is instantiated: each failure names the file and what is wrong.

:func:`check_fmu_file` opens the archive and checks, in order: a zip archive; ``modelDescription.xml``
present and well-formed; ``fmiVersion`` 2.0 with a CoSimulation element; the binary
``binaries/<platform>/<modelIdentifier>.so`` present, loadable (``ctypes.CDLL`` of a copy in a
temporary folder, removed again) and exporting ``fmi2Instantiate``; the GUID of
modelDescription.xml the one compiled into the binary (when the binary carries a GUID string,
as the project's FMU does: ``MODEL_GUID``). :func:`check_sample_period` checks the FMU's sample
period ``T`` (its start value or ``controller.parameters.T``) against the communication step,
:func:`check_parameter_types` that booleans only go to Boolean variables. :func:`sha256` is the
content hash summary.json records.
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
from pathlib import Path

__all__ = ["FmuFileError", "check_fmu_file", "check_parameter_types", "check_sample_period", "fmu_binary_path", "sha256"]

_GUID = re.compile(rb"\{[0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12}\}")


class FmuFileError(ValueError):
    """A controller FMU file that cannot be used; the message names the file and the defect."""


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


def check_fmu_file(path: Path) -> ET.Element:
    """Raise :class:`FmuFileError` for anything that would stop the FMU from loading; return the parsed modelDescription root."""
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


def check_parameter_types(root: ET.Element, parameters: dict[str, float | bool]) -> None:
    """A boolean only for a Boolean variable and a number only for a Real or Integer one (``T: true`` is not 1 s)."""
    variables = _variables(root)
    for name, value in parameters.items():
        var = variables.get(name)
        if var is None:
            continue  # cosim.fmu_controller.check_fmu_interface names unknown variables with suggestions
        kind = _type(var)
        if isinstance(value, bool) and kind != "Boolean":
            raise FmuFileError(f"controller.parameters.{name} = {value!r}: the variable is of type {kind}; give a number, not a boolean")
        if not isinstance(value, bool) and kind == "Boolean":
            raise FmuFileError(f"controller.parameters.{name} = {value!r}: the variable is Boolean; give true or false")
        if kind == "Integer" and not float(value).is_integer():
            raise FmuFileError(f"controller.parameters.{name} = {value!r}: the variable is an Integer")


def check_sample_period(root: ET.Element, parameters: dict[str, float | bool], H: float) -> float | None:
    """The FMU's T (``controller.parameters.T`` or its start value) against H: H must be N T or T / N. Returns T (None: no T)."""
    var = _variables(root).get("T")
    if var is None:
        return None
    if "T" in parameters:
        T, where = float(parameters["T"]), "controller.parameters.T"
    else:
        real = var.find("Real")
        if real is None or real.get("start") is None:
            return None
        T, where = float(real.get("start", "nan")), "the FMU's start value of T"
    if not (T > 0 and T < float("inf")):
        raise FmuFileError(f"{where} = {T!r}: the sample period must be a positive number of seconds")
    ratio = max(H, T) / min(H, T)
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise FmuFileError(
            f"{where} = {T!r}: master.communication_step H = {H} s is neither a whole multiple of T nor T divided by a whole number "
            f"(H / T = {H / T:.6g}); the FMU would refuse the first step"
        )
    return T


if __name__ == "__main__":  # python -m cosim.fmu_check FILE.fmu
    try:
        check_fmu_file(Path(sys.argv[1]))
    except FmuFileError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"{sys.argv[1]}: ok")
