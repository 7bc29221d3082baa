"""Run folders that never lose or mix results: a lock, a staging folder, atomic files, a swap as the last step.

A run into ``<out>`` (``<out>`` with its symbolic links followed: a link stays a link to the run folder):

1. takes the lock (:class:`FolderLock`) before anything else, validation included: ``fcntl.flock`` on ``<out>.lock``
   (the holder's pid written into it; the kernel releases it when the process dies, SIGKILL included; the file is
   removed on release). A second run into the same folder is refused at once (:class:`RunFolderBusyError` names the
   process);
2. checks what ``<out>`` holds (``cosim.execution.ownership``): files no earlier run wrote, an input of the run
   inside it, or ``<out>`` inside another run's folder are refused (``--force`` keeps such files: they are moved into
   the new folder at the swap);
3. under the lock, tidies up after earlier runs (:func:`recover`): an interrupted swap (a
   ``<out>.staging-<pid>`` with ``COMPLETE`` and no ``<out>``) is finished first; then incomplete
   staging folders are deleted and of ``<out>.old-*`` only what their runs wrote; a staging folder holding
   ``crash.log`` (an internal error) is kept;
4. writes every file into ``<out>.staging-<pid>`` (each through ``cosim.report.atomic_file.atomic_path``: a temporary
   name in the same folder, fsync, ``os.replace``);
5. commits (:meth:`StagedRun.commit`): writes the manifest ``COMPLETE`` (every file the run wrote), moves what the
   previous ``<out>`` held that its run did not write into the staging folder, renames ``<out>`` to
   ``<out>.old-<pid>``, the staging folder to ``<out>``, then deletes the old folder's own files. Until the second
   rename the previous results are ``<out>`` (or, after a crash between the renames, restored by the next run's step 3).

:func:`check_output_location` checks before a run that ``<out>`` can be written and that the
disk has room. :class:`StopSignals` (``cosim.execution.stop``) turns SIGINT, SIGTERM and SIGHUP into a stop request that
the master's loop polls at every step.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import tempfile
from pathlib import Path

from cosim.execution.ownership import MANIFEST, carry_over, remove_owned, write_manifest
from cosim.execution.stop import StopSignals
from cosim.report.atomic_file import write_text_atomic
from cosim.scenario.schema import ScenarioError

__all__ = [
    "COMPLETE",
    "CRASH_LOG",
    "FREE_SPACE_MARGIN",
    "FolderLock",
    "OutputLocationError",
    "RunFolderBusyError",
    "StagedRun",
    "StopSignals",
    "check_output_location",
    "recover",
]

COMPLETE = MANIFEST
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
    """The folders ``<target>.<kind>-*`` beside ``target``, oldest first (the names tested before any is stat-ed: a
    parent of thousands of entries costs a run next to nothing)."""
    prefix = f"{target.name}.{kind}-"
    try:
        with os.scandir(target.parent) as entries:
            found = [Path(e.path) for e in entries if e.name.startswith(prefix) and e.is_dir()]
    except (FileNotFoundError, NotADirectoryError):
        return []
    return sorted(found, key=lambda p: p.stat().st_mtime)


def _discard(p: Path, target: Path) -> str:
    """Remove an earlier run's leftover ``p``: what its run did not write goes (back) into ``target``, the rest is deleted."""
    if target.is_dir():
        carry_over(p, target)
    left = remove_owned(p)
    return f"removed {p.name}" if not left else f"kept {p.name}: it holds {left[0]}, which no run of ours wrote"


def recover(target: Path) -> list[str]:
    """Finish an interrupted swap, then delete what earlier runs left (call under the lock). Returns what was done.

    Only what the earlier runs wrote is deleted (:func:`cosim.execution.ownership.remove_owned`); a staging folder
    holding ``crash.log`` (an internal error's traceback) is kept for the bug report.
    """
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
            continue
        if (p / COMPLETE).exists():
            done.append(_discard(p, target))  # a swap stopped while it carried files over: they go back
        else:
            shutil.rmtree(p, ignore_errors=True)  # a staging folder before its manifest holds only what its run wrote
            done.append(f"removed {p.name}")
    for p in _siblings(target, "old"):
        done.append(_discard(p, target))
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


class FolderLock:
    """``fcntl.flock`` on ``<target>.lock``, the holder's pid in it; the file is removed again on release.

    Taken first, before the inputs are validated: of two runs started together into one folder, one holds it and
    the other is refused at once (:class:`RunFolderBusyError`). Folders created on the way to ``<target>`` are removed
    again on release when they are still empty (a refused run leaves no trace).
    """

    def __init__(self, target: Path) -> None:
        self.target = Path(target).absolute()
        self.path = self.target.with_name(self.target.name + ".lock")
        self._fd: int | None = None
        self._created: list[Path] = []

    def __enter__(self) -> FolderLock:
        missing = [p for p in [self.target.parent, *self.target.parent.parents] if not p.exists()]
        try:
            self.target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputLocationError(f"--out {self.target}: cannot write in {self.target.parent}: {exc.strerror or exc}") from None
        self._created = missing
        try:
            self._fd = self._acquire()
        except BaseException:
            self._remove_created()
            raise
        return self

    def _acquire(self) -> int:
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputLocationError(
                    f"--out {self.target}: cannot write in {self.path.parent}: {exc.strerror or exc} (the lock {self.path.name})"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise RunFolderBusyError(
                    f"--out {self.target}: being written by {_lock_holder(self.path)} (lock {self.path}); "
                    "wait for it or choose another --out"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except OSError:
                same = False
            if same:  # else the holder removed the file between our open and our flock: lock the new one
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                return fd
            os.close(fd)

    def __exit__(self, *exc: object) -> None:
        self.release()

    def release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.path)  # while still held: a process that opened it meanwhile sees another inode and retries
            os.close(self._fd)
            self._fd = None
        self._remove_created()

    def _remove_created(self) -> None:
        for p in self._created:  # deepest first
            with contextlib.suppress(OSError):
                p.rmdir()
        self._created = []


class StagedRun:
    """The staging folder ``<target>.staging-<pid>`` under a :class:`FolderLock` (its own unless given); :meth:`commit` swaps it in."""

    def __init__(self, target: Path, lock: FolderLock | None = None) -> None:
        self.target = Path(target).absolute()
        self.lock = lock
        self._own_lock = lock is None
        self.staging = _sibling(self.target, "staging", os.getpid())
        self.recovered: list[str] = []
        self.kept: list[str] = []
        self.committed = False

    def __enter__(self) -> StagedRun:
        if self.lock is None:
            self.lock = FolderLock(self.target).__enter__()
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
        if self._own_lock and self.lock is not None:
            self.lock.release()

    def crash_log(self, text: str) -> Path:
        """Write the traceback of an internal error into the staging folder (kept: :func:`recover` leaves it)."""
        return write_text_atomic(self.staging / CRASH_LOG, text)

    def commit(self) -> None:
        """The manifest ``COMPLETE``; what the previous folder's run did not write moved across; target -> ``<target>.old-<pid>``,
        staging -> target; then only the old folder's own files deleted."""
        write_manifest(self.staging, os.getpid())
        _fsync_dir(self.staging)
        old = _sibling(self.target, "old", os.getpid())
        with StopSignals.deferred():
            self.kept = carry_over(self.target, self.staging)
            if self.target.exists():
                os.rename(self.target, old)
            os.rename(self.staging, self.target)
            _fsync_dir(self.target.parent)
            self.committed = True
        if old.exists():
            _discard(old, self.target)
