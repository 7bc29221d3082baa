"""The Windows binaries (FMI 2 ``binaries/win64``, FMI 3 ``binaries/x86_64-windows``), cross-compiled with mingw-w64 and run
under Wine by a small C importer (tests/fmu_host.c) built with the same toolchain: on the main job's recorded inputs their
outputs are within 4 ulp of the Linux binary's.

Needs ``x86_64-w64-mingw32-gcc`` (Debian gcc-mingw-w64-x86-64) and Wine (Debian wine64): without them the tests are skipped
locally and fail on CI (the environment variable CI set), where ``.ci/run`` installs both.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from replay import INPUT_NAMES, OUTPUT_NAMES, Fmu3, recording, replay_fmi2, replay_fmi3

from fmu import build
from fmu.configuration_values import configuration_start_values
from model.signals import INPUTS, OUTPUTS

HOST_SOURCE = Path(__file__).with_name("fmu_host.c")
TYPE_CODES = {"Real": 0, "Float64": 0, "Integer": 1, "Int32": 1, "Boolean": 2}


def find_wine() -> str | None:
    """wine64 or wine on PATH, else Debian's wine64 package location (it puts no command on PATH without the wine package)."""
    for name in ("wine64", "wine"):
        if shutil.which(name):
            return shutil.which(name)
    return "/usr/lib/wine/wine64" if os.access("/usr/lib/wine/wine64", os.X_OK) else None


def _require_toolchain() -> tuple[str, str]:
    mingw, wine = build.find_windows_compiler(), find_wine()
    if mingw is None or wine is None:
        missing = ", ".join(n for n, p in (("x86_64-w64-mingw32-gcc", mingw), ("wine64", wine)) if p is None)
        if os.environ.get("CI"):
            pytest.fail(f"{missing} not found on CI (.ci/run installs gcc-mingw-w64-x86-64 and wine64)")
        pytest.skip(f"{missing} not found (Debian: apt-get install gcc-mingw-w64-x86-64 wine64 --no-install-recommends)")
    return mingw, wine


@pytest.fixture(scope="module")
def wine_host(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path, dict[str, str]]:
    """(wine command, host.exe, environment with a private Wine prefix) for running the replay host."""
    mingw, wine = _require_toolchain()
    root = tmp_path_factory.mktemp("wine")
    exe = root / "fmu_host.exe"
    cmd = [mingw, "-std=c99", "-O2", "-Wall", "-Werror", f"-I{build.fmi_headers_dir()}", str(HOST_SOURCE), "-o", str(exe), "-static-libgcc"]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    env = {**os.environ, "WINEPREFIX": str(root / "prefix"), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    return wine, exe, env


def _replay_file(path: Path, version: int, token: str, params: list[tuple[int, int, list[float]]], in_vr, n_in, out_vr, n_out, rec) -> None:
    with path.open("wb") as f:
        f.write(struct.pack("<I", version) + token.encode().ljust(128, b"\0"))
        f.write(struct.pack("<I", len(params)))
        for kind, vr, values in params:
            f.write(struct.pack("<III", kind, vr, len(values)) + np.asarray(values, dtype="<f8").tobytes())
        f.write(struct.pack(f"<I{len(in_vr)}I", len(in_vr), *in_vr) + struct.pack("<I", n_in))
        f.write(struct.pack(f"<I{len(out_vr)}I", len(out_vr), *out_vr) + struct.pack("<I", n_out))
        f.write(struct.pack("<Idd", len(rec["t"]), float(rec["t"][0]), rec["H"]))
        f.write(np.ascontiguousarray(rec["inputs"], dtype="<f8").tobytes())


def _run_host(wine_host, library: Path, replay: Path, n_out: int) -> np.ndarray:
    wine, exe, env = wine_host
    out = replay.with_suffix(".out")
    cmd = [wine, str(exe), str(library), str(replay), str(out)]
    result = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, check=False)
    assert result.returncode == 0, f"host under Wine failed ({result.returncode}): {result.stderr[-2000:]}"
    return np.fromfile(out, dtype="<f8").reshape(-1, n_out)


def _ulps(a: np.ndarray, b: np.ndarray) -> int:
    """Largest distance in units in the last place between equal-shaped float64 arrays (same-sign finite values)."""
    ia, ib = a.view(np.int64), b.view(np.int64)
    assert np.all(np.sign(a) == np.sign(b)), "a sign differs"
    return int(np.max(np.abs(ia - ib)))


def test_fmu_ships_windows_binaries_where_mingw_is_present(built_fmu, built_fmu3):
    """With the cross-compiler the FMI 2 FMU has binaries/win64 and the FMI 3 one binaries/x86_64-windows, each a PE DLL."""
    _require_toolchain()
    assert build.shipped_platforms(built_fmu.path) == ["linux64", "win64"]
    assert build.shipped_platforms(built_fmu3[0]) == ["x86_64-linux", "x86_64-windows"]
    with zipfile.ZipFile(built_fmu.path) as zf:
        assert zf.read("binaries/win64/StewartController.dll")[:2] == b"MZ"


def test_without_mingw_the_fmu_ships_linux_only_and_says_so(monkeypatch, built_fmu, tmp_path):
    """STEWART_MINGW_CC empty (no cross-compiler): linux64 only, and documentation/platforms.txt says why win64 is missing."""
    monkeypatch.setenv("STEWART_MINGW_CC", "")
    path = build.build_fmu(built_fmu.params, tmp_path / "linux_only.fmu", K=built_fmu.K)
    assert build.shipped_platforms(path) == ["linux64"]
    with zipfile.ZipFile(path) as zf:
        note = zf.read("documentation/platforms.txt").decode()
    assert "not shipped: win64" in note and "x86_64-w64-mingw32-gcc" in note
    assert read_model_description(str(path)).guid == built_fmu.model_description.guid  # same sources, same GUID


@pytest.mark.parametrize("configuration", ["mechanism", "paper"])
def test_win64_dll_under_wine_matches_linux64(built_fmu, wine_host, tmp_path, configuration):
    """FMI 2: the win64 DLL, loaded by the C host under Wine, replays the main job's inputs within 4 ulp of the linux64 binary."""
    rec = recording()
    params = configuration_start_values(built_fmu.params, configuration)
    md = built_fmu.model_description
    v = {x.name: x for x in md.modelVariables}
    encoded = [(TYPE_CODES[v[n].type], v[n].valueReference, [float(x)]) for n, x in params.items()]
    replay = tmp_path / "replay2.bin"
    in_vr, out_vr = [v[n].valueReference for n in INPUT_NAMES], [v[n].valueReference for n in OUTPUT_NAMES]
    _replay_file(replay, 2, md.guid, encoded, in_vr, len(in_vr), out_vr, len(out_vr), rec)
    windows = _run_host(wine_host, built_fmu.unzipdir / "binaries" / "win64" / "StewartController.dll", replay, len(out_vr))
    linux = replay_fmi2(built_fmu, params, rec, name=f"linux-{configuration}")
    assert windows.shape == linux.shape and np.all(np.isfinite(windows))
    ulps = _ulps(windows, linux)
    print(f"win64 vs linux64 ({configuration}): largest difference {ulps} ulp over {windows.size} outputs")
    assert ulps <= 4


def test_fmi3_windows_dll_under_wine_matches_linux(built_fmu, built_fmu3, wine_host, tmp_path):
    """FMI 3: binaries/x86_64-windows under Wine replays the main job's inputs within 4 ulp of binaries/x86_64-linux."""
    rec = recording()
    params = configuration_start_values(built_fmu.params, rec["configuration"])
    fmu = Fmu3(*built_fmu3, name="fmi3-linux")
    arrays = fmu.arrays_for(params)
    encoded = [(TYPE_CODES[fmu.vars[b].type], fmu.vars[b].valueReference, [float(x) for x in vals]) for b, vals in arrays.items()]
    in_vr, out_vr = [fmu.vars[g.name].valueReference for g in INPUTS], [fmu.vars[g.name].valueReference for g in OUTPUTS]
    n_in, n_out = sum(g.size for g in INPUTS), sum(g.size for g in OUTPUTS)
    replay = tmp_path / "replay3.bin"
    _replay_file(replay, 3, fmu.md.guid, encoded, in_vr, n_in, out_vr, n_out, rec)
    windows = _run_host(wine_host, built_fmu3[1] / "binaries" / "x86_64-windows" / "StewartController.dll", replay, n_out)
    linux = replay_fmi3(fmu, params, rec)
    ulps = _ulps(windows, linux)
    print(f"FMI 3 x86_64-windows vs x86_64-linux: largest difference {ulps} ulp over {windows.size} outputs")
    assert ulps <= 4
