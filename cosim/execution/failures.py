"""What a failed run leaves: a failed write becomes an ``OutputLocationError`` (nothing swapped in), any other
exception an :class:`InternalError` with its traceback in a crash log; a stop request before the first step a
:class:`StoppedBeforeFirstStepError` (nothing written)."""

from __future__ import annotations

import errno
import os
import traceback
from pathlib import Path
from typing import Any

from cosim.execution.folder import CRASH_LOG, OutputLocationError, StagedRun
from cosim.scenario.schema import ScenarioError

__all__ = ["InternalError", "StoppedBeforeFirstStepError", "crash_report", "guard_staged"]


class InternalError(RuntimeError):
    """A bug (not a bad input): the traceback is in ``crash_log``."""

    def __init__(self, message: str, crash_log: Path) -> None:
        super().__init__(message)
        self.crash_log = crash_log


class StoppedBeforeFirstStepError(Exception):
    """A stop request (a signal) came before the run's first step: nothing was written, the previous results stand."""

    def __init__(self, reason: str, folder: Path) -> None:
        super().__init__(f"{reason} before the first step: nothing written; {folder} is unchanged")
        self.reason = reason
        self.folder = folder


def guard_staged(staged: StagedRun, body: Any) -> Any:
    """``body()`` inside a staged run: a failed write becomes an :class:`OutputLocationError` (nothing swapped in), any
    other exception an :class:`InternalError` with its traceback in the staging folder's crash.log (kept)."""
    try:
        return body()
    except ScenarioError:
        raise
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO):
            raise OutputLocationError(
                f"--out {staged.target}: writing the outputs failed: {exc.strerror} ({exc.filename or 'a file'}); "
                "nothing was swapped in, the previous results (if any) are unchanged"
            ) from None
        raise InternalError(f"{type(exc).__name__}: {exc}", staged.crash_log(traceback.format_exc())) from exc
    except Exception as exc:
        raise InternalError(f"{type(exc).__name__}: {exc}", staged.crash_log(traceback.format_exc())) from exc


def crash_report(exc: BaseException) -> Path:
    """Write the traceback of an error outside a staged run (validation, building) to a temporary file; its path."""
    import tempfile

    fd, name = tempfile.mkstemp(prefix=f"stewart-run-{os.getpid()}-", suffix=f"-{CRASH_LOG}")
    with os.fdopen(fd, "w") as fh:
        fh.write("".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))
    return Path(name)
