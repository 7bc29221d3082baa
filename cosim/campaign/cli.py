"""Run a sweep or Monte Carlo campaign on Dask: ``python cosim/sweep.py SWEEP.yaml [--out DIR] [--scheduler ADDRESS] [--workers N]``.

Also the console script ``stewart-sweep``. The sweep file (``cosim.campaign.spec``) is validated and expanded into cases,
every case resolved, before anything starts. Without ``--scheduler`` a ``dask.distributed.LocalCluster`` is started
(``--workers`` processes, default one per core, one thread each, ``OMP_NUM_THREADS=1``); with it, the client connects to
that cluster (started by dask-jobqueue, dask-kubernetes, ``dask scheduler`` / ``dask worker``, ...; its workers need this
project installed from the same sources and see the same file system for CSV base motions and kept outputs).

Order: the controller FMU of every case is built (``fmu.build.ensure_fmu``, the artefact cache) and checked on the client;
``client.get_versions(check=True)``; a pre-flight task on every worker compares the project's source hash with the
client's and loads the compiled plant (``model.compiled_stepper.load_library``: compiled once per host into the shared
artefact cache, under its file lock; a worker that cannot load it, whose multibody plant would fall back to the Python
loop, fails the pre-flight with the reason); the FMU bytes are sent with their hash (a task holding them, recomputed if
lost with a worker); then each case is one task (``cosim.campaign.worker.run_case``), results written as they finish
(``cosim.campaign.results``).

Reliability: a case that stops early, is refused or raises is a row saying so. A case whose worker dies is run again
by the scheduler on another worker, at most ``attempts`` times in all (the sweep file's; on a cluster given by
``--scheduler`` its own ``distributed.scheduler.allowed-failures`` applies), then it is a ``killed`` row. A sweep run
again into the same ``--out`` reuses the rows whose key (scenario, FMU, plant and evaluation sources) matches
(``--fresh`` reruns all); SIGINT / SIGTERM stop it with the finished rows kept.

Exit status: 0 every case completed; 1 a case did not complete (its row says why) or the sweep was interrupted; 2 the
sweep file, the scheduler or a worker's pre-flight is invalid (nothing run); 3 internal error.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.campaign.cluster import (
    WORKER_ENV,
    build_fmus,
    fmu_payloads,
    has_bokeh,
    preflight_workers,
    scheduler_allowed_failures,
    start_client,
)
from cosim.campaign.results import REUSED_STATUSES, ResultStore, case_key, table_rows, worst_cases, worst_markdown, write_plots, write_table
from cosim.campaign.spec import Sweep, SweepError, load_sweep
from cosim.campaign.worker import CaseTask, run_case, source_hash
from cosim.execution.folder import FolderLock
from cosim.execution.ownership import OwnershipError, real_folder
from cosim.execution.stop import SIGNALS, early_reason
from cosim.report.tables import jsonable
from cosim.scenario.schema import ScenarioError

__all__ = ["WORKER_ENV", "SweepOutcome", "main", "run_sweep", "start_client"]

TABLE_EVERY = 10.0  # [s] results.csv is rewritten at most this often while cases finish (and at the end)


@dataclass
class SweepOutcome:
    """What a sweep produced: every row (by case order), how many ran now / were reused, and the files."""

    folder: Path
    rows: list[dict[str, Any]]
    ran: int
    reused: int
    interrupted: bool
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def all_completed(self) -> bool:
        return not self.interrupted and all(r["status"] == "completed" for r in self.rows)


def _killed_row(task: CaseTask, exc: BaseException, attempts: int) -> dict[str, Any]:
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        reason = f"its worker died on every attempt ({attempts} in all; dask KilledWorker: {exc})"
        status = "killed"
    else:
        reason = f"{type(exc).__name__}: {exc}"
        status = "error"
    return {"index": task.index, "key": task.key, "status": status, "stop_reason": reason, "worker": None, "summary": None}


def run_sweep(
    sweep: Sweep,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    fresh: bool = False,
    case_function: Callable[..., dict[str, Any]] = run_case,
) -> SweepOutcome:
    """Run ``sweep`` into ``out`` (see the module's docstring); ``case_function`` replaces :func:`run_case` (tests wrap it)."""
    out = real_folder(out)  # a symbolic link is followed: its target holds the results
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    shas, blobs = build_fmus(sweep)  # builds and checks the FMUs: a refused controller parameter stops here, nothing written
    # the lock is the sibling <out>.lock (removed again); <out> itself is created only when the first result is written,
    # after the cluster is reached and its workers pass the pre-flight
    with FolderLock(out):
        plant_hash, evaluation_hash = source_hash("plant"), source_hash("evaluation")
        keys = [case_key(c, s, plant_hash, evaluation_hash) for c, s in zip(sweep.cases, shas, strict=True)]
        store = ResultStore(out)
        old = {} if fresh else store.load()
        rows: dict[int, dict[str, Any]] = {}
        for c, k in zip(sweep.cases, keys, strict=True):
            r = old.get(k)
            if r is not None and r.get("status") in REUSED_STATUSES:
                rows[c.index] = {**r, "index": c.index}
        timings["prepare_s"] = time.perf_counter() - t0
        todo = [c for c in sweep.cases if c.index not in rows]
        reused = len(rows)
        interrupted = False
        if todo:
            interrupted = _run_cases(sweep, out, todo, keys, shas, blobs, rows, store, scheduler, workers, progress, case_function, timings)
        t = time.perf_counter()
        ordered = [rows[i] for i in sorted(rows)]
        _write_all(sweep, out, ordered, keys, timings, reused, len(rows) - reused, interrupted, scheduler)
        timings["write_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0
    return SweepOutcome(out, ordered, len(rows) - reused, reused, interrupted, timings)


def _run_cases(
    sweep: Sweep,
    out: Path,
    todo: list[Any],
    keys: list[str],
    shas: list[str | None],
    blobs: dict[str, bytes],
    rows: dict[int, dict[str, Any]],
    store: ResultStore,
    scheduler: str | None,
    workers: int | None,
    progress: bool,
    case_function: Callable[..., dict[str, Any]],
    timings: dict[str, float],
) -> bool:
    """Start or connect to the cluster, pre-flight, run ``todo``; True when interrupted."""
    from distributed import as_completed
    from tqdm import tqdm

    t = time.perf_counter()
    client, cluster = start_client(scheduler, workers, sweep.file.attempts)
    timings["cluster_start_s"] = time.perf_counter() - t
    futures: list[Any] = []
    try:
        if has_bokeh():
            print(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr, flush=True)
        t = time.perf_counter()
        needs = any(c.spec.scenario.plant.type == "multibody" and c.spec.scenario.plant.backend != "python" for c in todo)
        preflight_workers(client, needs)
        timings["preflight_s"] = time.perf_counter() - t
        attempts = client.run_on_scheduler(scheduler_allowed_failures) + 1
        scattered = fmu_payloads(client, blobs)
        keep = out / "runs" if sweep.file.outputs.keep else None
        tasks = {}
        expected = source_hash("project")
        for c in todo:
            sha = shas[c.index]
            task = CaseTask(
                c.index,
                keys[c.index],
                c.data,
                str(c.spec.source),
                sha,
                str(keep / c.data["name"]) if keep else None,
                expected,
                c.spec.scenario.plant.type == "multibody" and c.spec.scenario.plant.backend != "python",
            )
            fmu = scattered.get(sha) if sha else None
            key = f"case-{c.index:04d}-{keys[c.index][:8]}"
            f = client.submit(case_function, task, fmu, key=key, pure=False, priority=-c.index)  # in file order
            tasks[f.key] = task
            futures.append(f)
        t = time.perf_counter()
        failed = sum(r["status"] != "completed" for r in rows.values())
        bar = tqdm(total=len(sweep.cases), initial=len(rows), unit="case", desc=sweep.name, disable=not progress)
        bar.set_postfix_str(f"failed {failed}")
        last_table = time.perf_counter()
        for f in as_completed(futures):
            task = tasks[f.key]
            try:
                row = f.result()
            except Exception as exc:
                row = _killed_row(task, exc, attempts)
            row.setdefault("wall_time_s", None)
            row["columns"] = sweep.cases[task.index].columns
            row = jsonable(row)  # as written (NaN as null, as in summary.json): the same row now and when resumed
            store.write(row)
            rows[task.index] = row
            failed += row["status"] != "completed"
            bar.update(1)
            bar.set_postfix_str(f"failed {failed}")
            if time.perf_counter() - last_table > TABLE_EVERY:
                columns, flat = table_rows(sweep, list(rows.values()), sweep.file.metrics)
                write_table(out, columns, flat)
                last_table = time.perf_counter()
        bar.close()
        timings["cases_s"] = time.perf_counter() - t
        return False
    except KeyboardInterrupt:
        import logging

        logging.getLogger("distributed").setLevel(logging.ERROR)  # the cluster's shutdown notes (cancelled tasks, killed workers)
        print(f"\nsweep interrupted: {len(rows)} of {len(sweep.cases)} cases have rows; run it again to resume", file=sys.stderr)
        return True
    finally:
        for f in futures:
            f.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


def _write_all(
    sweep: Sweep,
    out: Path,
    rows: list[dict[str, Any]],
    keys: list[str],
    timings: dict[str, float],
    reused: int,
    ran: int,
    interrupted: bool,
    scheduler: str | None,
) -> None:
    from cosim.report.tables import library_versions

    out.mkdir(parents=True, exist_ok=True)
    columns, flat = table_rows(sweep, rows, sweep.file.metrics)
    write_table(out, columns, flat)
    w = sweep.file.worst
    worst = worst_cases(flat, w.metric, w.lowest_is_worst, w.count)
    (out / "worst.md").write_text(worst_markdown(sweep, worst, w.metric))
    plots = write_plots(out, sweep, flat, sweep.file.plot_metrics) if flat else []
    try:
        import dask
        import distributed

        dask_versions = {"dask": dask.__version__, "distributed": distributed.__version__}
    except ImportError:
        dask_versions = {}
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    doc = {
        "name": sweep.name,
        "sweep_file": str(sweep.source),
        "sweep": sweep.raw,
        "cases": len(sweep.cases),
        "rows": len(rows),
        "ran": ran,
        "reused": reused,
        "interrupted": interrupted,
        "statuses": statuses,
        "scheduler": scheduler or "LocalCluster",
        "source_hashes": {k: source_hash(k) for k in ("project", "plant", "evaluation")},
        "versions": {**library_versions(), **dask_versions},
        "timings_s": timings,
        "worst": {"metric": w.metric, "lowest_is_worst": w.lowest_is_worst, "cases": worst},
        "plots": [str(p.relative_to(out)) for p in plots],
    }
    (out / "sweep.json").write_text(json.dumps(jsonable(doc), indent=2, allow_nan=False) + "\n")


# ---- the command line ----------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stewart-sweep", description=__doc__.splitlines()[0])
    p.add_argument("sweep", type=Path, help="sweep YAML file (see cosim/sweeps/)")
    p.add_argument("--out", type=Path, default=None, help="results folder (default runs/sweeps/<sweep name>/)")
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (default: start a LocalCluster)")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--duration", type=float, default=None, help="override the base scenario's duration [s]")
    p.add_argument("--cases", type=int, default=None, help="run only the first N cases (a later run without it resumes the rest)")
    p.add_argument("--fresh", action="store_true", help="run every case again (ignore the rows of an earlier run)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _already_stopping(signum: int, frame: Any) -> None:
    name = signal.Signals(signum).name
    print(f"\n{name}: already stopping (the finished rows are kept, results.csv is being written)", file=sys.stderr, flush=True)


def _raise_interrupt(signum: int, frame: Any) -> None:
    """The first stop signal interrupts the sweep (its rows are kept); later ones only print a note."""
    for s in SIGNALS:
        signal.signal(s, _already_stopping)
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``stewart-sweep``."""
    args = _parser().parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print(f"error: --workers {args.workers}: must be >= 1", file=sys.stderr)
        return 2
    if args.workers is not None and args.scheduler is not None:
        print("error: --workers starts a LocalCluster; with --scheduler the cluster's own workers run the cases", file=sys.stderr)
        return 2
    for s in SIGNALS:
        signal.signal(s, _raise_interrupt)
    if early_reason() is not None:  # a stop signal while the command was still importing
        print(f"{early_reason()} before any case ran", file=sys.stderr)
        return 1
    try:
        sweep = load_sweep(args.sweep, args.duration)
        if args.cases is not None:
            if args.cases < 1:
                raise SweepError(f"--cases {args.cases}: must be >= 1")
            sweep = dataclasses.replace(sweep, cases=sweep.cases[: args.cases])
        out = args.out if args.out is not None else Path("runs") / "sweeps" / sweep.name
        print(f"{sweep.name}: {len(sweep.cases)} cases into {out}", file=sys.stderr, flush=True)
        outcome = run_sweep(sweep, out, args.scheduler, args.workers, progress=not args.no_progress, fresh=args.fresh)
    except (SweepError, ScenarioError, OwnershipError) as exc:  # the sweep file, --out (busy, a dangling link), the scheduler
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # outside the cases' loop (which keeps its rows): while loading, building or writing
        print("interrupted: the rows of the cases that finished are kept (--out/cases/); run it again to resume", file=sys.stderr)
        return 1
    except Exception as exc:
        print(f"internal error: {type(exc).__name__}: {exc}\n{traceback.format_exc()}", file=sys.stderr)
        return 3
    print((outcome.folder / "worst.md").read_text())
    counts: dict[str, int] = {}
    for r in outcome.rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    print(
        f"{len(outcome.rows)} of {len(sweep.cases)} cases ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))}); "
        f"ran {outcome.ran}, reused {outcome.reused}; {outcome.timings['total_s']:.1f} s; results: {outcome.folder / 'results.csv'}"
    )
    return 0 if outcome.all_completed and len(outcome.rows) == len(sweep.cases) else 1


if __name__ == "__main__":
    sys.exit(main())
