"""The plant benchmark runs and prints what the issue asks of it (its figures are measured, not asserted).

What can be checked without asserting a speed: every plant line is there, its real-time factor is the communication
step over its own CPU time per step, the multibody plant keeps its loop closed while it is timed, and the split of a
compiled step adds up.
"""

from __future__ import annotations

import re

import pytest

from model import bench

H_US = 10_000.0  # the benchmark's communication step, 10 ms, in us
_PLANT_LINE = re.compile(
    r"^(rigid|multibody) \((.*?)\):\s+([0-9.]+) us/step \(wall [0-9.]+\), real-time factor: ([0-9.]+), (.*)$", flags=re.MULTILINE
)


@pytest.fixture(scope="module")
def out() -> str:
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        bench.main(["--seconds", "0.05", "--repeat", "1"])
    return buffer.getvalue()


def test_every_plant_variant_is_timed(out: str) -> None:
    variants = {(plant, how.split(",")[0]) for plant, how, *_ in _PLANT_LINE.findall(out)}
    assert variants == {("rigid", "RK4"), ("multibody", "compiled loop"), ("multibody", "python loop")}
    assert len(_PLANT_LINE.findall(out)) == 6, "rigid with end stops enforced / counted, multibody x 2 loops x 2 leg modes"


def test_real_time_factor_is_the_step_over_the_cpu_time_per_step(out: str) -> None:
    for plant, how, us, factor, _ in _PLANT_LINE.findall(out):
        # both printed to one decimal: the factor H / cpu within its rounding plus the propagated rounding of cpu
        expected = H_US / float(us)
        assert float(factor) == pytest.approx(expected, abs=0.05 + expected * 0.05 / float(us) + 1e-9), f"{plant} ({how})"


def test_the_timed_multibody_runs_keep_the_loop_closed(out: str) -> None:
    residuals = [
        float(re.search(r"closure residual ([0-9.e+-]+) m", rest)[1]) for p, _, _, _, rest in _PLANT_LINE.findall(out) if p == "multibody"
    ]
    assert len(residuals) == 4 and max(residuals) < 1e-6


def test_a_compiled_step_splits_into_the_cpp_call_and_python_around_it(out: str) -> None:
    split = re.search(r"the C\+\+ call ([0-9.]+) us, Python around it ([0-9.-]+) us, of ([0-9.]+) us", out)
    assert split, out
    cpp, python, total = (float(x) for x in split.groups())
    assert 0 < cpp < total and cpp + python == pytest.approx(total, abs=0.15)  # three figures each rounded to 0.1 us
    # the prescribed base's formulation: the fixed-base tree (nv = 24) with the 18 loop-closure rows, no weld rows
    assert re.search(
        r"one constraintDynamics call from Python \(the prescribed base's fixed model: nv = 24, 18 constraint rows\): [0-9.]+ us", out
    )
