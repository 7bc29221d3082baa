"""Run folders that never lose or mix results: a lock, a staging folder, atomic files, a swap as the last step.

A run into ``<out>`` (:class:`StagedRun`):

1. takes the lock: ``fcntl.flock`` on ``<out>.lock`` (the holder's pid written into it; the kernel
   releases it when the process dies, SIGKILL included). A second run into the same folder is
   refused at once (:class:`RunFolderBusyError` names the process);
2. under the lock, tidies up after earlier runs (:func:`recover`): an interrupted swap (a
   ``<out>.staging-<pid>`` with ``COMPLETE`` and no ``<out>``) is finished first; then incomplete
   staging folders and ``<out>.old-*`` are deleted; a staging folder holding ``crash.log`` (an internal
   error) is kept;
3. writes every file into ``<out>.staging-<pid>`` (each through ``cosim.report.atomic_file.atomic_path``: a temporary
   name in the same folder, fsync, ``os.replace``);
4. commits (:meth:`StagedRun.commit`): writes ``COMPLETE``, renames ``<out>`` to ``<out>.old-<pid>``, the
   staging folder to ``<out>``, deletes the old folder. Until the second rename the previous results
   are ``<out>`` (or, after a crash between the renames, restored by the next run's step 2).

:func:`check_output_location` checks before a run that ``<out>`` can be written and that the
disk has room. :class:`StopSignals` turns SIGINT, SIGTERM and SIGHUP into a stop request that
the master's loop polls at every step.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import signal
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

from cosim.report.atomic_file import write_text_atomic
from cosim.scenario.schema import ScenarioError

__all__ = [
    "COMPLETE",
    "CRASH_LOG",
    "FREE_SPACE_MARGIN",
    "OutputLocationError",
    "RunFolderBusyError",
    "StagedRun",
    "StopSignals",
    "check_output_location",
    "recover",
]

COMPLETE = "COMPLETE"
CRASH_LOG = "crash.log"
FREE_SPACE_MARGIN = 64 * 2**20  # [B] kept free beyond a run's estimated output


class RunFolderBusyError(ScenarioError):
    """Another process is writing the same run folder."""


class OutputLocationError(ScenarioError):
    """``--out`` cannot be written (a file, read-only, no room)."""


# ---- atomic files ------------------------------------------------------------------------------
def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


# ---- checking --out --------------------------------------------------------------------------------
def _existing_ancestor(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_location(out: Path, needed_bytes: int) -> None:
    """Raise :class:`OutputLocationError` when ``out`` is a file, its folder cannot be written, or the disk lacks room."""
    out = Path(out).absolute()
    if out.exists() and not out.is_dir():
        raise OutputLocationError(f"--out {out}: is a file, not a folder")
    base = _existing_ancestor(out.parent)
    if not base.is_dir():
        raise OutputLocationError(f"--out {out}: {base} is a file, not a folder")
    try:  # a real probe: os.access says yes to root on a read-only mount and ignores ACLs
        fd, probe = tempfile.mkstemp(prefix=".stewart-probe-", dir=base)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputLocationError(f"--out {out}: cannot write in {base}: {exc.strerror or exc}") from None
    free = shutil.disk_usage(base).free
    if free < needed_bytes + FREE_SPACE_MARGIN:
        raise OutputLocationError(
            f"--out {out}: {free / 2**20:.0f} MiB free on the disk of {base}; the run needs about "
            f"{(needed_bytes + FREE_SPACE_MARGIN) / 2**20:.0f} MiB (its outputs plus a {FREE_SPACE_MARGIN // 2**20} MiB margin)"
        )


# ---- the lock, recovery, staging, the swap ---------------------------------------------------------------
def _sibling(target: Path, kind: str, pid: int | str) -> Path:
    return target.with_name(f"{target.name}.{kind}-{pid}")


def _siblings(target: Path, kind: str) -> list[Path]:
    if not target.parent.is_dir():
        return []
    prefix = f"{target.name}.{kind}-"
    return sorted((p for p in target.parent.iterdir() if p.name.startswith(prefix) and p.is_dir()), key=lambda p: p.stat().st_mtime)


def recover(target: Path) -> list[str]:
    """Finish an interrupted swap, then delete what earlier runs left (call under the lock). Returns what was done."""
    done: list[str] = []
    staging = _siblings(target, "staging")
    if not target.exists():
        complete = [p for p in staging if (p / COMPLETE).exists()]
        old = _siblings(target, "old")
        if complete:
            os.rename(complete[-1], target)
            done.append(f"finished an interrupted swap: {complete[-1].name} -> {target.name}")
        elif old:
            os.rename(old[-1], target)
            done.append(f"restored the previous results: {old[-1].name} -> {target.name}")
    for p in _siblings(target, "staging"):
        if (p / CRASH_LOG).exists():
            continue  # an internal error's traceback and partial files: kept for the bug report
        shutil.rmtree(p, ignore_errors=True)
        done.append(f"removed {p.name}")
    for p in _siblings(target, "old"):
        shutil.rmtree(p, ignore_errors=True)
        done.append(f"removed {p.name}")
    return done


def _lock_holder(path: Path) -> str:
    try:
        pid = path.read_text().strip()
    except OSError:
        return "another process"
    cmd = ""
    with contextlib.suppress(OSError, ValueError):
        cmd = Path(f"/proc/{int(pid)}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    return f"process {pid}" + (f" ({cmd})" if cmd else "")


class StagedRun:
    """The lock on ``<target>.lock`` and the staging folder ``<target>.staging-<pid>``; :meth:`commit` swaps it in."""

    def __init__(self, target: Path) -> None:
        self.target = Path(target).absolute()
        self.lock_path = self.target.with_name(self.target.name + ".lock")
        self.staging = _sibling(self.target, "staging", os.getpid())
        self.recovered: list[str] = []
        self._fd: int | None = None
        self.committed = False

    def __enter__(self) -> StagedRun:
        self.target.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise RunFolderBusyError(
                f"--out {self.target}: being written by {_lock_holder(self.lock_path)} (lock {self.lock_path}); "
                "wait for it or choose another --out"
            ) from None
        self._fd = fd
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        try:
            self.recovered = recover(self.target)
            n = 1
            while self.staging.exists():  # this process's own kept crash folder (an in-process retry)
                self.staging = _sibling(self.target, "staging", f"{os.getpid()}-{n}")
                n += 1
            self.staging.mkdir()
        except BaseException:
            self.release()
            raise
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if not self.committed and not (self.staging / CRASH_LOG).exists():
            shutil.rmtree(self.staging, ignore_errors=True)
        self.release()

    def release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, 0)
            os.close(self._fd)  # closing the last descriptor releases the flock
            self._fd = None

    def crash_log(self, text: str) -> Path:
        """Write the traceback of an internal error into the staging folder (kept: :func:`recover` leaves it)."""
        return write_text_atomic(self.staging / CRASH_LOG, text)

    def commit(self) -> None:
        """``COMPLETE``, then target -> ``<target>.old-<pid>``, staging -> target, delete the old folder."""
        write_text_atomic(self.staging / COMPLETE, f"{os.getpid()}\n")
        _fsync_dir(self.staging)
        old = _sibling(self.target, "old", os.getpid())
        with StopSignals.deferred():
            if self.target.exists():
                os.rename(self.target, old)
            os.rename(self.staging, self.target)
            _fsync_dir(self.target.parent)
            self.committed = True
        shutil.rmtree(old, ignore_errors=True)


# ---- signals ------------------------------------------------------------------------------------
class StopSignals:
    """SIGINT, SIGTERM and SIGHUP request a stop (polled by the master at every step) instead of killing the process.

    Used as a context manager around a whole run (a ``compare`` run stops as a whole: the request
    stays set). A second signal does not interrupt the writing of the outputs (only a note on
    stderr); ``kill -9`` is safe too, the previous results stay in place.
    """

    SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)
    _active: StopSignals | None = None

    def __init__(self) -> None:
        self.reason: str | None = None
        self._previous: dict[int, object] = {}
        self._outer: StopSignals | None = None

    def __call__(self) -> str | None:
        """The stop request (None: keep going); what the master polls."""
        return self.reason

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        if self.reason is None:
            self.reason = f"stopped by {name}"
            print(f"\n{name}: stopping at the next step and writing the outputs", file=sys.stderr, flush=True)
        else:
            print(f"\n{name}: already stopping, writing the outputs (the previous results stay until the last step)", file=sys.stderr)

    def __enter__(self) -> StopSignals:
        import threading

        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handler)
        self._outer = StopSignals._active
        if self._outer is not None and self.reason is None:
            self.reason = self._outer.reason  # a signal before this run started (while validating)
        StopSignals._active = self
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)  # type: ignore[arg-type]
        self._previous.clear()
        if self._outer is not None and self._outer.reason is None:
            self._outer.reason = self.reason
        StopSignals._active = self._outer

    @staticmethod
    @contextlib.contextmanager
    def deferred() -> Iterator[None]:
        """Block the stop signals for a few system calls (the swap), so that no handler runs in between."""
        mask = set(StopSignals.SIGNALS)
        try:
            old = signal.pthread_sigmask(signal.SIG_BLOCK, mask)
        except (OSError, ValueError):
            old = None
        try:
            yield
        finally:
            if old is not None:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
