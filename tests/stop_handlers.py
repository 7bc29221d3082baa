"""When a command's stop-signal handlers are in place: the kernel's record of the signals a process catches.

A test that signals a command "during start-up" must not signal it in the interpreter's own start-up (before the
script's first statement no project code runs: Python's defaults apply, documented). A fixed delay after the launch is
not enough on a loaded machine (the start-up took 0.12-0.14 s at a load of 12-14, and more in a spike), so the test
waits until ``/proc/<pid>/status`` lists SIGTERM and SIGHUP as caught (``install_early`` has run), then counts its
delay from there.
"""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

__all__ = ["wait_for_stop_handlers"]

_CAUGHT = (1 << (signal.SIGTERM - 1)) | (1 << (signal.SIGHUP - 1))


def wait_for_stop_handlers(proc: subprocess.Popen, timeout: float = 30.0) -> float:
    """Block until ``proc`` catches SIGTERM and SIGHUP; the seconds waited (raises if it exits or never does)."""
    start = time.monotonic()
    status = Path(f"/proc/{proc.pid}/status")
    while time.monotonic() - start < timeout:
        if proc.poll() is not None:
            raise AssertionError(f"the command exited ({proc.returncode}) before its stop handlers were in place")
        try:
            caught = next(line for line in status.read_text().splitlines() if line.startswith("SigCgt:"))
        except (OSError, StopIteration):
            caught = "SigCgt: 0"
        if int(caught.split()[1], 16) & _CAUGHT == _CAUGHT:
            return time.monotonic() - start
        time.sleep(0.002)
    raise AssertionError(f"no stop handlers after {timeout} s")
