"""Benchmark of whole co-simulation runs: ``python -m cosim.tools.bench [--durations S ...] [--plant multibody|rigid]``.

``python -m cosim.tools.bench --sweep [--cases N] [--duration S]``: a sweep's scaling on Dask instead (``cosim.campaign.bench``).

Each duration (default 170 s and 3600 s) runs in its own child process (``--single S``), so each
has its own peak: the parent reports per run the peak resident set size (``ru_maxrss`` of the
child from ``os.wait4``), the wall time and the wall time per simulated second, and the long
runs' ratios to the first (goal: 3600 s within 10 % of 170 s in peak RSS and below 300 MB,
within 10 % in time per simulated second: a run keeps no per-step series in memory, ``cosim.metrics.online``).

One run (``--single S``, or ``--duration S`` for the old single-run report):

Runs the controlled paper scenario (``cosim/scenarios/paper_controlled_multibody.yaml``, +6.5 kg,
eq. 25 waves) for 60 s on the multibody plant end to end, through the same code as
``cosim/run.py`` (``cosim.execution.runner``), and prints the real-time factor and where the wall time went: plant
(integration and outputs), FMU calls (set inputs, get forces, doStep), recording, the master's
own overhead, the kinematic baseline and metrics, writing the CSV files; rendering (the PNGs and
the Meshcat animation) separately. Goal: >= 20x real time end to end (rendering excluded) on one core. On a line of
its own, the multibody plant's limit (its solves and end evaluation, timed inside the compiled library after the run)
and the ratios of the plant row and of a step end to end to it, and of a step end to end to the plant row.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.execution.prepare import load, prepare
from cosim.execution.runner import run_prepared
from model.plant import Plant, split_step

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "paper_controlled_multibody.yaml"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--sweep" in argv:  # the sweep's scaling on Dask: cosim/campaign/bench.py
        from cosim.campaign.bench import main as sweep_bench

        return sweep_bench([a for a in argv if a != "--sweep"])
    parser = argparse.ArgumentParser(prog="python -m cosim.tools.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[170.0, 3600.0], help="simulated times [s], one child each")
    parser.add_argument("--duration", type=float, default=None, help="one run in this process (the phase report only)")
    parser.add_argument("--single", type=float, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--plant", choices=("multibody", "rigid"), default="multibody")
    parser.add_argument("--scenario", type=Path, default=SCENARIO)
    args = parser.parse_args(argv)
    if args.duration is None and args.single is None:
        return _compare_durations(args)
    args.duration = args.single if args.single is not None else args.duration

    a = time.perf_counter()
    spec = load(args.scenario, duration=args.duration).for_plant(args.plant)
    run = prepare(spec)  # builds the FMU if it is missing or stale, assembles the plant
    setup = time.perf_counter() - a
    with tempfile.TemporaryDirectory(prefix="cosim-bench-") as tmp:
        a = time.perf_counter()
        outcome = run_prepared(run, Path(tmp), progress=False)
        total = time.perf_counter() - a
    tm = outcome.summary["timings_s"]
    rendering = tm.get("plots", 0.0) + tm.get("animation", 0.0)
    sim = outcome.result.simulated
    steps = max(outcome.result.steps_done, 1)
    end_to_end = total - rendering
    rows = [
        ("plant (integration + outputs)", tm["loop_plant"]),
        ("FMU calls (set inputs, get forces, doStep)", tm["loop_controller"]),
        ("recording", tm["loop_recording"]),
        ("master loop overhead", tm["loop_other"]),
        ("kinematic baseline + metrics", tm["baseline_and_metrics"]),
        ("writing CSV files", tm["write_csv"]),
    ]
    other = end_to_end - sum(v for _, v in rows)
    print(
        f"cosim bench: {spec.name}, {args.plant} plant, {sim:.1f} s simulated, H = {run.settings.H} s ({steps} steps), "
        f"setup {setup:.2f} s (FMU build check, plant assembly)"
    )
    print(f"{'phase':<46}{'wall [s]':>10}{'share':>8}{'us/step':>10}")
    for name, value in [*rows, ("summary.json and the rest", other)]:
        print(f"{name:<46}{value:>10.3f}{100 * value / end_to_end:>7.1f}%{1e6 * value / steps:>10.1f}")
    print(f"{'end to end (rendering excluded)':<46}{end_to_end:>10.3f}")
    print(f"real-time factor end to end (rendering excluded): {sim / end_to_end:.1f}x (goal >= 20x)")
    print(f"real-time factor of the master loop alone: {outcome.result.real_time_factor:.1f}x")
    _print_limit(run.plant, tm["loop_plant"] / steps, end_to_end / steps, run.settings.H)
    print(
        f"rendering, separately: plots {tm.get('plots', 0.0):.2f} s, animation {tm.get('animation', 0.0):.2f} s "
        f"(real-time factor including rendering: {sim / total:.1f}x)"
    )
    print(f"load average (1, 5, 15 min) at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if not outcome.result.completed:
        print(f"WARNING: the run did not complete: {outcome.result.stop_reason}")
        return 1
    return 0


def _print_limit(plant: Plant, plant_step: float, step: float, H: float) -> None:
    """The compiled plant's limit (its solves and end evaluation, timed now inside the library) against the plant's row
    and a step end to end [s a step], on a line of its own; nothing for a plant without a compiled stepper."""
    from model.multibody import MultibodyPlant  # optional, as in the runner: the rigid plant runs without Pinocchio

    if not isinstance(plant, MultibodyPlant):
        return
    stepper = plant.compiled_stepper
    if stepper is None or stepper.nq != plant.q.size:  # none, or the legs locked
        return
    parts = stepper.time_parts(plant.q, plant.v, np.zeros(stepper.n_actuators), np.tile(plant.node().row, stepper.stages + 1))
    derivatives, limit = stepper.limit(parts, split_step(H, plant.substep)[0])
    print(
        f"limit of the plant's formulation (measured in this run): {derivatives} derivatives of {parts['derivative']:.1f} us and one "
        f"evaluation of {parts['evaluate']:.1f} us, {limit:.1f} us a step; the plant row {1e6 * plant_step / limit:.2f}x the limit, "
        f"a step end to end {1e6 * step / limit:.2f}x, {step / plant_step:.2f}x the plant row"
    )


def _compare_durations(args: argparse.Namespace) -> int:
    """Each duration in a child process; peak RSS (``ru_maxrss`` from ``os.wait4``) and wall time of each."""
    rows = []
    for d in args.durations:
        cmd = [sys.executable, "-m", "cosim.tools.bench", "--single", str(d), "--plant", args.plant, "--scenario", str(args.scenario)]
        a = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        out = proc.stdout.read() if proc.stdout else ""
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - a
        rss_mb = usage.ru_maxrss / 1024  # kB on Linux
        import re

        loop = re.search(r"master loop alone: ([0-9.]+)x", out)
        e2e = re.search(r"end to end \(rendering excluded\): ([0-9.]+)x", out)
        ms_loop = 1e3 / float(loop[1]) if loop else float("nan")
        ms_e2e = 1e3 / float(e2e[1]) if e2e else float("nan")
        rows.append((d, rss_mb, wall, ms_loop, ms_e2e, proc.returncode))
        print(out.rstrip())
        print(f"--> {d:g} s simulated: peak RSS {rss_mb:.0f} MB, wall {wall:.1f} s (process included), exit {proc.returncode}")
        print()
    _, rss0, _, loop0, e2e0, _ = rows[0]
    print("wall time per simulated second [ms]: whole process (imports, setup, rendering: fixed costs), run end to end without")
    print("rendering (loop, streaming, metrics, files), master loop alone")
    head = f"{'simulated [s]':>14}{'peak RSS [MB]':>15}{'RSS / first':>13}{'process':>10}"
    print(head + f"{'end to end':>12}{'/ first':>9}{'loop':>8}{'/ first':>9}")
    for d, rss, wall, ms_loop, ms_e2e, _ in rows:
        print(
            f"{d:>14g}{rss:>15.0f}{rss / rss0:>13.2f}{1e3 * wall / d:>10.1f}{ms_e2e:>12.2f}{ms_e2e / e2e0:>9.2f}"
            f"{ms_loop:>8.2f}{ms_loop / loop0:>9.2f}"
        )
    return 0 if all(r[-1] == 0 for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
