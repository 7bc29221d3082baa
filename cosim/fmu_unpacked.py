"""A controller FMU unpacked once: its archive checked (``cosim.fmu_check``) and extracted, its model description read,
and, on request, its shared library held loaded, so that several controllers (:class:`cosim.fmu_controller.FMUController`)
run on it one after another.

A sweep's worker runs every case whose FMU has the same SHA-256 on one :class:`UnpackedFMU`
(``cosim.execution.reuse``): each case still instantiates and frees its own instance (``fmi2Instantiate`` /
``fmi2FreeInstance``, with its own parameter values set before initialisation, as FMI 2.0 has it), but the archive is
not extracted, checked and loaded again per case. The FMI 2.0 standard keeps instances independent; an FMU whose
library kept state between instances would break that, and the campaign's reuse test
(``tests/test_campaign_reuse.py``) compares a reused case with a fresh one bit for bit.

Extractions live in ``<tmp>/stewart-fmu-<pid>-*``: removed by :meth:`UnpackedFMU.close`, at exit (atexit) for any left
open, and, after a SIGKILL, by the next run (:func:`remove_stale_extractions`: those of processes that no longer exist).
"""

from __future__ import annotations

import atexit
import ctypes
import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cosim.fmu_check import FmuFileError, file_check, fmu_binary_path, parameter_problems

__all__ = ["UnpackedFMU", "remove_stale_extractions"]

_EXTRACT_PREFIX = "stewart-fmu-"
_EXTRACTED: set[str] = set()
_NOT_RUN = ("sources/", "documentation/")
"""the archive's folders that running a binary FMU never reads, left unextracted (an FMU's C sources are most of its
files, each extracted and removed again)."""


@atexit.register
def _remove_extracted() -> None:
    for d in list(_EXTRACTED):
        shutil.rmtree(d, ignore_errors=True)
    _EXTRACTED.clear()


def remove_stale_extractions() -> None:
    """Remove the extracted FMUs of processes that have died (a SIGKILL leaves them)."""
    root = Path(tempfile.gettempdir())
    for d in root.glob(f"{_EXTRACT_PREFIX}*-*"):
        pid = d.name[len(_EXTRACT_PREFIX) :].split("-", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(d, ignore_errors=True)
        except PermissionError:
            pass


class UnpackedFMU:
    """The FMU at ``path`` checked and extracted (a :class:`cosim.fmu_check.FmuFileError` listing every problem of the
    file); :meth:`check` tests parameter overrides against it, :meth:`keep_loaded` holds its library loaded until
    :meth:`close`, which removes the extraction."""

    def __init__(self, path: str | Path) -> None:
        from fmpy import extract, read_model_description

        self.path = Path(path)
        root, problems = file_check(self.path)
        if root is None or problems:
            raise FmuFileError(problems)
        self._root = root
        self.model_description = read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.model_identifier: str = self.model_description.coSimulation.modelIdentifier  # type: ignore[union-attr,assignment]  # checked above
        unzipdir = tempfile.mkdtemp(prefix=f"{_EXTRACT_PREFIX}{os.getpid()}-")
        self.unzipdir: str = extract(str(self.path), unzipdir, include=lambda name: not name.startswith(_NOT_RUN))
        _EXTRACTED.add(self.unzipdir)
        self._library: Any = None

    def check(self, parameters: Mapping[str, float | bool] | None) -> list[str]:
        """The problems of these parameter overrides on this FMU (``cosim.fmu_check.fmu_check``'s, the file checked once)."""
        return parameter_problems(self._root, parameters)

    def keep_loaded(self) -> None:
        """Load the FMU's library and hold it: fmpy loads it for each instance and unloads it when the instance is freed;
        with this reference the library stays loaded in between (loaded once per process instead of once per instance)."""
        if self._library is None:
            # the path fmpy's loader opens (an absolute path: the same library, not a second copy)
            self._library = ctypes.CDLL(os.path.abspath(os.path.join(self.unzipdir, fmu_binary_path(self.model_identifier))))

    def close(self) -> None:
        """Release the library (if held) and remove the extraction; idempotent."""
        if self._library is not None:
            from fmpy import freeLibrary

            freeLibrary(self._library._handle)
            self._library = None
        shutil.rmtree(self.unzipdir, ignore_errors=True)
        _EXTRACTED.discard(self.unzipdir)
