"""Benchmark of a whole co-simulation run: ``python -m cosim.bench [--duration S] [--plant multibody|rigid]``.

Runs the controlled paper scenario (``cosim/scenarios/paper_controlled_multibody.yaml``, +6.5 kg,
eq. 25 waves) for 60 s on the multibody plant end to end, through the same code as
``cosim/run.py`` (``cosim.runner``), and prints the real-time factor and where the wall time went: plant
(integration and outputs), FMU calls (set inputs, get forces, doStep), recording, the master's
own overhead, the kinematic baseline and metrics, writing the CSV files; rendering (the PNGs and
the Meshcat animation) separately. Goal: >= 20x real time end to end (rendering excluded) on one core.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from cosim.runner import load, prepare, run_prepared

SCENARIO = Path(__file__).with_name("scenarios") / "paper_controlled_multibody.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cosim.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time [s] (default 60)")
    parser.add_argument("--plant", choices=("multibody", "rigid"), default="multibody")
    parser.add_argument("--scenario", type=Path, default=SCENARIO)
    args = parser.parse_args(argv)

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
    print(
        f"rendering, separately: plots {tm.get('plots', 0.0):.2f} s, animation {tm.get('animation', 0.0):.2f} s "
        f"(real-time factor including rendering: {sim / total:.1f}x)"
    )
    if not outcome.result.completed:
        print(f"WARNING: the run did not complete: {outcome.result.stop_reason}")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
