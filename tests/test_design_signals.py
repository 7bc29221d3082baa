"""stewart-design stopped by a signal: during its start-up or in the middle of the design (a platform whose design is not
cached yet), SIGTERM and Ctrl-C's SIGINT give exit 1, one line and no traceback, and leave the previous output in DIR
byte for byte, with nothing beside it (no staging folder, no lock)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
import yaml
from stop_handlers import wait_for_stop_handlers
from test_design_platform import PAPER

from fmu.design.platform_cli import main

ROOT = Path(__file__).resolve().parents[1]


def _tree(folder: Path) -> dict[str, bytes | None]:
    return {p.relative_to(folder).as_posix(): None if p.is_dir() else p.read_bytes() for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def previous(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("design") / "previous"
    assert main([str(PAPER), "--out", str(out), "--grid", "2", "--quiet"]) == 0
    return out


@pytest.mark.parametrize("moment", ["start-up", "design"])
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_leaves_the_previous_output_and_exits_1(previous: Path, tmp_path: Path, moment: str, signum: int) -> None:
    data = yaml.safe_load(PAPER.read_text())
    data["design"]["payload_max"] = 6.5 + 1e-9 * (uuid.uuid4().int % 1000 + 1)  # a design not in the cache: it runs
    platform = tmp_path / "platform.yaml"
    platform.write_text(yaml.safe_dump(data))
    work = tmp_path / "work"
    work.mkdir()
    out = work / "out"
    subprocess.run(["cp", "-a", str(previous), str(out)], check=True)
    before = _tree(out)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "fmu.design", str(platform), "--out", str(out), "--grid", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    try:
        wait_for_stop_handlers(proc)
        if moment == "design":
            assert proc.stdout is not None
            for line in proc.stdout:  # the design has started: Theorem 1's LMIs are being solved
                if "Theorem 1 over" in line:
                    break
            else:
                pytest.fail("the design's progress line never came")
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    name = signal.Signals(signum).name
    assert proc.returncode == 1, err
    assert "Traceback" not in err and f"stopped by {name}: nothing written" in err, err
    assert _tree(out) == before
    assert sorted(p.name for p in work.iterdir()) == ["out"], "a staging folder or the lock left beside DIR"


def test_raise_on_stop_raises_once_then_only_remembers_and_hold_lets_the_swap_finish() -> None:
    """The handler stewart-design uses: the first signal raises Stopped at once, a second one while cleaning up only is
    remembered; after hold() (the swap) a signal is remembered, never raised; the previous handlers come back on exit."""
    from cosim.execution.stop import RaiseOnStop, Stopped

    before = signal.getsignal(signal.SIGTERM)
    cleaned = False
    with pytest.raises(Stopped, match="stopped by SIGTERM"), RaiseOnStop() as stop:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            pytest.fail("SIGTERM did not raise")
        finally:
            os.kill(os.getpid(), signal.SIGHUP)  # while cleaning up: remembered, the clean-up goes on
            cleaned = True
    assert cleaned and stop.reason == "stopped by SIGTERM"
    with RaiseOnStop() as stop:
        stop.hold()
        os.kill(os.getpid(), signal.SIGINT)
        swapped = True
    assert swapped and stop.reason == "stopped by SIGINT"
    assert signal.getsignal(signal.SIGTERM) == before
