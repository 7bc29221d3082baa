"""The plant benchmark runs and prints what the issue asks of it (its figures are measured, not asserted)."""

from __future__ import annotations

import re

import pytest

from model import bench


def test_plant_benchmark_prints_its_figures(capsys: pytest.CaptureFixture[str]) -> None:
    bench.main(["--seconds", "0.05", "--repeat", "1"])
    out = capsys.readouterr().out
    factors = re.findall(r"^multibody \((compiled|python) loop.*real-time factor: ([0-9.]+)", out, flags=re.MULTILINE)
    assert {loop for loop, _ in factors} == {"compiled", "python"} and all(float(f) > 0 for _, f in factors)
    assert re.search(r"^rigid .*real-time factor: [0-9.]+", out, flags=re.MULTILINE)
    assert re.search(r"one constraintDynamics call from Python .*: [0-9.]+ us", out)
    split = re.search(r"the C\+\+ call ([0-9.]+) us, Python around it ([0-9.-]+) us, of ([0-9.]+) us", out)
    assert split and 0 < float(split[1]) < float(split[3])
