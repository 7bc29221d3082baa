"""The example platforms' results table: ``python -m cosim.tools.platform_results PLATFORM.yaml ... --out DIR``.

For each platform file, one at a time: ``stewart-design PLATFORM.yaml --out DIR/<name>`` (timed: the design time, a
minute or two from a cold cache, seconds when the design is cached by content), then its ``main.yaml`` on the multibody
plant (``cosim/run.py ... --out DIR/<name>_run``); then one Markdown row per platform from the files they wrote: the
design's margins (gains.json's report: the six-axis loop's worst spectral radius against its bound, the force and
stroke the sea needs at the feasibility check), the run's attenuations against the locked legs, peak leg force against
the limit, end-stop hits, saturated samples (a leg force at the limit) and the stroke used (the largest
``|l_i - l0_i|`` over the run, the payload's sag and the settling included). ``--reuse`` reads DIR as written by an
earlier call instead of running anything (the design times are then not known).
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from fmu.design.platform import PlatformError, load_platform

HEADER = (
    "| platform | supported mass | legs: force limit, stroke | design time | loop margin (worst / bound) | "
    "force needed (sea, x1.25) | rotation attenuation | translation attenuation | peak leg force | stroke used | "
    "end-stop hits | saturated samples |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|"
)
ROOT = Path(__file__).resolve().parents[2]


def _run(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stdout[-2000:]}{done.stderr[-2000:]}")
    return time.perf_counter() - t0


def _leg_figures(timeseries: Path, home_lengths: np.ndarray, force_limit: float) -> tuple[float, int]:
    """[m] largest |l_i - l0_i| over the run and the number of samples with a leg force at the limit."""
    excursion, saturated = 0.0, 0
    with timeseries.open(newline="") as fh:
        rows = csv.DictReader(fh)
        for row in rows:
            lengths = np.array([float(row[f"leg{i}_length_m"]) for i in range(1, 7)])
            forces = np.array([float(row[f"f{i}_N"]) for i in range(1, 7)])
            excursion = max(excursion, float(np.max(np.abs(lengths - home_lengths))))
            saturated += int(np.any(np.abs(forces) >= (1 - 1e-6) * force_limit))
    return excursion, saturated


def platform_row(path: Path, out: Path, reuse: bool) -> str:
    """Design, run and tabulate one platform file (module docstring)."""
    platform = load_platform(path)
    params = platform.parameters()
    design_dir, run_dir = out / path.stem, out / f"{path.stem}_run"  # beside it: a run folder may not sit inside another output
    design_time = "-"
    if not reuse:
        design_time = f"{_run([sys.executable, '-m', 'fmu.design', str(path), '--out', str(design_dir), '--quiet']):.0f} s"
        _run([sys.executable, "cosim/run.py", str(design_dir / "main.yaml"), "--out", str(run_dir), "--no-animation", "--no-progress"])
    report: dict[str, Any] = json.loads((design_dir / "gains.json").read_text())["report"]
    metrics: dict[str, Any] = json.loads((run_dir / "summary.json").read_text())["metrics"]
    legs = params.legs
    excursion, saturated = _leg_figures(run_dir / "timeseries.csv", params.home_leg_lengths, legs.force_limit)
    loop = report["loop_check"]
    return (
        f"| `{path.name}` | {params.top.mass:g} + {platform.design.payload_max:g} kg | {legs.force_limit:g} N, "
        f"+-{1e3 * legs.stroke:g} mm | {design_time} | {loop['worst_radius']:.6f} / {loop['bound']:.6f} "
        f"({loop['cases']} cases) | {report['force_needed_N']:.3g} N ({100 * report['force_needed_N'] / legs.force_limit:.0f} %) | "
        f"{metrics['rotation_attenuation']:.3g}x | {metrics['translation_attenuation']:.3g}x | "
        f"{metrics['leg_force']['peak_whole_run_N']:.3g} N ({100 * metrics['leg_force']['peak_whole_run_N'] / legs.force_limit:.1f} %) | "
        f"{1e3 * excursion:.3g} mm ({100 * excursion / legs.stroke:.0f} %) | {metrics['end_stop_hits']} | {saturated} |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cosim.tools.platform_results", description=__doc__.splitlines()[0])
    ap.add_argument("platforms", type=Path, nargs="+", help="platform files (cosim/platforms/*.yaml)")
    ap.add_argument("--out", type=Path, required=True, help="folder for each platform's design and run")
    ap.add_argument("--reuse", action="store_true", help="tabulate what --out holds, run nothing")
    args = ap.parse_args(argv)
    rows = []
    for path in args.platforms:
        try:
            rows.append(platform_row(path.resolve(), args.out.resolve(), args.reuse))
        except (PlatformError, RuntimeError, OSError, KeyError) as exc:
            print(f"error: {path}: {exc}", file=sys.stderr)
            return 2
        print(rows[-1], file=sys.stderr, flush=True)
    print(HEADER)
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
