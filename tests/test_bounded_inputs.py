"""Bounded input handling before any work: YAML alias bombs, oversized and deeply nested files, long base-motion CSVs
(read only as far as the run needs), sweeps whose case count is too large, infinite random bounds, case names and
duplicate cases; each refused with exit 2 and a message naming the cause, nothing written."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from cosim.campaign import cli as sweep_cli
from cosim.campaign.spec import SweepError, load_sweep
from cosim.run import main
from cosim.scenario import base_csv
from cosim.scenario.base_csv import read_base_csv
from cosim.scenario.schema import ScenarioError
from cosim.scenario.yaml_input import MAX_FILE_BYTES, read_yaml
from model.base_motion import TabulatedBaseMotion

REPO = Path(__file__).resolve().parents[1]
FAST = "plant: {type: rigid}\nbase_motion: {type: still}\ncontroller: {type: uncontrolled}\noutputs: {plots: false, animation: false}\n"
LAUGHS = "".join(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]\n" for i in range(1, 10))


def _bomb(where: str) -> str:
    """A "billion laughs": 9 levels of 9 aliases each (9^9 ~ 3.9e8 nodes expanded) under ``where``."""
    nested = "".join(f"    l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]\n" for i in range(1, 10))
    if where == "plant.parameters":
        return "duration: 1.0\nplant:\n  type: rigid\n  parameters:\n    l0: &l0 lol\n" + nested
    body = "  l0: &l0 lol\n" + nested.replace("    ", "  ")
    if where == "description":
        return "duration: 1.0\ndescription:\n" + body
    return "duration: 1.0\nunknown_key:\n" + body


@pytest.mark.parametrize("where", ["plant.parameters", "description", "an unknown key"])
def test_an_alias_bomb_is_refused_at_once(tmp_path: Path, where: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(_bomb(where))
    a = time.monotonic()
    assert main([str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert time.monotonic() - a < 10
    err = capsys.readouterr().err
    assert "YAML nodes with its aliases expanded" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_an_alias_count_below_the_limit_is_read(tmp_path: Path) -> None:
    """Aliases themselves are fine: a few levels that expand to a few thousand nodes load as before."""
    path = tmp_path / "a.yaml"
    path.write_text("a: &a [1, 2, 3]\nb: [*a, *a, *a]\n")
    assert read_yaml(path, "file", ScenarioError) == {"a": [1, 2, 3], "b": [[1, 2, 3]] * 3}


@pytest.mark.parametrize("tail", ["unknown_key: [" + "1, " * 100 + "1]\n", "duration: [" + "1.0, " * 100 + "1.0]\n"])
def test_a_scenario_above_the_size_limit_is_refused_naming_its_size(tmp_path: Path, tail: str, capsys) -> None:
    path = tmp_path / "big.yaml"
    with path.open("w") as fh:
        fh.write(FAST)
        fh.write("description: '" + "x" * (3 * MAX_FILE_BYTES) + "'\n")
        fh.write(tail)
    assert main([str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "3.0 MiB" in err and "at most 1 MiB" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_a_huge_list_where_a_number_goes_is_named_not_printed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(FAST + "duration: [" + ", ".join(["1.0"] * 20000) + "]\n")
    assert main([str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "duration = [1.0, 1.0" in err and "characters)" in err and len(err) < 2000


def test_deep_nesting_and_a_fifo_are_refused(tmp_path: Path) -> None:
    deep = tmp_path / "deep.yaml"
    deep.write_text("a: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ScenarioError, match="nest"):
        read_yaml(deep, "scenario file", ScenarioError)
    # /dev/zero never ends: only the limit plus one byte is read
    with pytest.raises(ScenarioError, match="at most 1 MiB"):
        read_yaml(Path("/dev/zero"), "scenario file", ScenarioError)


# ---- long base-motion CSVs -----------------------------------------------------------------------------------------
def _write_csv(path: Path, rows: int, dt: float = 0.01) -> None:
    with path.open("w") as fh:
        fh.write("t,x,y,z,alpha,beta,gamma\n")
        for start in range(0, rows, 100_000):
            t = dt * np.arange(start, min(rows, start + 100_000))
            block = np.column_stack([t, 0.01 * np.sin(t), 0 * t, 0.005 * np.sin(0.7 * t), 0.02 * np.sin(0.3 * t), 0 * t, 0 * t])
            np.savetxt(fh, block, delimiter=",", fmt="%.8g")


def test_a_long_csv_is_read_only_as_far_as_the_run_needs(tmp_path: Path) -> None:
    path = tmp_path / "long.csv"
    _write_csv(path, 100_000)
    motion = read_base_csv(path, 20.0)
    assert motion._t1 == pytest.approx(20.0 + 0.01 * (base_csv.ROWS_PAST_END + 1))
    full = TabulatedBaseMotion.from_csv(path)
    t = np.linspace(0.0, 20.0, 997)
    assert np.max(np.abs(motion.sample(t) - full.sample(t))) < 1e-12, "the rows left out do not change the motion in the run"


def test_a_run_that_needs_more_rows_than_the_limit_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "long.csv"
    _write_csv(path, 5000)
    monkeypatch.setattr(base_csv, "MAX_ROWS", 1000)
    with pytest.raises(ValueError, match="needs more than 1000 rows"):
        read_base_csv(path, 30.0)
    assert read_base_csv(path, 5.0)._t1 < 6.0


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_the_row_count_found_before_parsing_agrees_with_the_reading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, newline: str) -> None:
    """Around the limit (files one row short of it to beyond it, run ends around the decisive row's time), the check
    made before parsing (newlines counted, one time read) refuses exactly the runs the block-by-block reading refuses;
    with blank lines it leaves the decision to the reading."""
    monkeypatch.setattr(base_csv, "MAX_ROWS", 1000)
    monkeypatch.setattr(base_csv, "_SCAN_BYTES", 4096)  # many blocks: lines cut across their ends
    decisive = 0.01 * (1000 - base_csv.ROWS_PAST_END - 1)  # the time of data row MAX_ROWS - ROWS_PAST_END
    for rows in (999, 1000, 1001, 1002, 1200):
        path = tmp_path / f"{rows}.csv"
        t = 0.01 * np.arange(rows)
        body = "".join(f"{x:.2f},0,0,0,0,0,0{newline}" for x in t)
        path.write_bytes(f"t,x,y,z,alpha,beta,gamma{newline}{body}".encode())
        for t_end in (decisive - 0.015, decisive - 0.005, decisive, decisive + 0.005, decisive + 0.015, 100.0):
            fast = base_csv._needs_too_many_rows(path, 0, t_end) is not None
            with monkeypatch.context() as m:
                m.setattr(base_csv, "_needs_too_many_rows", lambda *_: None)
                try:
                    read_base_csv(path, t_end)
                    reading = False
                except ValueError as exc:
                    assert "needs more than 1000 rows" in str(exc)
                    reading = True
            assert fast == reading, (rows, t_end)
    blank = tmp_path / "blank.csv"
    blank.write_bytes((tmp_path / "1200.csv").read_bytes().replace(b"0.50,", newline.encode() + b"0.50,", 1))
    assert base_csv._needs_too_many_rows(blank, 0, 100.0) is None
    with pytest.raises(ValueError, match="needs more than 1000 rows"):
        read_base_csv(blank, 100.0)


def test_a_csv_far_too_long_is_refused_without_parsing_a_row(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "long.csv"
    _write_csv(path, 30_000)
    monkeypatch.setattr(base_csv, "MAX_ROWS", 10_000)

    def no_parsing(*_: object) -> None:
        raise AssertionError("a row was parsed")

    monkeypatch.setattr(base_csv, "_parse", no_parsing)
    with pytest.raises(ValueError, match=r"needs more than 10000 rows of it \(data row 9950 is at t = 99.49 s\)"):
        read_base_csv(path, 200.0)


def test_a_csv_line_without_end_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "one.csv"
    path.write_text("t,x,y,z,alpha,beta,gamma\n" + "0," * 10_000)
    with pytest.raises(ValueError, match="longer than"):
        read_base_csv(path, 1.0)


@pytest.mark.slow
def test_a_ten_million_row_csv_runs_within_1_gb(tmp_path: Path) -> None:
    """The run reads what it needs of a 10^7-row file; the peak RSS of the whole command stays under 1 GB."""
    csv = tmp_path / "ten_million.csv"
    _write_csv(csv, 10_000_000)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(FAST.replace("{type: still}", "{type: csv, path: ten_million.csv}") + "duration: 5.0\n")
    proc = subprocess.run(
        [
            "/usr/bin/time",
            "-v",
            sys.executable,
            str(REPO / "cosim" / "run.py"),
            str(scenario),
            "--out",
            str(tmp_path / "o"),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    rss_kb = int(next(line for line in proc.stderr.splitlines() if "Maximum resident set size" in line).split()[-1])
    print(f"10^7-row CSV, a 5 s run: exit {proc.returncode}, peak {rss_kb / 1000:.0f} MB")
    assert rss_kb < 1_000_000


# ---- sweeps --------------------------------------------------------------------------------------------------------
def _sweep(tmp: Path, axes: list, **extra) -> Path:
    (tmp / "base.yaml").write_text("duration: 0.1\n" + FAST)
    path = tmp / "sweep.yaml"
    path.write_text(yaml.safe_dump({"base": "base.yaml", "axes": axes, **extra}, sort_keys=False))
    return path


MASS = ["plant", "parameters", "payload", "mass"]
BAD_SWEEPS = {
    "10^7 grid cases": (
        [{"grid": [{"path": MASS, "values": list(range(10_000))}, {"path": ["duration"], "values": [0.1] * 1000}]}],
        "10000 x 1000",
    ),
    "10^7 random cases": (
        [{"random": {"seed": 1, "count": 10_000_000, "variables": [{"path": MASS, "distribution": "uniform", "low": 5, "high": 7}]}}],
        "less than or equal to 1000000",
    ),
    "an infinite bound": (
        [{"random": {"seed": 1, "count": 3, "variables": [{"path": MASS, "distribution": "uniform", "low": 5, "high": float("inf")}]}}],
        "finite number",
    ),
    "duplicate case names": ([{"cases": [{"name": "a"}, {"name": "a", "set": [{"path": MASS, "value": 7.0}]}]}], "given twice"),
    "a case name with a path": ([{"cases": [{"name": "../x"}]}], "path separator"),
    "2 and 2.0": ([{"grid": [{"path": ["plant", "parameters", "legs", "damping"], "values": [2, 2.0]}]}], "are the same scenario"),
}


@pytest.mark.parametrize("case", list(BAD_SWEEPS))
def test_bad_sweeps_exit_2_before_out_is_touched(tmp_path: Path, case: str, capsys: pytest.CaptureFixture[str]) -> None:
    axes, message = BAD_SWEEPS[case]
    path = _sweep(tmp_path, axes)
    a = time.monotonic()
    with pytest.raises(SweepError, match=message.replace("^", r"\^")):
        load_sweep(path)
    assert sweep_cli.main([str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert time.monotonic() - a < 20
    assert "Traceback" not in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["base.yaml", "sweep.yaml"], "no --out, no lock"


def test_a_sweep_name_with_a_path_is_refused(tmp_path: Path) -> None:
    path = _sweep(tmp_path, [{"grid": [{"path": MASS, "values": [6.0]}]}], name="../escape")
    with pytest.raises(SweepError, match="path separator"):
        load_sweep(path)


def test_an_invalid_base_and_an_unreachable_scheduler_leave_out_untouched(tmp_path: Path) -> None:
    path = _sweep(tmp_path, [{"grid": [{"path": MASS, "values": [6.0]}]}])
    (tmp_path / "base.yaml").write_text("duration: 0.1\nplant: {type: rigd}\n")
    assert sweep_cli.main([str(path), "--out", str(tmp_path / "a"), "--no-progress"]) == 2
    _sweep(tmp_path, [{"grid": [{"path": MASS, "values": [6.0]}]}])
    assert sweep_cli.main([str(path), "--out", str(tmp_path / "b"), "--scheduler", "tcp://127.0.0.1:9", "--no-progress"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["base.yaml", "sweep.yaml"], "neither --out nor its lock"


def test_a_sweep_whose_cases_would_not_fit_in_memory_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from cosim.campaign import case_checks

    monkeypatch.setattr(case_checks, "CASE_MEMORY", 2**50)  # as if each case held a petabyte
    path = _sweep(tmp_path, [{"grid": [{"path": MASS, "values": [6.0, 6.5]}]}])
    with pytest.raises(SweepError, match="2 cases; resolving them needs"):
        load_sweep(path)


# ---- peak memory of the refusals, through the commands (slow: each one a fresh interpreter) ----------------------
def _peak_rss(argv: list[str], cwd: Path) -> tuple[subprocess.CompletedProcess, float]:
    """Run ``argv`` under /usr/bin/time -v: its output and its peak resident set size [MB]."""
    proc = subprocess.run(
        ["/usr/bin/time", "-v", sys.executable, *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        check=False,
        timeout=120,
    )
    rss_kb = int(next(line for line in proc.stderr.splitlines() if "Maximum resident set size" in line).split()[-1])
    return proc, rss_kb / 1000


def _fifty_mb(path: Path, head: str, tail: str) -> None:
    with path.open("w") as fh:
        fh.write(head)
        fh.write("description: '" + "x" * (50 * 2**20) + "'\n")
        fh.write(tail)


OVERSIZED = ["bomb in plant.parameters", "bomb in description", "bomb under an unknown key", "50 MB, unknown key"]
OVERSIZED += ["50 MB, a list for a number", "50 MB sweep", "10^7 grid cases", "10^7 random cases", "an infinite bound"]
OVERSIZED += ["a CSV longer than the run may read"]


@pytest.mark.slow
@pytest.mark.parametrize("case", OVERSIZED)
def test_refusing_an_oversized_input_peaks_under_500_mb(tmp_path: Path, case: str) -> None:
    run, sweep = str(REPO / "cosim" / "run.py"), str(REPO / "cosim" / "sweep.py")
    path = tmp_path / "input.yaml"
    if case.startswith("bomb"):
        path.write_text(_bomb({"bomb in plant.parameters": "plant.parameters", "bomb in description": "description"}.get(case, "")))
        argv, message = [run, str(path)], "YAML nodes with its aliases expanded"
    elif case == "50 MB, unknown key":
        _fifty_mb(path, FAST, "unknown_key: 1\n")
        argv, message = [run, str(path)], "at most 1 MiB"
    elif case == "50 MB, a list for a number":
        _fifty_mb(path, FAST, "duration: [" + "1.0, " * 1000 + "1.0]\n")
        argv, message = [run, str(path)], "at most 1 MiB"
    elif case == "50 MB sweep":
        (tmp_path / "base.yaml").write_text("duration: 0.1\n" + FAST)
        _fifty_mb(path, "base: base.yaml\n", "axes: []\n")
        argv, message = [sweep, str(path)], "at most 1 MiB"
    elif case == "a CSV longer than the run may read":
        _write_csv(tmp_path / "long.csv", base_csv.MAX_ROWS + 10_000)
        path.write_text(FAST.replace("{type: still}", "{type: csv, path: long.csv}") + f"duration: {0.01 * base_csv.MAX_ROWS}\n")
        argv, message = [run, str(path)], f"needs more than {base_csv.MAX_ROWS} rows"
    else:
        axes, message = BAD_SWEEPS[case]
        path = _sweep(tmp_path, axes)
        argv = [sweep, str(path)]
    a = time.monotonic()
    proc, peak_mb = _peak_rss([*argv, "--out", str(tmp_path / "out"), "--no-progress"], tmp_path)
    elapsed = time.monotonic() - a
    print(f"{case}: exit {proc.returncode}, peak {peak_mb:.0f} MB, {elapsed:.1f} s")
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert re.search(message.replace("^", r"\^"), proc.stderr), proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert peak_mb < 500
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.lock").exists()


def test_a_chain_of_extends_longer_than_the_limit_is_refused(tmp_path: Path) -> None:
    from cosim.scenario.extends import MAX_EXTENDS
    from cosim.scenario.loading import load_scenario

    (tmp_path / "s0.yaml").write_text("duration: 1.0\n" + FAST)
    for i in range(1, MAX_EXTENDS + 1):
        (tmp_path / f"s{i}.yaml").write_text(f"extends: s{i - 1}.yaml\nduration: {1.0 + i}\n")
    assert load_scenario(tmp_path / f"s{MAX_EXTENDS - 1}.yaml").duration == MAX_EXTENDS, "a chain of MAX_EXTENDS files is read"
    with pytest.raises(ScenarioError, match=f"more than {MAX_EXTENDS} extends"):
        load_scenario(tmp_path / f"s{MAX_EXTENDS}.yaml")
