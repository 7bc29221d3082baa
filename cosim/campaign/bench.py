"""Scaling of a sweep on Dask: ``python -m cosim.campaign.bench [--cases N] [--duration S]`` (also ``python -m cosim.tools.bench --sweep``);
``--monte-carlo N``: the CPU time of the Monte Carlo's cases instead.

The same sweep (the main job's plant and controller on the eq. (25) waves from t = 0, ``--duration`` s simulated, default
5 s, leg damping varied so that every case is another scenario) runs on a LocalCluster of 1 and of 2 single-threaded
worker processes (``OMP_NUM_THREADS=1``, ``OPENBLAS_NUM_THREADS=1``), then as a plain loop of
:func:`cosim.campaign.worker.run_case` in this process. Excluded from the timings: the cluster's start, the pre-flight and
each worker's first case (a warm-up case pinned to every worker: imports, FMU extraction, the compiled plant's load).
Printed: cases per second with 1 and 2 workers and their ratio (the goal on a 2-core machine is >= 1.8x; reported, not
checked), Dask's per-case overhead: the 1-worker time per case minus the plain loop's, and a case's setup (plant and FMU
prepared) fresh and on a worker's reuse (``cosim.execution.reuse``).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from cosim.campaign.cluster import WORKER_ENV, build_fmus, fmu_payloads, local_cluster_config, preflight_workers
from cosim.campaign.results import case_key
from cosim.campaign.spec import load_sweep
from cosim.campaign.worker import CaseTask, run_case, source_hash
from cosim.execution.prepare import controller_fmu_path

__all__ = ["main"]


def _sweep(folder: Path, duration: float, cases: int) -> Any:
    base = {
        "duration": duration,
        "plant": {"type": "multibody", "parameters": {"payload": {"mass": 6.5, "ramp_time": 1.0}}},
        "base_motion": {"type": "paper", "start": 0.0, "ramp_time": 1.0},
        "controller": {"configuration": "mechanism"},
        "metrics": {"settling_time": 1.0},
    }
    damping = [round(0.5 + 7.5 * i / max(cases - 1, 1), 6) for i in range(cases)]
    axis = {"path": ["plant", "parameters", "legs", "damping"], "values": damping}
    data = {"name": "sweep_bench", "base": base, "axes": [{"grid": [axis]}]}
    path = folder / "bench.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_sweep(path)


def _tasks(sweep: Any) -> tuple[list[CaseTask], dict[str, bytes]]:
    shas, blobs = build_fmus(sweep)
    plant, evaluation, project = source_hash("plant"), source_hash("evaluation"), source_hash("project")
    return [
        CaseTask(c.index, case_key(c, s, plant, evaluation), c.data, str(c.spec.source), s, None, project, True)
        for c, s in zip(sweep.cases, shas, strict=True)
    ], blobs


def _on_cluster(workers: int, warm: list[CaseTask], measured: list[CaseTask], blobs: dict[str, bytes]) -> tuple[float, list[dict]]:
    """[s] wall time of the measured cases on a fresh LocalCluster of ``workers`` (after one warm-up case per worker)."""
    import dask
    from distributed import Client, LocalCluster, wait

    with (
        dask.config.set(local_cluster_config(3)),
        LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0", env=WORKER_ENV) as cluster,
    ):
        with Client(cluster) as client:
            preflight_workers(client, True)
            data = fmu_payloads(client, blobs)
            addresses = list(client.scheduler_info(n_workers=-1)["workers"])
            first = [
                client.submit(
                    run_case, t, (data.get(t.fmu_sha256) if t.fmu_sha256 else None), workers=[w], allow_other_workers=False, pure=False
                )
                for t, w in zip(warm, addresses, strict=True)
            ]
            wait(first)
            a = time.perf_counter()
            futures = [client.submit(run_case, t, (data.get(t.fmu_sha256) if t.fmu_sha256 else None), pure=False) for t in measured]
            rows = client.gather(futures)
            return time.perf_counter() - a, rows


def _setup_ms(sweep: Any, fmu: Path) -> tuple[float, float, float]:
    """[ms] a case's preparation (plant, FMU checked, unpacked, loaded and probed) fresh, on a worker's reuse with the plant
    rebuilt (another damping), and on it with the plant reset (the same plant key): the median over the bench's cases."""
    from statistics import median

    from cosim.execution.prepare import prepare
    from cosim.execution.reuse import RunReuse

    specs = [dataclasses.replace(c.spec, built_fmu=fmu) for c in sweep.cases]

    def timed(spec: Any, reuse: RunReuse | None) -> float:
        a = time.perf_counter()
        prepare(spec, reuse).controller.close()
        return 1e3 * (time.perf_counter() - a)

    reuse = RunReuse()
    try:
        timed(specs[0], None), timed(specs[0], reuse)  # warm-up: imports, the FMU unpacked
        fresh = median(timed(s, None) for s in specs)
        rebuilt = median(timed(s, reuse) for s in specs[1:])
        reset = median(timed(specs[0], reuse) for _ in specs)
    finally:
        reuse.close()
    return fresh, rebuilt, reset


MONTE_CARLO = Path(__file__).resolve().parents[1] / "sweeps" / "monte_carlo.yaml"


def _monte_carlo(cases: int) -> None:
    """The Monte Carlo's first ``cases`` cases as a worker runs them (``run_case`` on this process's reuse, after a 1 s
    warm-up case): CPU time a case (this thread's), its loop's phases, and the 500 cases' extrapolation to 2 workers."""
    sweep = load_sweep(MONTE_CARLO)
    tasks, blobs = _tasks(dataclasses.replace(sweep, cases=sweep.cases[:cases]))
    warm = dataclasses.replace(tasks[0], data={**tasks[0].data, "duration": 1.0})
    run_case(warm, blobs.get(warm.fmu_sha256 or ""))
    cpu, wall, phases = 0.0, 0.0, {"plant": 0.0, "controller": 0.0, "recording": 0.0}
    for t in tasks:
        c, w = time.thread_time(), time.perf_counter()
        row = run_case(t, blobs.get(t.fmu_sha256 or ""))
        cpu, wall = cpu + time.thread_time() - c, wall + time.perf_counter() - w
        if row["status"] != "completed":
            print(f"WARNING: case {t.index}: {row['status']}: {row['stop_reason']}")
        for k in phases:
            phases[k] += row["summary"]["timings_s"][f"loop_{k}"] if row["summary"] else 0.0
    n = len(tasks)
    split = ", ".join(f"{k} {v / n:.2f} s" for k, v in phases.items())
    duration = tasks[0].data["duration"]
    print(f"Monte Carlo case ({MONTE_CARLO.name}, {duration:g} s simulated, {n} cases in this process on a worker's reuse):")
    print(f"  CPU {cpu / n:.2f} s a case (wall {wall / n:.2f} s; the loop's phases, wall: {split})")
    minutes = len(sweep.cases) * cpu / n / 2 / 60
    print(f"  {len(sweep.cases)} cases on 2 workers at this CPU a case: {minutes:.1f} min (the goal: <= 10, 8), Dask's overhead excluded")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cosim.campaign.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=8, help="measured cases per configuration (default 8)")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per case (default 5)")
    parser.add_argument(
        "--monte-carlo", type=int, default=None, metavar="N", help="instead: the Monte Carlo's first N cases in this process, CPU a case"
    )
    args = parser.parse_args(argv)
    if args.monte_carlo is not None:
        if args.monte_carlo < 1:
            parser.error(f"--monte-carlo {args.monte_carlo}: must be >= 1")
        _monte_carlo(args.monte_carlo)
        _load()
        return 0
    with tempfile.TemporaryDirectory(prefix="sweep-bench-") as tmp:
        sweep = _sweep(Path(tmp), args.duration, args.cases + 2)
        tasks, blobs = _tasks(sweep)
    warm, measured = tasks[:2], tasks[2:]
    n = len(measured)
    times = {}
    for w in (1, 2):
        wall, rows = _on_cluster(w, warm[:w], measured, blobs)
        bad = [r["status"] for r in rows if r["status"] != "completed"]
        if bad:
            print(f"WARNING: {len(bad)} case(s) did not complete: {bad}")
        times[w] = wall
        print(f"{w} worker(s): {n} cases of {args.duration:g} s simulated in {wall:.2f} s: {n / wall:.3f} cases/s", flush=True)
    run_case(warm[0], blobs.get(warm[0].fmu_sha256 or ""))  # the loop's own warm-up
    a = time.perf_counter()
    for t in measured:
        run_case(t, blobs.get(t.fmu_sha256 or ""))
    loop = time.perf_counter() - a
    print(f"plain loop in this process: {n} cases in {loop:.2f} s: {n / loop:.3f} cases/s")
    print(f"scaling 2 vs 1 worker: {times[1] / times[2]:.2f}x (goal >= 1.8x on 2 cores; the machine may be shared: see the load)")
    overhead = 1e3 * (times[1] - loop) / n
    print(f"Dask per-case overhead (1 worker vs plain loop): {overhead:.0f} ms per case ({times[1] / n:.2f} s vs {loop / n:.2f} s)")
    fresh, rebuilt, reset = _setup_ms(sweep, controller_fmu_path(sweep.cases[0].spec))
    print(
        f"per-case setup (plant and FMU prepared and probed): fresh {fresh:.0f} ms, on a worker's reuse {rebuilt:.0f} ms "
        f"(the FMU unpacked once, the plant rebuilt: another damping), {reset:.0f} ms (the plant reset: the same plant key)"
    )
    _load()
    return 0


def _load() -> None:
    try:
        import os

        print(f"load average at the end (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    except OSError:
        pass


if __name__ == "__main__":
    raise SystemExit(main())
