"""Build the controller FMU: ``python -m fmu.build [--out PATH] [--fmi {2,3}]``.

The .fmu holds ``modelDescription.xml``, ``sources/`` (everything needed to compile it on
another platform, plus the FMI 2 headers of the importing tool) and
``binaries/linux64/StewartController.so``, compiled from exactly those sources with the
system C compiler (``$CC``, else ``cc``, ``gcc`` or ``clang``). Where the mingw-w64 cross-compiler
``x86_64-w64-mingw32-gcc`` is on PATH (Debian ``gcc-mingw-w64-x86-64``; ``$STEWART_MINGW_CC`` names
another, an empty value turns it off) the same sources also give ``binaries/win64/StewartController.dll``;
without it the FMU ships linux64 only and says so (the command's output and ``documentation/platforms.txt``).

``--fmi 3`` builds the FMI 3.0 variant ``StewartController3.fmu`` from the same model code and the same
shared glue, with the FMI 3 glue in place of the FMI 2 one (the interface of :mod:`fmu.fmi3`, array variables),
with ``binaries/x86_64-linux`` and, with the cross-compiler, ``binaries/x86_64-windows``. Which files of
``fmu/c`` a build takes (:func:`c_sources`): those named ``fmi2_*`` only for FMI 2, ``fmi3_*`` only for FMI 3,
all others (the model, the controller, the shared glue ``fmu_*`` and ``sample_grid.*``, tied to no FMI version)
for both; the FMI headers come from the importer (fmpy ships them), never from ``sources/``.

Two files of ``sources/`` are generated here from :func:`fmu.variables.fmu_variables`:
``model_config.h`` (identifier, GUID, log categories) and ``model_variables.c`` (the table
that maps each value reference to a field of the C ``ModelData`` struct, with its start
value). The GUID is a hash of all sources and the XML, so it changes whenever the code,
a start value or the interface does; :func:`ensure_fmu` uses it to tell a stale build.

Where: :func:`ensure_fmu` (and :func:`build_fmu`) without ``out`` keep the FMU in the project's artefact cache
(:mod:`model.artefacts`: ``$STEWART_CACHE_DIR/StewartController/``, else the user cache folder), keyed by the GUID,
the C compiler's ``--version`` and the fmpy version (its FMI headers); concurrent processes build it once. With
``out`` they write where asked; ``python -m fmu.build`` writes :data:`DEFAULT_FMU` (``build/`` in the current folder)
unless given ``--out``.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from fmu.archive import folder_members, write_reproducible_zip
from fmu.design.gains import GAINS_FILE, translation_gain
from fmu.fmi2 import LOG_CATEGORIES, model_description_xml
from fmu.fmi3 import build_description_xml, fmi3_variables, model_description3_xml, variables3_source
from fmu.variables import MODEL_IDENTIFIER, FmuVariable, fmu_variables
from model.artefacts import C_COMPILERS, find_compiler
from model.parameters import StewartParameters

__all__ = [
    "CFLAGS",
    "C_SOURCE_DIR",
    "DEFAULT_FMU",
    "DEFAULT_FMU3",
    "PLATFORMS",
    "WINDOWS_CFLAGS",
    "FmuBuildError",
    "build_fmu",
    "c_sources",
    "ensure_fmu",
    "find_c_compiler",
    "find_windows_compiler",
    "fmi_headers_dir",
    "main",
    "shipped_platforms",
]

C_SOURCE_DIR = Path(__file__).with_name("c")
DEFAULT_FMU = Path("build") / f"{MODEL_IDENTIFIER}.fmu"
"""Where ``python -m fmu.build`` writes without ``--out`` (relative to the current folder); the co-simulation and the
benchmarks take the FMU from the artefact cache instead (:func:`ensure_fmu` without ``out``)."""
DEFAULT_FMU3 = Path("build") / f"{MODEL_IDENTIFIER}3.fmu"
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fvisibility=hidden", "-ffp-contract=off")
WINDOWS_CFLAGS = (
    *("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-ffp-contract=off", "-static-libgcc", "-s"),
    *("-Wl,--no-insert-timestamp", "-Wl,--image-base=0x180000000"),
)
"""mingw-w64: no -fPIC (PE code is relocatable anyway); only the FMI functions are exported (their ``__declspec(dllexport)``);
libgcc linked in, so the DLL needs only KERNEL32 and msvcrt. Reproducible: no PE timestamp, a fixed ImageBase (ld's automatic
one hashes the output path). Both compilers: ``-ffp-contract=off`` (no fused multiply-add where one compiler would contract and
the other not), and the sources' own ``portable_math.c`` for every transcendental function: the two builds give the same bits."""
WINDOWS_COMPILER = "x86_64-w64-mingw32-gcc"
PLATFORMS: dict[int, dict[str, tuple[str, str]]] = {
    2: {"linux": ("linux64", ".so"), "windows": ("win64", ".dll")},
    3: {"linux": ("x86_64-linux", ".so"), "windows": ("x86_64-windows", ".dll")},
}
"""The ``binaries/`` folder and library suffix for each FMI version and target."""
_GUID_NAMESPACE = uuid.UUID("6f1f3b3e-3c1e-4b8a-9a51-5be3a7f1c0de")


class FmuBuildError(RuntimeError):
    """The FMU cannot be built (no compiler, compiler error, missing headers)."""


def fmi_headers_dir() -> Path:
    """The FMI 2 and FMI 3 headers shipped with fmpy (``fmpy/c-code``)."""
    import fmpy

    path = Path(fmpy.__file__).parent / "c-code"
    for name in ("fmi2Functions.h", "fmi3Functions.h"):
        if not (path / name).is_file():
            raise FmuBuildError(f"the FMI headers are missing from the fmpy installation ({path}/{name})")
    return path


def find_c_compiler() -> str:
    """``$CC`` or the first of cc, gcc, clang on PATH."""
    found, candidates = find_compiler("CC", C_COMPILERS)
    if found is None:
        raise FmuBuildError(f"no C compiler found (tried {', '.join(candidates)}): install gcc or clang, or set CC")
    return found


def find_windows_compiler() -> str | None:
    """The mingw-w64 cross-compiler for the Windows binary: ``$STEWART_MINGW_CC`` if set (empty: none), else
    ``x86_64-w64-mingw32-gcc`` on PATH; None if there is none (the FMU then ships Linux binaries only)."""
    name = os.environ.get("STEWART_MINGW_CC", WINDOWS_COMPILER)
    return shutil.which(name) if name else None


# ---- generated C --------------------------------------------------------------------------


def _log_enum(name: str) -> str:
    """logStatusWarning -> LOG_STATUS_WARNING."""
    out = "".join("_" + ch if ch.isupper() else ch.upper() for ch in name[3:])
    return "LOG" + out


def _c_number(x: float) -> str:
    return repr(float(x))


def config_header(guid: str, n_variables: int) -> str:
    """``model_config.h``: what the glue (``fmu_model.h``) needs to know about the model."""
    enum = ",\n    ".join(_log_enum(name) for name, _ in LOG_CATEGORIES)
    return f"""/* Generated by fmu/build.py from fmu/variables.py: do not edit. */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

#include "stewart_model.h"

#define MODEL_IDENTIFIER {MODEL_IDENTIFIER}
#define MODEL_GUID "{guid}"
#define MODEL_NUMBER_OF_VARIABLES {n_variables}

typedef enum {{
    {enum},
    LOG_NUMBER_OF_CATEGORIES
}} LogCategory;

extern const char *const MODEL_LOG_CATEGORIES[LOG_NUMBER_OF_CATEGORIES];
extern const ModelVariable MODEL_VARIABLES[MODEL_NUMBER_OF_VARIABLES];

#endif
"""


def variables_source(variables: Sequence[FmuVariable]) -> str:
    """``model_variables.c``: value reference -> field of ModelData, start value, range."""
    names = ",\n    ".join(f'"{name}"' for name, _ in LOG_CATEGORIES)
    rows: list[str] = []
    for v in variables:
        if v.vr != len(rows):
            raise FmuBuildError(f"value references must be 0..n-1 in order; {v.name} has {v.vr}")
        ctype = "double" if v.type == "Real" else "int"
        causality = {"parameter": "CAUSALITY_PARAMETER", "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT"}[v.causality]
        start = _c_number(v.start if v.start is not None else 0.0)
        lower = _c_number(v.lower if v.lower is not None else 0.0)
        upper = _c_number(v.upper if v.upper is not None else 0.0)
        rows.append(
            f'    {{"{v.name}", VARIABLE_{v.type.upper()}, {causality}, offsetof(ModelData, {v.field}) + {v.element} * sizeof({ctype}), '
            f"{start}, {int(v.lower is not None)}, {lower}, {int(v.lower_strict)}, {int(v.upper is not None)}, {upper}}}, /* vr {v.vr} */"
        )
    body = "\n".join(rows)
    return f"""/* Generated by fmu/build.py from fmu/variables.py: do not edit. */
#include <stddef.h>

#include "fmu_model.h"

const char *const MODEL_LOG_CATEGORIES[LOG_NUMBER_OF_CATEGORIES] = {{
    {names}
}};

/* Indexed by value reference. */
const ModelVariable MODEL_VARIABLES[MODEL_NUMBER_OF_VARIABLES] = {{
{body}
}};
"""


# ---- the package ------------------------------------------------------------------------------


def c_sources(fmi_version: int) -> list[Path]:
    """The files of ``fmu/c`` an FMI ``fmi_version`` build compiles and ships: its own glue (``fmi2_*`` or ``fmi3_*``), not the
    other standard's, and everything tied to no FMI version (model, controller, shared glue)."""
    own, other = {2: ("fmi2_", "fmi3_"), 3: ("fmi3_", "fmi2_")}[fmi_version]
    paths = [p for p in sorted(C_SOURCE_DIR.iterdir()) if p.suffix in (".c", ".h") and not p.name.startswith(other)]
    if not any(p.name.startswith(own) and p.suffix == ".c" for p in paths):
        raise FmuBuildError(f"the FMI {fmi_version} glue ({own}*.c) is missing from {C_SOURCE_DIR}")
    return paths


def _generated(
    params: StewartParameters, K: np.ndarray | None, fmi_version: int = 2, gains_file: Path = GAINS_FILE
) -> tuple[str, dict[str, str]]:
    """(GUID, {file name: text}) of every file of sources/ plus modelDescription.xml (FMI 2.0 or the FMI 3.0 variant)."""
    variables = fmu_variables(params, K, gains_file)
    files = {p.name: p.read_text() for p in c_sources(fmi_version)}
    files["model_variables.c"] = variables_source(variables)
    placeholder = "{00000000-0000-0000-0000-000000000000}"
    if fmi_version == 3:
        arrays = fmi3_variables(variables)
        files["model_variables3.c"] = variables3_source(arrays, variables)
        c_files = sorted(name for name in files if name.endswith(".c"))
        files["buildDescription.xml"] = build_description_xml(c_files)
        xml_template = model_description3_xml(arrays, placeholder, params.controller.sample_period)
    else:
        c_files = sorted(name for name in files if name.endswith(".c"))
        xml_template = model_description_xml(variables, placeholder, c_files, params.controller.sample_period)
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    digest.update(xml_template.encode() + " ".join(CFLAGS).encode())
    guid = "{" + str(uuid.uuid5(_GUID_NAMESPACE, digest.hexdigest())) + "}"
    files["model_config.h"] = config_header(guid, len(variables))
    files["modelDescription.xml"] = xml_template.replace(placeholder, guid)
    return guid, files


def _compile(sources: Path, library: Path, windows: bool = False) -> None:
    """Compile sources/ into ``library``: with the system C compiler, or with mingw-w64 for Windows."""
    cc = find_windows_compiler() if windows else find_c_compiler()
    if cc is None:
        raise FmuBuildError(f"no Windows cross-compiler ({WINDOWS_COMPILER}) found")
    c_files = sorted(p.name for p in sources.glob("*.c"))
    flags = WINDOWS_CFLAGS if windows else CFLAGS
    # run in sources/ with relative names, the folder mapped away: no build path ends up in the binary
    where = [f"-ffile-prefix-map={sources}=.", "-I.", f"-I{fmi_headers_dir()}"]
    cmd = [cc, *flags, "-shared", *where, *c_files, "-o", str(library.resolve()), "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=sources)
    if result.returncode != 0:
        raise FmuBuildError(f"compiling the FMU failed ({' '.join(cmd)}):\n{result.stderr}")


def _platforms_note(fmi_version: int, shipped: list[str]) -> str:
    missing = [folder for folder, _ in PLATFORMS[fmi_version].values() if folder not in shipped]
    text = f"binaries/: {', '.join(shipped)}\n"
    if missing:
        text += (
            f"not shipped: {', '.join(missing)}: the cross-compiler {WINDOWS_COMPILER} was not found when this FMU was built "
            "(Debian: apt-get install gcc-mingw-w64-x86-64); sources/ compile on any platform with a C99 compiler\n"
        )
    return text


def build_fmu(
    params: StewartParameters | None = None,
    out: Path | None = None,
    K: np.ndarray | None = None,
    fmi_version: int = 2,
    gains_file: Path = GAINS_FILE,
) -> Path:
    """Generate, compile and zip the FMU (FMI 2.0, or the FMI 3.0 variant with ``fmi_version=3``); returns its path
    (written atomically). Linux binary always, Windows binary when :func:`find_windows_compiler` finds mingw-w64.
    The gains (``K`` unless given, the configurations' rotation gains) are ``gains_file``'s, default the committed design.

    Without ``out``: the artefact cache's FMU for these sources and start values, built if the cache has none
    (an entry there is exactly what a build would write: its name holds the GUID, a hash of all of it).
    """
    if fmi_version not in PLATFORMS:
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    params = StewartParameters() if params is None else params
    K = translation_gain(params, gains_file) if K is None else K
    if out is None:
        return _cached_fmu(params, K, fmi_version, gains_file)
    out = Path(out).resolve()
    _, files = _generated(params, K, fmi_version, gains_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmu-build-") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        for name, text in files.items():
            (root / name if name == "modelDescription.xml" else sources / name).write_text(text, newline="\n")
        shipped = []
        for target, (folder, suffix) in PLATFORMS[fmi_version].items():
            windows = target == "windows"
            if windows and find_windows_compiler() is None:
                continue
            (root / "binaries" / folder).mkdir(parents=True)
            _compile(sources, root / "binaries" / folder / f"{MODEL_IDENTIFIER}{suffix}", windows)
            shipped.append(folder)
        (root / "documentation").mkdir()
        (root / "documentation" / "platforms.txt").write_text(_platforms_note(fmi_version, shipped), newline="\n")
        write_reproducible_zip(out, folder_members(root))
    return out


def shipped_platforms(path: Path) -> list[str]:
    """The ``binaries/`` folders of a built FMU that hold the model's library."""
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    parts = [n.split("/") for n in names if n.startswith("binaries/") and n.count("/") == 2]
    return sorted({p[1] for p in parts if p[2].startswith(MODEL_IDENTIFIER)})


def _expected_platforms(fmi_version: int) -> set[str]:
    return {folder for target, (folder, _) in PLATFORMS[fmi_version].items() if target == "linux" or find_windows_compiler() is not None}


def _built_guid(path: Path, fmi_version: int = 2) -> str | None:
    """The GUID of the FMU at ``path`` if it has every binary this machine can build, else None."""
    import xml.etree.ElementTree as ET

    try:
        if not _expected_platforms(fmi_version) <= set(shipped_platforms(path)):
            return None
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
        return root.get("guid") if fmi_version == 2 else root.get("instantiationToken")
    except (OSError, zipfile.BadZipFile, KeyError, ET.ParseError):
        return None


def _cache_key(guid: str) -> list[str]:
    """The artefact cache's key of the FMU with this GUID: the GUID (all sources, the XML, the flags), the compilers, fmpy."""
    from model.artefacts import compiler_identity, package_versions

    windows = find_windows_compiler()
    windows_identity = f"{compiler_identity(windows)} {' '.join(WINDOWS_CFLAGS)}" if windows else "no Windows binary"
    return [guid, compiler_identity(find_c_compiler()), " ".join(CFLAGS), package_versions("fmpy"), windows_identity]


def _cached_fmu(params: StewartParameters, K: np.ndarray, fmi_version: int = 2, gains_file: Path = GAINS_FILE) -> Path:
    from model.artefacts import cached_artefact

    guid, _ = _generated(params, K, fmi_version, gains_file)
    kind = MODEL_IDENTIFIER if fmi_version == 2 else f"{MODEL_IDENTIFIER}{fmi_version}"
    return cached_artefact(kind, _cache_key(guid), lambda path: build_fmu(params, path, K, fmi_version, gains_file), ".fmu")


def ensure_fmu(params: StewartParameters | None = None, out: Path | None = None, fmi_version: int = 2) -> Path:
    """The FMU for ``params`` at ``out`` (default: in the artefact cache), rebuilt only if missing or stale.

    Stale means its GUID differs from the hash of the current C sources, the generated
    XML and start values (parameters and K), so any change to either triggers a build, or that it lacks a binary
    this machine can build (a Windows binary once the cross-compiler is installed).
    In the cache the GUID is part of the entry's key: a changed source or start value is another entry.
    """
    params = StewartParameters() if params is None else params
    K = translation_gain(params)
    if out is None:
        return _cached_fmu(params, K, fmi_version)
    out = Path(out).resolve()
    guid, _ = _generated(params, K, fmi_version)
    if out.is_file() and _built_guid(out, fmi_version) == guid:
        return out
    return build_fmu(params, out, K, fmi_version)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: build the FMU from the default parameters and the committed gain; say which binaries it ships."""
    parser = argparse.ArgumentParser(prog="python -m fmu.build", description=__doc__.splitlines()[0])
    where = f"where to write the .fmu (default {DEFAULT_FMU}, with --fmi 3 {DEFAULT_FMU3})"
    parser.add_argument("--out", type=Path, default=None, help=where)
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    args = parser.parse_args(argv)
    out = args.out if args.out is not None else (DEFAULT_FMU if args.fmi == 2 else DEFAULT_FMU3)
    try:
        path = build_fmu(out=out, fmi_version=args.fmi)
    except (FmuBuildError, RuntimeError) as exc:
        parser.exit(1, f"error: {exc}\n")
    with zipfile.ZipFile(path) as zf:
        note = zf.read("documentation/platforms.txt").decode()
    print(f"wrote {path} (FMI {args.fmi}.0, {path.stat().st_size} bytes)\n{note}", end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
