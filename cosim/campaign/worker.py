"""What runs on a Dask worker for a sweep: the pre-flight check and one case (``cosim.campaign.cli`` submits them).

A case arrives as a :class:`CaseTask` (the complete scenario mapping, its key, the FMU's SHA-256) plus the FMU's bytes
(sent once per FMU, ``cosim.campaign.cluster.fmu_payloads``); :func:`run_case` writes the bytes to a worker-local file named by their hash
(checked), runs the scenario through :func:`cosim.execution.runner.run_in_memory` (or :func:`cosim.execution.runner.run_prepared` into
a run folder when the sweep keeps outputs) on the worker's :func:`worker_reuse` (each FMU unpacked and loaded once per
worker, the plant reset instead of rebuilt for a case with the same plant key: ``cosim.execution.reuse``) and returns a
row: status, stop reason, metrics, wall time, worker. A case never raises: a stopped run, a refused scenario and an
exception are rows saying so (only a dying worker is left to the scheduler, which runs the case again elsewhere).

The hashes here key a case's results (:func:`source_hash`): the project's sources (what the pre-flight compares between
the client and every worker), the plant's (``model/``) and the modules of ``cosim`` that compute a case's figures.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import socket
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from cosim.execution.reuse import RunReuse

__all__ = ["CaseTask", "PreflightError", "flatten", "preflight", "run_case", "source_hash", "worker_reuse"]

ROOT = Path(__file__).resolve().parents[2]
_SUFFIXES = (".py", ".cpp", ".c", ".h", ".json")
EVALUATION_MODULES = (
    "master.py",
    "metrics",
    "recorder.py",
    "execution",
    "scenario",
    "fmu_controller.py",
    "fmu_unpacked.py",
    "campaign/worker.py",
)
"""the modules and packages of cosim/ whose code gives a case's figures: part of a case's key with model/ (the plant)."""


class PreflightError(RuntimeError):
    """A worker that cannot run the sweep's cases as the client would (other sources, no compiled plant)."""


@dataclass(frozen=True)
class CaseTask:
    """One case as sent to a worker."""

    index: int
    key: str
    data: dict[str, Any]
    source: str
    fmu_sha256: str | None
    keep_folder: str | None
    expected_sources: str
    needs_compiled_plant: bool


def _files(parts: tuple[str, ...]) -> list[Path]:
    out: list[Path] = []
    for part in parts:
        p = ROOT / part
        out += [p] if p.is_file() else sorted(f for f in p.rglob("*") if f.suffix in _SUFFIXES and "__pycache__" not in f.parts)
    return out


@cache
def source_hash(which: str = "project") -> str:
    """SHA-256 over the relative names and bytes of the ``project`` (cosim/, model/, fmu/), ``plant`` (model/) or
    ``evaluation`` (:data:`EVALUATION_MODULES`) sources; cached per process."""
    parts = {
        "project": ("cosim", "model", "fmu"),
        "plant": ("model",),
        "evaluation": tuple(f"cosim/{m}" for m in EVALUATION_MODULES),
    }[which]
    digest = hashlib.sha256()
    for f in _files(parts):
        data = f.read_bytes()
        digest.update(f"{f.relative_to(ROOT).as_posix()}\0{len(data)}\0".encode() + data)
    return digest.hexdigest()


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


@cache
def _ready(expected_sources: str, compiled_plant: bool) -> dict[str, Any]:
    """The pre-flight's checks (once per worker process; a raised error is not cached, so each case repeats it)."""
    here = source_hash("project")
    if here != expected_sources:
        raise PreflightError(
            f"worker {_worker_name()} ({socket.gethostname()}) has other project sources than the client "
            f"(source hash {here[:12]} vs {expected_sources[:12]}, from {ROOT}): install the same checkout on every worker"
        )
    library = None
    if compiled_plant:
        from model.compiled_stepper import CompiledStepperError, load_library

        try:
            library = load_library()._name  # compiles once per host into the shared artefact cache (under its file lock)
        except CompiledStepperError as exc:
            raise PreflightError(
                f"worker {_worker_name()} ({socket.gethostname()}): the compiled plant cannot be built or loaded, the multibody plant "
                f"would fall back to its Python loop (an order of magnitude slower): {exc}"
            ) from None
    return {"host": socket.gethostname(), "pid": os.getpid(), "root": str(ROOT), "library": library}


def preflight(expected_sources: str, compiled_plant: bool) -> dict[str, Any]:
    """Check this worker: same project sources as the client, and the compiled plant loads (built here if missing)."""
    return {"worker": _worker_name(), **_ready(expected_sources, compiled_plant)}


def _fmu_file(sha: str, data: bytes) -> Path:
    """The FMU's bytes in a worker-local file named by their SHA-256 (checked: a corrupted transfer is an error)."""
    actual = hashlib.sha256(data).hexdigest()
    if actual != sha:
        raise PreflightError(f"the FMU received has SHA-256 {actual[:12]}, not {sha[:12]}")
    folder = Path(tempfile.gettempdir()) / f"stewart-sweep-fmu-{os.getuid()}"
    folder.mkdir(exist_ok=True)
    path = folder / f"{sha}.fmu"
    if not path.is_file() or path.stat().st_size != len(data):
        tmp = folder / f".{sha}.{os.getpid()}.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, path)
    return path


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """Nested metrics as one level: ``{"leg_force": {"peak_N": 3}} -> {"leg_force.peak_N": 3}``, lists as ``name[i]``."""
    out: dict[str, Any] = {}
    if isinstance(value, dict):
        for k, v in value.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = value.item() if isinstance(value, np.generic) else value
    return out


_THREAD = threading.local()


def worker_reuse() -> RunReuse:
    """This thread's :class:`cosim.execution.reuse.RunReuse`: the FMUs unpacked once, the plant reset between cases that
    share its key (the same bits as a fresh run; ``tests/test_campaign_reuse.py``). One per thread: a worker of a cluster
    given by ``--scheduler`` may run several cases at once, each on its own plant."""
    reuse = getattr(_THREAD, "reuse", None)
    if reuse is None:
        from cosim.execution.reuse import RunReuse

        reuse = _THREAD.reuse = RunReuse()
    return reuse


def _run(task: CaseTask, fmu: bytes | None, reuse: RunReuse | None) -> tuple[dict[str, Any], Any]:
    from cosim.execution.runner import run_in_memory, run_prepared
    from cosim.scenario.resolve import resolve
    from cosim.scenario.schema import Scenario

    spec = resolve(Scenario.model_validate(dict(task.data)), Path(task.source))
    if task.fmu_sha256 is not None and fmu is not None:  # the client's FMU: the one the case names, or the project's build
        local = _fmu_file(task.fmu_sha256, fmu)
        spec = dataclasses.replace(spec, fmu_path=local) if spec.fmu_path is not None else dataclasses.replace(spec, built_fmu=local)
    if task.keep_folder is None:
        return run_in_memory(spec, reuse=reuse)
    from cosim.execution.prepare import prepare

    outcome = run_prepared(prepare(spec, reuse), Path(task.keep_folder), progress=False)
    return outcome.summary, outcome.record


def run_case(task: CaseTask, fmu: bytes | None = None, reuse: bool = True) -> dict[str, Any]:
    """Run one case; its row (``status``: completed, stopped, invalid, error or preflight) and, when it ran, its summary.

    ``reuse`` (the default): on this process's :func:`worker_reuse`; False builds everything afresh (the reference the
    reuse test compares with)."""
    from cosim.scenario.schema import ScenarioError

    started = time.perf_counter()
    row: dict[str, Any] = {"index": task.index, "key": task.key, "worker": _worker_name(), "host": socket.gethostname()}
    summary = None
    try:
        _ready(task.expected_sources, task.needs_compiled_plant)
        summary, _ = _run(task, fmu, worker_reuse() if reuse else None)
        row.update(
            status="completed" if summary["completed"] else "stopped",
            stop_reason=summary["stop_reason"],
            t_end_s=summary["t_end_s"],
            fmu_sha256=summary["fmu_sha256"],
            plant_backend=summary["plant_integration"].get("backend"),
        )
    except PreflightError as exc:
        row.update(status="preflight", stop_reason=str(exc))
    except ScenarioError as exc:
        row.update(status="invalid", stop_reason=str(exc))
    except Exception as exc:
        tb = traceback.format_exc().strip().splitlines()
        row.update(status="error", stop_reason=f"{type(exc).__name__}: {exc}", traceback="\n".join(tb[-12:]))
    row["wall_time_s"] = time.perf_counter() - started
    row["summary"] = summary
    return row
