"""The Dask side of a sweep before its cases run: the cluster, the folder's lock, the FMUs, the pre-flight.

:func:`start_client` starts a ``LocalCluster`` of single-threaded worker processes (``OMP_NUM_THREADS=1``,
``OPENBLAS_NUM_THREADS=1``; ``allowed-failures`` from the sweep's ``attempts``) or connects to a
scheduler by address (an unreachable one is a :class:`SweepError`). :func:`build_fmus` builds every case's controller
FMU on the client (``fmu.build.ensure_fmu``: the artefact cache) and checks the case's FMU parameters against it (names,
types, sample period), so a refused parameter stops the sweep before any case. :func:`preflight_workers` runs
``client.get_versions(check=True)`` and :func:`cosim.campaign.worker.preflight` as a task pinned to every worker.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cosim.campaign.spec import Sweep, SweepError
from cosim.campaign.worker import preflight, source_hash
from cosim.execution.stop import SIGNALS

__all__ = [
    "WORKER_ENV",
    "build_fmus",
    "fmu_payloads",
    "has_bokeh",
    "preflight_workers",
    "scheduler_allowed_failures",
    "start_client",
]

WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def has_bokeh() -> bool:
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


@contextmanager
def _workers_ignore_stop_signals() -> Iterator[None]:
    """The worker processes started in here ignore SIGINT, SIGTERM and SIGHUP (an ignored signal stays ignored across
    the spawn's exec, and Python then installs no KeyboardInterrupt handler): Ctrl-C in a terminal signals the whole
    process group, and only the client must react (it stops the sweep and closes the cluster, which stops its workers)."""
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def start_client(scheduler: str | None, workers: int | None, attempts: int) -> tuple[Any, Any]:
    """(client, cluster or None): a LocalCluster of ``workers`` single-threaded processes, or a connection to ``scheduler``."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect to a Dask scheduler there: {type(exc).__name__}: {exc}") from None
    n = workers or _cores()
    with dask.config.set(local_cluster_config(attempts)), _workers_ignore_stop_signals():
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port (served only when bokeh is installed)
            env=WORKER_ENV,
        )
    return Client(cluster), cluster


def build_fmus(sweep: Sweep) -> tuple[list[str | None], dict[str, bytes]]:
    """(SHA-256 of each case's FMU or None, the FMUs' bytes by hash): built once per distinct parameter set, checked here."""

    from cosim.execution.prepare import controller_fmu_path
    from cosim.fmu_check import fmu_check, sha256
    from cosim.scenario.schema import ScenarioError

    by_params: dict[str, Path] = {}
    shas: list[str | None] = []
    blobs: dict[str, bytes] = {}
    for case in sweep.cases:
        spec, cfg = case.spec, case.spec.scenario.controller
        if cfg.type != "fmu":
            shas.append(None)
            continue
        params_key = spec.params.model_dump_json()
        try:
            path = spec.fmu_path or by_params.get(params_key) or controller_fmu_path(spec)
        except ScenarioError as exc:
            raise SweepError(f"{sweep.source}: case {case.index}: {exc}") from None
        by_params.setdefault(params_key, path)
        sha = sha256(path)
        if sha not in blobs:
            blobs[sha] = path.read_bytes()
        problems = fmu_check(path, cfg.parameters)
        if problems:
            cols = ", ".join(f"{k} = {v!r}" for k, v in case.columns.items())
            raise SweepError(f"{sweep.source}: case {case.index} ({cols}): controller.parameters: {'; '.join(problems)}")
        shas.append(sha)
    return shas, blobs


def preflight_workers(client: Any, needs_compiled: bool) -> list[dict[str, Any]]:
    """client.get_versions(check=True) and the pre-flight task on every worker (raises SweepError naming the worker)."""
    try:
        client.get_versions(check=True)
    except ValueError as exc:
        raise SweepError(f"the workers' package versions differ from the client's: {exc}") from None
    workers = list(client.scheduler_info(n_workers=-1)["workers"])
    if not workers:
        raise SweepError("the Dask cluster has no workers")
    futures = [
        client.submit(
            preflight, source_hash("project"), needs_compiled, workers=[w], allow_other_workers=False, pure=False, key=f"preflight-{i}"
        )
        for i, w in enumerate(workers)
    ]
    results, errors = [], []
    for w, f in zip(workers, futures, strict=True):
        try:
            results.append(f.result())
        except Exception as exc:
            errors.append(f"{w}: {exc}")
    if errors:
        raise SweepError("pre-flight failed on worker(s):\n  " + "\n  ".join(errors))
    return results


def scheduler_allowed_failures(dask_scheduler: Any) -> int:
    return int(dask_scheduler.allowed_failures)


def local_cluster_config(attempts: int) -> dict[str, Any]:
    """Dask settings of the sweep's LocalCluster: a case whose worker dies runs at most ``attempts`` times in all.

    The scheduler counts a death against every case assigned to that worker, the one running and those waiting there
    behind it: a case that kills its worker can use up the attempts of a case queued beside it (``attempts`` large enough
    keeps that rare; such a case becomes a ``killed`` row, and a resumed sweep runs it again).
    """
    return {"distributed.scheduler.allowed-failures": attempts - 1}


def _fmu_payload(data: bytes) -> bytes:
    return data


def fmu_payloads(client: Any, blobs: dict[str, bytes]) -> dict[str, Any]:
    """A future per FMU holding its bytes, for the cases to depend on.

    A task whose spec holds the bytes rather than ``client.scatter``: scattered data lost with the workers that held it
    cannot be recovered (a case's dependency gone for good once a killer case took every copy down), a task's result is
    recomputed by the scheduler on any live worker.
    """
    return {sha: client.submit(_fmu_payload, data, key=f"fmu-{sha[:16]}", pure=False) for sha, data in blobs.items()}
