"""The compiled CSV formatter (cosim/c/number_format.c) writes each number as Python's ``"%.10g" % x`` does, byte for
byte: on every kind of double (random bit patterns: subnormals, NaNs of either sign), on near and exact ties at the 11th
digit (where its fast path hands over to snprintf), at the fixed/exponent boundaries of %g and at the edges of its powers
of ten; and without a C compiler the files are the same, in Python's text."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

from cosim.report import csv_stream
from cosim.report.csv_stream import RowFile, RowWriterProcess, compiled_text, python_text, write_csv_rows


def _python(values: np.ndarray) -> list[str]:
    return ["%.10g" % x for x in values.tolist()]  # noqa: UP031 (the reference: np.savetxt's % formatting)


def _compiled(values: np.ndarray) -> list[str]:
    text = compiled_text()
    if text is None:
        pytest.skip("no C compiler: the compiled formatter is not built")
    return text(values.reshape(-1, 1)).split("\n")[:-1]


def _ties(rng: np.random.Generator, n: int) -> np.ndarray:
    """(k + 1/2) 10^j for 10-digit k: the 11th digit a 5 (as near as a double gets), with both neighbours."""
    k = rng.integers(10**9, 10**10, n).astype(float) + 0.5
    x = k * 10.0 ** (rng.integers(-48, 36, n) - 9.0)
    return np.concatenate([x, np.nextafter(x, np.inf), np.nextafter(x, -np.inf)])


def _cases() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(2026)
    powers = 10.0 ** np.arange(-323, 309, dtype=float)
    return {
        "bit patterns": rng.integers(0, 2**64, 200_000, dtype=np.uint64).view(np.float64),
        "every magnitude": rng.standard_normal(200_000) * 10.0 ** rng.uniform(-45, 45, 200_000),
        "near ties": _ties(rng, 60_000),
        "exact ties": rng.integers(-(10**10), 10**10, 20_000) + 0.5,  # exact doubles with a 5 at the 11th digit
        "powers of ten": np.concatenate([powers, np.nextafter(powers, 0), np.nextafter(powers, np.inf)]),
        "millis": np.arange(-50_000, 50_000) * 1e-3,
        "specials": np.array(
            [
                *(0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308),
                *(1e-4, 9.9999999995e-5, 9.999999999e-5, 1e-5, 9999999999.5, 9999999999.4999, 999999999.95, 1e10, 1e22, 1e23),
                *(1e-35, 1e-36, 1e32, 1e33, 0.1, 0.2, 0.3, 123456789012.0, 1234567890.5, 1234567891.5, 2.5, 0.5),
            ]
        ),
    }


@pytest.mark.parametrize("case", list(_cases()))
def test_the_compiled_text_is_pythons_byte_for_byte(case: str) -> None:
    values = _cases()[case]
    got, expected = _compiled(values), _python(values)
    assert len(got) == len(expected)
    wrong = [(x, e, g) for x, e, g in zip(values.tolist(), expected, got, strict=True) if e != g]
    assert not wrong, f"{len(wrong)} of {len(values)} differ, e.g. (x, Python's, compiled) {wrong[:3]}"


def test_rows_are_savetxts_lines_in_either_text() -> None:
    data = np.random.default_rng(5).standard_normal((300, 7)) * 10.0 ** np.arange(-3, 4)
    data[0, :3] = [np.nan, -np.inf, -0.0]
    expected = io.StringIO()
    np.savetxt(expected, data, delimiter=",", fmt="%.10g")
    for text in (python_text, compiled_text() or python_text):
        got = io.StringIO()
        assert write_csv_rows(got, data, rows=64, text=text) == len(expected.getvalue())  # the characters written
        assert got.getvalue() == expected.getvalue()


def test_without_a_compiler_the_files_are_the_same_in_pythons_text(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = np.random.default_rng(9).standard_normal((3000, 80)) * 1e-3  # > 1 MiB of text: the writer syncs on the way
    with_compiler = RowWriterProcess(tmp_path / "compiled.csv", "h")
    with_compiler.write(data)
    with_compiler.finish()
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    compiled_text.cache_clear()
    try:
        assert compiled_text() is None
        assert csv_stream.rows_text() is python_text
        here, there = RowFile(tmp_path / "here.csv", "h"), RowWriterProcess(tmp_path / "there.csv", "h")
        for sink in (here, there):
            sink.write(data)
            sink.finish()
    finally:
        compiled_text.cache_clear()
    expected = (tmp_path / "compiled.csv").read_bytes()
    assert (tmp_path / "here.csv").read_bytes() == (tmp_path / "there.csv").read_bytes() == expected
