"""The Windows binaries (FMI 2 ``binaries/win64``, FMI 3 ``binaries/x86_64-windows``), cross-compiled with mingw-w64 and run
under Wine by a small C importer (tests/fmu_host.c) built with the same toolchain: their outputs are bit for bit the Linux
binary's, on the main job's recorded inputs and for 200 random parameter sets drawn from the XML's ranges (the FMU computes
its trigonometry itself, fmu/c/portable_math.c, so no C library's sin, cos or atan2 enters).

Wine's first start in a fresh prefix can fail under load ("could not load kernel32.dll"): the prefix is booted first with a
generous timeout (wineboot), and a host run that fails in Wine itself (not with the host's own exit status) is retried once,
with a warning saying so.

Needs ``x86_64-w64-mingw32-gcc`` (Debian gcc-mingw-w64-x86-64) and Wine (Debian wine64): without them the tests are skipped
locally and fail on CI (the environment variable CI set), where ``.ci/run`` installs both.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import warnings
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


def _compile_host(cc: str, out: Path, extra: list[str]) -> Path:
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Werror", f"-I{build.fmi_headers_dir()}", str(HOST_SOURCE), "-o", str(out), *extra]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="module")
def wine_host(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path, dict[str, str]]:
    """(wine command, host.exe, environment with a private Wine prefix, booted) for running the replay host."""
    mingw, wine = _require_toolchain()
    root = tmp_path_factory.mktemp("wine")
    exe = _compile_host(mingw, root / "fmu_host.exe", ["-static-libgcc"])
    env = {**os.environ, "WINEPREFIX": str(root / "prefix"), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    boot = subprocess.run([wine, "wineboot", "--init"], capture_output=True, text=True, env=env, timeout=600, check=False)
    if boot.returncode != 0:
        warnings.warn(f"wineboot --init exited with {boot.returncode} ({boot.stderr[-500:]}); the host runs will retry once", stacklevel=1)
    return wine, exe, env


@pytest.fixture(scope="module")
def native_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same replay host compiled for Linux (dlopen), for host-against-host comparisons."""
    return _compile_host(build.find_c_compiler(), tmp_path_factory.mktemp("host") / "fmu_host", ["-ldl"])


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
    (outputs,) = _run_host_many(wine_host, library, [replay], n_out)
    return outputs


def _run_host_many(wine_host, library: Path, replays: list[Path], n_out: int) -> list[np.ndarray]:
    """Outputs of each replay, all in one process of the host under Wine.

    The replays are named relative to their folder (the host's working directory): a Windows command line holds at most
    32 767 characters, which 400 absolute paths in a test worker's temporary folder exceed, and Wine then exits 1 without
    a word."""
    folder = replays[0].parent
    assert all(r.parent == folder for r in replays), "the replays of one host run share a folder"
    pairs = [x.name for r in replays for x in (r, r.with_suffix(".out"))]
    wine, exe, env = wine_host
    cmd = [wine, str(exe), str(library), *pairs]
    assert sum(len(a) + 1 for a in cmd[1:]) < 32_767, "the host's command line exceeds Windows' limit: fewer replays a run"
    result = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=folder, timeout=1200, check=False)
    for attempt in (1, 2):
        # the host names itself on every error it exits with ("fmu_host: ..."); an exit without that is Wine's own
        # (a first start under load), and the run is repeated
        if result.returncode == 0 or "fmu_host:" in result.stderr:
            break
        warnings.warn(f"Wine failed to run the host ({result.returncode}: {result.stderr[-300:]!r}); retry {attempt} of 2", stacklevel=1)
        result = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=folder, timeout=1200, check=False)
    assert result.returncode == 0, f"host under Wine failed ({result.returncode}): {result.stderr[-2000:]}"
    return [np.fromfile(r.with_suffix(".out"), dtype="<f8").reshape(-1, n_out) for r in replays]


def _run_native(host: Path, library: Path, replays: list[Path], n_out: int) -> list[np.ndarray]:
    pairs = [str(x) for r in replays for x in (r, r.with_suffix(".native"))]
    result = subprocess.run([str(host), str(library), *pairs], capture_output=True, text=True, timeout=1200, check=False)
    assert result.returncode == 0, f"native host failed ({result.returncode}): {result.stderr[-2000:]}"
    return [np.fromfile(r.with_suffix(".native"), dtype="<f8").reshape(-1, n_out) for r in replays]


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
    """FMI 2: the win64 DLL, loaded by the C host under Wine, replays the main job's inputs bit for bit as the linux64 binary."""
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
    assert ulps == 0


def test_fmi3_windows_dll_under_wine_matches_linux(built_fmu, built_fmu3, wine_host, tmp_path):
    """FMI 3: binaries/x86_64-windows under Wine replays the main job's inputs bit for bit as binaries/x86_64-linux."""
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
    assert ulps == 0


def _tracked_scale(values: dict[str, float | bool | int]) -> float:
    """How far above sigma_r the resonators may go: freq.max_ratio with the deck-frequency estimator on, else 1."""
    return float(values["freq.max_ratio"]) if values["freq.track"] else 1.0


def random_parameter_sets(md, T: float, n: int, seed: int = 21) -> list[dict[str, float | bool | int]]:
    """n parameter sets within the XML's ranges and the FMU's rules across parameters: sigma_r and rot.ratio (the arguments
    of the resonators' cos and sin) log-uniform over all they may be (2 s sigma_r <= pi / T, ratio s sigma_r < pi / T, s =
    freq.max_ratio with the deck-frequency estimator on, which re-tunes them up to s sigma_r, else 1), the switches (internal
    model, gravity feed-forward, frequency tracking, twist source: 2 and 1 exercise atan2) at random, gains, masses, limits
    scaled at random about their start values, clipped to the XML's ranges; T stays the recording's step. Each set is in the
    order to set it: the switch and freq.max_ratio, then sigma_r, then the ratios, so that every rule holds at every step."""
    rng = np.random.default_rng(seed)
    real = [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real" and v.name != "T"]

    def scaled(v) -> float:
        lower = float(v.min) if v.min is not None else -np.inf
        upper = float(v.max) if v.max is not None else np.inf
        start = float(v.start)
        x = start * float(np.exp(rng.uniform(np.log(0.3), np.log(3.0)))) if start != 0.0 else float(rng.uniform(0.0, 10.0))
        return float(np.clip(x, lower, upper))

    max_ratio = next(v for v in real if v.name == "freq.max_ratio")
    sets = []
    for _ in range(n):
        values: dict[str, float | bool | int] = {"freq.track": bool(rng.integers(2)), "freq.max_ratio": scaled(max_ratio)}
        scale = _tracked_scale(values)
        sigma = float(np.exp(rng.uniform(np.log(1e-3), np.log(0.5 * np.pi / (T * scale) * (1 - 1e-9)))))
        values["sigma_r"] = sigma
        top = min(1000.0, np.pi / (T * sigma * scale) * (1 - 1e-9))
        for h in range(1, 5):
            values[f"rot.ratio[{h}]"] = float(np.exp(rng.uniform(np.log(1e-3), np.log(top))))
        for v in real:
            if v.name in values or v.name.startswith(("anchor", "ff.cylinder_com", "ff.piston_com", "ws.length_")):
                continue  # the geometry (and the legs' usable range) stays the mechanism's: a random one is mostly singular
            values[v.name] = scaled(v)
        nodes = sorted(float(values[f"rot.schedule_ratio[{m}]"]) for m in range(1, 9))  # the FMU's rule: ascending strictly
        values.update({f"rot.schedule_ratio[{m}]": x for m, x in enumerate(nodes, 1)})
        values["cond_max"] = max(float(values["cond_max"]), 1e3)  # J_T's condition number on the recording stays below
        values["rot.internal_model"] = bool(rng.integers(2))
        values["gravity_feedforward"] = bool(rng.integers(2))
        values["base_twist_source"] = int(rng.integers(3))
        sets.append(values)
    return sets


def test_random_parameter_sets_pushed_past_the_nyquist_rules_are_refused(built_fmu):
    """The rules random_parameter_sets respects are the FMU's: 40 of its sets, each pushed just past one of them (a ratio
    to pi / (T s sigma_r), or sigma_r to 0.5 pi / (T s)), are every one refused with fmi2Error and a message naming Nyquist,
    while the sets themselves are accepted."""
    from controller_fmu import ControllerFmu
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Error

    md = built_fmu.model_description
    T = float(next(v.start for v in md.modelVariables if v.name == "T"))
    base = configuration_start_values(built_fmu.params)
    rng = np.random.default_rng(5)
    refused, kinds = 0, set()
    for i, values in enumerate(random_parameter_sets(md, T, 40)):
        ok = ControllerFmu(built_fmu, f"ok{i}").start(parameters={**values, **{n: x for n, x in base.items() if n not in values}})
        ok.free()
        scale, pushed = _tracked_scale(values), dict(values)
        h = int(rng.integers(1, 5))
        limit = np.pi / (T * float(values["sigma_r"]) * scale)
        if rng.integers(2) and limit * (1 + 1e-6) <= 1000.0:  # within the ratio's XML range: only the rule is broken
            pushed[f"rot.ratio[{h}]"], kind = limit * (1 + 1e-6), "ratio"
        else:
            pushed["sigma_r"], kind = 0.5 * np.pi / (T * scale) * (1 + 1e-6), "sigma_r"
        fmu = ControllerFmu(built_fmu, f"past{i}")
        with pytest.raises(FMICallException) as info:
            fmu.start(parameters={**pushed, **{n: x for n, x in base.items() if n not in pushed}})
        assert info.value.status == fmi2Error
        message = fmu.log.messages("logStatusError")[-1]
        assert "Nyquist" in message, message
        fmu.free()
        refused, kinds = refused + 1, kinds | {(kind, bool(values["freq.track"]))}
    assert refused == 40 and len(kinds) == 4  # both rules, with and without the tracked range


def test_win64_dll_under_wine_matches_linux64_bit_for_bit_over_random_parameter_sets(built_fmu, wine_host, native_host, tmp_path):
    """FMI 2, 200 random parameter sets (random_parameter_sets) on the first 300 recorded samples: the win64 DLL under Wine
    and the linux64 .so, each loaded by the same host compiled for its platform, give identical bits (0 ulp) for every
    output of every set; the sets do change the outputs (the comparison is not of one run 200 times)."""
    rec = recording()
    rec = {**rec, "t": rec["t"][:300], "inputs": rec["inputs"][:300]}
    md = built_fmu.model_description
    v = {x.name: x for x in md.modelVariables}
    in_vr, out_vr = [v[n].valueReference for n in INPUT_NAMES], [v[n].valueReference for n in OUTPUT_NAMES]
    base = configuration_start_values(built_fmu.params, rec["configuration"])
    replays = []
    for i, values in enumerate(random_parameter_sets(md, float(v["T"].start), 200)):
        merged = {**values, **{n: x for n, x in base.items() if n not in values}}  # sigma_r first, then the ratios: the rules hold
        encoded = [(TYPE_CODES[v[n].type], v[n].valueReference, [float(x)]) for n, x in merged.items()]
        replays.append(tmp_path / f"set{i:03d}.bin")
        _replay_file(replays[-1], 2, md.guid, encoded, in_vr, len(in_vr), out_vr, len(out_vr), rec)
    unzipped = built_fmu.unzipdir / "binaries"
    windows = _run_host_many(wine_host, unzipped / "win64" / "StewartController.dll", replays, len(out_vr))
    linux = _run_native(native_host, unzipped / "linux64" / "StewartController.so", replays, len(out_vr))
    differing = [i for i, (w, lx) in enumerate(zip(windows, linux, strict=True)) if w.tobytes() != lx.tobytes()]
    print(f"win64 vs linux64: {len(replays) - len(differing)} of {len(replays)} random parameter sets bit for bit")
    assert not differing, f"sets {differing[:10]} differ, by up to {max(_ulps(windows[i], linux[i]) for i in differing)} ulp"
    assert all(np.all(np.isfinite(w)) for w in windows)
    assert len({w.tobytes() for w in windows}) == len(windows)
