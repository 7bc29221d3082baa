"""Reproducible FMUs: the same sources give the same bytes, whichever folder they are built in.

Two builds in two temporary folders are byte-identical (FMI 2.0 and 3.0, Linux and, with mingw-w64, Windows binaries);
no build path is in a binary; the DLL has no PE timestamp and a fixed ImageBase; every zip entry has the fixed date, in
sorted order; the .ssp built from one build holds exactly the FMU of another (fmu/ssp.py).
"""

from __future__ import annotations

import re
import struct
import zipfile
from pathlib import Path

import pytest

from fmu import build
from fmu.archive import FIXED_DATE
from fmu.ssp import FMU_RESOURCE, build_ssp

IMAGE_BASE = 0x180000000  # fmu.build.WINDOWS_CFLAGS


@pytest.fixture(scope="module")
def twice(built_fmu, tmp_path_factory) -> tuple[Path, Path]:
    """The FMI 2.0 FMU built again in two fresh folders (paths of different lengths: nothing may follow them)."""
    a = build.build_fmu(built_fmu.params, tmp_path_factory.mktemp("first") / "a.fmu", K=built_fmu.K)
    b = build.build_fmu(built_fmu.params, tmp_path_factory.mktemp("second-with-a-longer-name") / "b" / "b.fmu", K=built_fmu.K)
    return a, b


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def test_two_builds_in_two_folders_are_byte_identical(twice, built_fmu):
    """The whole .fmu (and so each member: XML, sources, every binary) is the same bytes, and the same as the session's FMU."""
    a, b = twice
    different = [name for name, data in _members(a).items() if _members(b).get(name) != data]
    assert not different, f"members differ between two builds: {different}"
    assert a.read_bytes() == b.read_bytes() == built_fmu.path.read_bytes()


def test_two_fmi3_builds_are_byte_identical(built_fmu3, tmp_path):
    """The FMI 3.0 variant too."""
    again = build.build_fmu(out=tmp_path / "again" / "StewartController3.fmu", fmi_version=3)
    assert again.read_bytes() == built_fmu3[0].read_bytes()


def test_zip_entries_have_the_fixed_date_in_sorted_order(twice):
    a, _ = twice
    with zipfile.ZipFile(a) as zf:
        infos = zf.infolist()
    assert [i.filename for i in infos] == sorted(i.filename for i in infos)
    assert {i.date_time for i in infos} == {FIXED_DATE}


def test_no_build_path_is_in_a_binary(twice):
    """No absolute path (the temporary build folder, the checkout, the FMI headers' folder) in the .so or the .dll: only
    the C files' plain names (ELF symbol table)."""
    a, _ = twice
    binaries = {n: d for n, d in _members(a).items() if n.startswith("binaries/")}
    assert binaries
    for name, data in binaries.items():
        strings = re.findall(rb"[\x20-\x7e]{4,}", data)
        paths = [s for s in strings if re.search(rb"/(tmp|home|root|work|usr)/|fmu-build-|pytest-of-|[A-Za-z]:\\\\", s)]
        assert not paths, f"{name} holds build paths: {paths[:5]}"


def test_the_dll_has_no_timestamp_and_a_fixed_image_base(twice):
    """PE/COFF header of binaries/win64/StewartController.dll: TimeDateStamp 0, ImageBase the one the build fixes."""
    if build.find_windows_compiler() is None:
        pytest.skip("no mingw-w64: the FMU ships no DLL")
    dll = _members(twice[0])["binaries/win64/StewartController.dll"]
    pe = struct.unpack_from("<I", dll, 0x3C)[0]
    assert dll[pe : pe + 4] == b"PE\0\0"
    (timestamp,) = struct.unpack_from("<I", dll, pe + 8)
    magic, image_base = struct.unpack_from("<H", dll, pe + 24)[0], struct.unpack_from("<Q", dll, pe + 24 + 24)[0]
    assert magic == 0x20B  # PE32+
    assert (timestamp, image_base) == (0, IMAGE_BASE)


def test_the_ssp_holds_exactly_the_standalone_fmu_and_is_reproducible(twice, built_fmu, tmp_path):
    """An .ssp around one build holds, byte for byte, the FMU of another build; two .ssp files are byte-identical."""
    a, b = twice
    first = build_ssp(a, tmp_path / "one" / "StewartController.ssp", built_fmu.params)
    second = build_ssp(b, tmp_path / "two" / "StewartController.ssp", built_fmu.params)
    assert _members(first)[FMU_RESOURCE] == built_fmu.path.read_bytes()
    assert first.read_bytes() == second.read_bytes()
