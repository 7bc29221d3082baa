"""The FMU's own sin, cos and atan2 (fmu/c/portable_math.c): within 1 ulp of the correctly rounded result (mpmath at 300
bits) over dense random arguments of every magnitude, C99 Annex F's special values, the same bits from the Linux and the
mingw-w64 build (run under Wine), and no transcendental function of the C library left in the FMU's objects.

The library under test is compiled from the FMU's source with the FMU's own flags (fmu.build.CFLAGS)."""

from __future__ import annotations

import ctypes
import itertools
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import mpmath
import numpy as np
import pytest

from fmu import build

SOURCE = build.C_SOURCE_DIR / "portable_math.c"
TRANSCENDENTAL = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp", "exp2", "expm1", "log"}
TRANSCENDENTAL |= {"log2", "log10", "log1p", "pow", "cbrt", "hypot", "sincos", "erf", "erfc", "tgamma", "lgamma"}


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    out = tmp_path_factory.mktemp("portable") / "portable_math.so"
    cmd = [build.find_c_compiler(), *build.CFLAGS, "-fvisibility=default", "-shared", str(SOURCE), "-o", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    library = ctypes.CDLL(str(out))
    for name, n in (("portable_sin", 1), ("portable_cos", 1), ("portable_atan2", 2)):
        getattr(library, name).restype = ctypes.c_double
        getattr(library, name).argtypes = [ctypes.c_double] * n
    return library


def _rounded(x: mpmath.mpf) -> float:
    """x rounded to the nearest double (ties to even)."""
    return float(mpmath.libmp.to_float(x._mpf_, rnd="n")) if x != 0 else 0.0


def _ulps(a: float, b: float) -> int:
    """Distance in doubles between a and b (across zero too)."""

    def ordinal(x: float) -> int:
        i = int(np.array(x).view(np.int64))
        return i if i >= 0 else -(i & 0x7FFFFFFFFFFFFFFF)

    return abs(ordinal(a) - ordinal(b))


def _worst(f, reference, arguments) -> tuple[int, tuple]:
    mpmath.mp.prec = 300
    worst, where = 0, ()
    for args in arguments:
        u = _ulps(f(*args), _rounded(reference(*(mpmath.mpf(a) for a in args))))
        if u > worst:
            worst, where = u, args
    return worst, where


def _angles(rng: np.random.Generator, n: int) -> list[tuple[float]]:
    """Arguments the resonators use (0 .. pi), a few periods, large, huge (up to DBL_MAX) and next to multiples of pi/2."""
    mpmath.mp.prec = 300
    near = [float(k * mpmath.pi / 2) for k in rng.integers(1, 2**40, n // 5)]
    huge = 10.0 ** rng.uniform(3, 308, n // 5) * rng.choice([-1, 1], n // 5)
    tiny = 10.0 ** rng.uniform(-320, 0, n // 10)
    xs = [*rng.uniform(0, np.pi, n // 4), *rng.uniform(-30, 30, n // 4), *near, *huge, *tiny, 1e22, 6381956970095103 * 2.0**797]
    return [(float(x),) for x in xs]


@pytest.mark.parametrize("name", ["sin", "cos"])
def test_sin_and_cos_are_within_one_ulp_of_the_correctly_rounded_result(lib, name):
    """40 000 arguments of every magnitude (argument reduction exact however large |x| is): at most 1 ulp from mpmath's
    correctly rounded value."""
    worst, where = _worst(getattr(lib, f"portable_{name}"), getattr(mpmath, name), _angles(np.random.default_rng(5), 40000))
    print(f"portable_{name}: largest distance {worst} ulp from the correctly rounded result (at {where})")
    assert worst <= 1, (worst, where)


def test_atan2_is_within_one_ulp_of_the_correctly_rounded_result(lib):
    """36 000 pairs in all four quadrants, |y / x| from 1e-300 to 1e300 and near 1: at most 1 ulp from mpmath's atan2."""
    rng = np.random.default_rng(6)
    n = 12000
    scale = lambda: 10.0 ** rng.uniform(-150, 150, n) * rng.choice([-1, 1], n)  # noqa: E731
    wide = list(zip(scale(), scale(), strict=True))
    unit = list(zip(rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), strict=True))
    close = [(x * (1 + d), x) for x, d in zip(rng.uniform(0.1, 10, n), rng.uniform(-1e-3, 1e-3, n), strict=True)]
    pairs = [(float(y), float(x)) for y, x in wide + unit + close] + [(1e-300, 1e300), (5e-324, 1.0), (1e308, 1e-308)]
    worst, where = _worst(lib.portable_atan2, mpmath.atan2, pairs)
    print(f"portable_atan2: largest distance {worst} ulp from the correctly rounded result (at {where})")
    assert worst <= 1, (worst, where)


def test_special_values_follow_c99_annex_f(lib):
    """Signed zeros, infinities, NaN, the smallest and largest doubles: exactly what C99 Annex F prescribes (the values, and
    the sign of a zero), here compared with Python's math (glibc's correctly rounded special cases)."""
    values = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, math.nan, 5e-324, -5e-324, 1.7976931348623157e308, -2.0]

    def same(a: float, b: float) -> bool:
        return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))

    for y, x in itertools.product(values, values):
        assert same(lib.portable_atan2(y, x), math.atan2(y, x)), (y, x)
    for x in values:
        assert same(lib.portable_sin(x), math.sin(x) if math.isfinite(x) else math.nan), x
        assert same(lib.portable_cos(x), math.cos(x) if math.isfinite(x) else math.nan), x


def test_the_table_of_two_over_pi_is_2_over_pi():
    """The 1216 bits of 2/pi in portable_math.c (the argument reduction's table) are those of 2/pi (mpmath at 1400 bits)."""
    text = SOURCE.read_text()
    table = re.search(r"TWO_OVER_PI\[\d+\] = \{([^}]*)\}", text)
    assert table is not None
    words = [int(w, 16) for w in re.findall(r"0x([0-9A-F]{8})", table.group(1))]
    mpmath.mp.prec = 1400
    bits = int(mpmath.floor(2 / mpmath.pi * mpmath.mpf(2) ** (32 * len(words))))
    assert len(words) == 38 and bits == int("".join(f"{w:08X}" for w in words), 16)


def _undefined_symbols(nm: str, cc: str, flags: tuple[str, ...], sources: Path, tmp: Path) -> set[str]:
    """Functions the FMU's objects take from outside (nm -u), compiled by cc with flags."""
    names: set[str] = set()
    for c_file in sorted(sources.glob("*.c")):
        obj = tmp / (c_file.stem + ".o")
        cmd = [cc, *flags, "-c", "-I.", f"-I{build.fmi_headers_dir()}", c_file.name, "-o", str(obj)]
        subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=sources)
        out = subprocess.run([nm, "-u", str(obj)], check=True, capture_output=True, text=True).stdout
        names |= {line.split()[-1] for line in out.splitlines() if line.strip()}
    return names


def test_the_fmu_objects_call_no_transcendental_function_of_the_c_library(built_fmu, tmp_path):
    """Each object of the FMU's sources, from the system compiler and (where present) mingw-w64, references none of the C
    library's transcendental functions: a sin or cos added to the controller without portable_math fails here."""
    sources = built_fmu.unzipdir / "sources"
    found = _undefined_symbols("nm", build.find_c_compiler(), build.CFLAGS, sources, tmp_path)
    assert "portable_sin" in found or "portable_cos" in found  # the controller does call them (the check sees calls)
    assert not found & TRANSCENDENTAL, sorted(found & TRANSCENDENTAL)
    mingw = build.find_windows_compiler()
    if mingw is not None and shutil.which("x86_64-w64-mingw32-nm"):
        windows_flags = tuple(f for f in build.WINDOWS_CFLAGS if not f.startswith(("-Wl,", "-s", "-static")))
        found = _undefined_symbols("x86_64-w64-mingw32-nm", mingw, windows_flags, sources, tmp_path)
        assert not found & TRANSCENDENTAL, sorted(found & TRANSCENDENTAL)


_DRIVER = r"""
#include <stdio.h>
#include "portable_math.h"
int main(int argc, char **argv) {
    FILE *in = fopen(argv[1], "rb"), *out = fopen(argv[2], "wb");
    double x[2], y[3];
    if (argc != 3 || in == NULL || out == NULL) return 2;
    while (fread(x, sizeof(double), 2, in) == 2) {
        y[0] = portable_sin(x[0]);
        y[1] = portable_cos(x[0]);
        y[2] = portable_atan2(x[0], x[1]);
        if (fwrite(y, sizeof(double), 3, out) != 3) return 2;
    }
    return fclose(out) == 0 ? 0 : 2;
}
"""


def test_linux_and_windows_builds_give_the_same_bits(tmp_path):
    """200 000 argument pairs (the resonators' range 0 .. pi, and wide ranges for atan2): the Linux build and the mingw-w64
    build run under Wine give identical bits for sin, cos and atan2 (the C libraries' own differ on about 1 in 800)."""
    from test_fmu_win64 import _require_toolchain

    mingw, wine = _require_toolchain()
    rng = np.random.default_rng(7)
    n = 200_000
    args = np.column_stack([np.concatenate([rng.uniform(0, np.pi, n // 2), rng.uniform(-1e6, 1e6, n // 2)]), rng.normal(size=n)])
    args.astype("<f8").tofile(tmp_path / "args.bin")
    (tmp_path / "driver.c").write_text(_DRIVER)
    common = ["-I", str(build.C_SOURCE_DIR), str(tmp_path / "driver.c"), str(SOURCE)]
    subprocess.run([build.find_c_compiler(), *build.CFLAGS, *common, "-o", str(tmp_path / "linux")], check=True, capture_output=True)
    windows_flags = [f for f in build.WINDOWS_CFLAGS if not f.startswith("-Wl,--image-base")]
    subprocess.run([mingw, *windows_flags, *common, "-o", str(tmp_path / "windows.exe")], check=True, capture_output=True)
    subprocess.run([str(tmp_path / "linux"), str(tmp_path / "args.bin"), str(tmp_path / "linux.bin")], check=True)
    env = {**os.environ, "WINEPREFIX": str(tmp_path / "prefix"), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    cmd = [wine, str(tmp_path / "windows.exe"), str(tmp_path / "args.bin"), str(tmp_path / "windows.bin")]
    if subprocess.run(cmd, env=env, capture_output=True, timeout=600, check=False).returncode != 0:
        subprocess.run(cmd, env=env, capture_output=True, timeout=600, check=True)  # Wine's first start may fail under load
    linux = np.fromfile(tmp_path / "linux.bin", dtype="<f8").reshape(-1, 3)
    windows = np.fromfile(tmp_path / "windows.bin", dtype="<f8").reshape(-1, 3)
    assert linux.shape == (n, 3) and windows.shape == (n, 3)
    assert linux.tobytes() == windows.tobytes(), f"{int(np.sum(linux != windows))} results differ"
