"""Stop signals to a sweep (cosim/sweep.py): to its process or its whole process group (what Ctrl-C in a terminal
sends, to the LocalCluster's workers too), at start-up, while loading, while the cluster starts, while cases run;
never a traceback, exit 1, the finished rows kept and results.csv written; a second signal while stopping is only a
note and the count it prints is the rows there are; the user's files beside and above --out stay."""

from __future__ import annotations

import csv
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from stop_handlers import wait_for_stop_handlers

REPO = Path(__file__).resolve().parents[1]
SWEEP = [sys.executable, str(REPO / "cosim" / "sweep.py")]
BASE = {
    "duration": 3.0,
    "plant": {"type": "rigid"},
    "controller": {"configuration": "paper"},  # the configuration designed for the rigid plant
    "base_motion": {"type": "paper", "start": 0.0, "ramp_time": 0.5},
    "metrics": {"settling_time": 0.5},
    "outputs": {"plots": False, "animation": False},
}
MASSES = [5.0 + 0.1 * i for i in range(24)]


def _files(tmp: Path) -> tuple[Path, dict[Path, str]]:
    (tmp / "in").mkdir()
    (tmp / "in" / "base.yaml").write_text(yaml.safe_dump(BASE, sort_keys=False))
    path = tmp / "in" / "sweep.yaml"
    axes = [{"grid": [{"path": ["plant", "parameters", "payload", "mass"], "values": MASSES}]}]
    path.write_text(yaml.safe_dump({"base": "base.yaml", "axes": axes}, sort_keys=False))
    planted = {}
    for f in (tmp, tmp / "in", tmp / "runs"):
        f.mkdir(exist_ok=True)
        (f / "notes.txt").write_text(f"a user's notes in {f.name}\n")
        planted[f / "notes.txt"] = (f / "notes.txt").read_text()
    return path, planted


def _start_sweep(path: Path, out: Path) -> subprocess.Popen:
    """The sweep on one worker in its own session (so a signal can go to its whole process group), output piped."""
    return subprocess.Popen(
        [*SWEEP, str(path), "--out", str(out), "--workers", "1", "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        start_new_session=True,
    )


def _signal_sweep(path: Path, out: Path, sig: signal.Signals, delays: list[float], group: bool) -> subprocess.CompletedProcess:
    """Start the sweep in its own session, send ``sig`` after each of ``delays`` (seconds from its stop handlers being in
    place: the script's first statement) to its process or its process group; its output."""
    proc = _start_sweep(path, out)
    wait_for_stop_handlers(proc)
    start = time.monotonic()
    for d in delays:
        time.sleep(max(0.0, start + d - time.monotonic()))
        if proc.poll() is not None:
            break
        if group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=180)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _rows(out: Path) -> int:
    """Finished rows on disk (a row being written is a hidden temporary file beside them, not counted)."""
    return sum(not p.name.startswith(".") for p in (out / "cases").glob("*.json")) if (out / "cases").is_dir() else 0


def _check(done: subprocess.CompletedProcess, out: Path, planted: dict[Path, str]) -> int:
    """Exit 0 (finished before the signal) or 1, never a traceback; rows on disk mean results.csv lists them all and the
    message counts them; the user's files as they were. The number of rows."""
    assert done.returncode in (0, 1), (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr, done.stderr[-3000:]
    for p, text in planted.items():
        assert p.read_text() == text, f"{p} changed or lost"
    assert not out.with_name(out.name + ".lock").exists(), "the lock is removed again"
    rows = _rows(out)
    if rows:
        with (out / "results.csv").open() as fh:
            assert len(list(csv.DictReader(fh))) == rows, "results.csv holds every finished row"
        assert "before any case ran" not in done.stderr, done.stderr[-2000:]
    if done.returncode == 1 and "cases have rows" in done.stderr:
        assert f"{rows} of {len(MASSES)} cases have rows" in done.stderr, done.stderr[-2000:]
    return rows


@pytest.mark.slow
@pytest.mark.parametrize("group", [False, True], ids=["process", "group"])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_at_any_instant_of_a_sweep_gives_no_traceback(tmp_path: Path, sig: signal.Signals, group: bool) -> None:
    path, planted = _files(tmp_path)
    seen_rows = False
    for i, delay in enumerate([0.0, 0.3, 0.7, 2.7, 5.7, 9.7, 13.7]):
        out = tmp_path / "runs" / f"out{i}"
        done = _signal_sweep(path, out, sig, [delay], group)
        seen_rows |= _check(done, out, planted) > 0
    assert seen_rows, "some signals came while cases ran (raise the later delays on a slower machine)"


@pytest.mark.slow
def test_a_second_sigterm_while_stopping_keeps_the_rows_and_writes_results_csv(tmp_path: Path) -> None:
    path, planted = _files(tmp_path)
    out = tmp_path / "runs" / "out"
    # wait for some rows, then two SIGTERMs to the group 0.2 s apart
    proc = _start_sweep(path, out)
    deadline = time.monotonic() + 120
    while _rows(out) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None and _rows(out) >= 3, "the sweep should still be running with 3 rows"
    os.killpg(proc.pid, signal.SIGTERM)
    time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=180)
    done = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)
    assert done.returncode == 1
    kept = _check(done, out, planted)
    assert kept >= 3
    # the next run resumes: the finished rows are reused
    again = subprocess.run(
        [*SWEEP, str(path), "--out", str(out), "--workers", "1", "--no-progress"],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        check=False,
        timeout=600,
    )
    assert again.returncode == 0, again.stderr[-2000:]
    reused = re.search(r"ran (\d+), reused (\d+)", again.stdout)
    assert reused is not None and int(reused.group(2)) == kept and int(reused.group(1)) == len(MASSES) - kept, again.stdout
    with (out / "results.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == len(MASSES)
