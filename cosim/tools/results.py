"""The figures and tables of ``cosim/RESULTS.md``: ``python -m cosim.tools.results [--runs DIR] [--workers N] [--monte-carlo]``.

Runs the single scenarios (Fig. 3 legs locked, Fig. 4-5 on the multibody plant, the same on eq. 3, rigid against
multibody) into ``DIR/<scenario>/`` (default ``runs/results/``), then the robustness sweep and the feed-forward sweep
(``cosim/sweeps/robustness.yaml``, ``feed_forward.yaml``) with the sweep's runner; copies the run folders' figures
into ``cosim/results/`` and writes the tables into ``cosim/RESULTS.md`` between its ``<!-- results:NAME -->`` and
``<!-- /results:NAME -->`` markers (the text around them is left as it is). Every number in those tables is read from
a ``summary.json`` or ``comparison.json`` this command wrote. ``--monte-carlo`` runs the longer study instead, the
500-case sweep ``cosim/sweeps/monte_carlo.yaml`` (tens of minutes on 2 cores) into ``DIR/monte_carlo/``, and writes its
table and figures (``cosim/results/sweep_monte_carlo/``) from the sweep's rows. Exit status 0 when every run completed,
1 otherwise (the tables are written either way, the outcome in each row).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cosim.campaign.robustness import attenuation_cell, outcome_cell

__all__ = ["FIGURES", "MONTE_CARLO_FIGURES", "TABLE_NAMES", "main", "monte_carlo_table", "replace_between_markers"]

COSIM = Path(__file__).resolve().parents[1]
SCENARIOS = COSIM / "scenarios"
RESULTS_DOC = COSIM / "RESULTS.md"
FIGURES_DIR = COSIM / "results"
SINGLE_RUNS = ("paper_uncontrolled", "paper_controlled_multibody", "paper_controlled_rigid", "compare_rigid_multibody")
FIGURES = {  # cosim/results/<name>: (run folder, figure in it)
    "fig3_uncontrolled_multibody.png": ("paper_uncontrolled", "fig3_uncontrolled.png"),
    "fig4_controlled_multibody.png": ("paper_controlled_multibody", "fig4_controlled.png"),
    "fig5_leg_forces_multibody.png": ("paper_controlled_multibody", "fig5_leg_forces.png"),
    "comparison_rigid_multibody.png": ("compare_rigid_multibody", "comparison.png"),
}
TABLE_NAMES = ("single-runs", "comparison", "robustness", "feed-forward")
MONTE_CARLO_FIGURES = {  # cosim/results/sweep_monte_carlo/<name>: the sweep's plots/<name>
    name: name
    for name in (
        "rotation_attenuation_vs_noise_scale.png",
        "leg_force_peak_whole_run_N_vs_payload_kg.png",
        "rotation_attenuation_vs_payload_kg.png",
        "translation_attenuation_vs_damping_N_s_m.png",
    )
}
MONTE_CARLO_METRICS: tuple[tuple[str, Callable[[dict[str, Any]], Any], float, int], ...] = (
    # (row label, the value in a case's summary metrics, scale, significant digits)
    ("rotation attenuation [x]", lambda m: m["rotation_attenuation"], 1.0, 4),
    ("translation attenuation [x]", lambda m: m["translation_attenuation"], 1.0, 4),
    ("rotation RMS [mrad]", lambda m: m["rotation"]["rms_rad"], 1e3, 2),
    ("translation error RMS [mm]", lambda m: m["translation_error"]["rms_m"], 1e3, 2),
    ("peak leg force, whole run [N]", lambda m: m["leg_force"]["peak_whole_run_N"], 1.0, 3),
    ("saturated samples", lambda m: m["saturated_samples"], 1.0, 3),
    ("end-stop hits", lambda m: m["end_stop_hits"], 1.0, 3),
)


def replace_between_markers(text: str, name: str, table: str) -> str:
    """``text`` with what stands between ``<!-- results:name -->`` and ``<!-- /results:name -->`` replaced by ``table``."""
    pattern = re.compile(rf"(<!-- results:{re.escape(name)} -->\n).*?(<!-- /results:{re.escape(name)} -->)", re.S)
    if not pattern.search(text):
        raise ValueError(f"{RESULTS_DOC}: no <!-- results:{name} --> ... <!-- /results:{name} --> markers")
    return pattern.sub(lambda m: m.group(1) + table.rstrip("\n") + "\n" + m.group(2), text)


def _g(x: Any, digits: int = 3, scale: float = 1.0, suffix: str = "") -> str:
    if x is None:
        return "n/a"
    return f"{float(x) * scale:.{digits}g}{suffix}"


def _summary(folder: Path) -> dict[str, Any]:
    return json.loads((folder / "summary.json").read_text())


ROWS: tuple[tuple[str, Callable[[dict[str, Any]], str]], ...] = (
    (
        "translation error RMS / peak",
        lambda m: f"{_g(m['translation_error']['rms_m'], scale=1e3)} / {_g(m['translation_error']['peak_m'], scale=1e3)} mm",
    ),
    (
        "its components at 0, sigma_p, 2 sigma_p (largest)",
        lambda m: _g(m["translation_error"].get("internal_model_components_max_m"), 2, 1e3, " mm"),
    ),
    ("broadband residual RMS (other frequencies)", lambda m: _g(m["translation_error"].get("residual_rms_m"), 2, 1e3, " mm")),
    ("translation attenuation", lambda m: attenuation_cell(m["translation_attenuation"])),
    ("rotation RMS / peak", lambda m: f"{_g(m['rotation']['rms_rad'], scale=1e3)} / {_g(m['rotation']['peak_rad'], scale=1e3)} mrad"),
    ("rotation attenuation", lambda m: attenuation_cell(m["rotation_attenuation"])),
    ("leg force peak / RMS in the windows", lambda m: f"{_g(m['leg_force']['peak_N'])} / {_g(m['leg_force']['rms_N'])} N"),
    ("saturated samples (whole run)", lambda m: f"{m['saturated_samples']} / {m['samples']}"),
    (
        "end-stop hits, max cond(J_T), max closure residual",
        lambda m: f"{m['end_stop_hits']}, {_g(m['max_jacobian_cond'])}, {_g(m['max_closure_residual_m'], 2)} m",
    ),
)


def single_runs_table(runs: Path) -> str:
    """The headline table: legs locked, the main job, the paper configuration on both plants."""
    columns = {
        "uncontrolled (legs locked)": runs / "paper_uncontrolled",
        "**multibody, `mechanism`** (main job)": runs / "paper_controlled_multibody",
        "multibody, `paper`": runs / "compare_rigid_multibody" / "multibody",
        "rigid (eq. 3), `paper`": runs / "paper_controlled_rigid",
    }
    summaries = {k: _summary(v) for k, v in columns.items()}
    lines = ["| | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
    for label, cell in ROWS:
        lines.append(f"| {label} | " + " | ".join(cell(s["metrics"]) for s in summaries.values()) + " |")
    lines.append("| completed | " + " | ".join(str(s["completed"]).lower() for s in summaries.values()) + " |")
    return "\n".join(lines)


def comparison_table(runs: Path) -> str:
    """Multibody minus rigid, the paper configuration on both, whole run (comparison.json)."""
    data = json.loads((runs / "compare_rigid_multibody" / "comparison.json").read_text())
    (name, d), *_ = data["differences"].items()
    return "\n".join(
        [
            "| difference | position RMS / peak | rotation RMS / peak | leg force RMS / peak | samples |",
            "|---|---|---|---|---|",
            f"| {name.replace('_', ' ')} | {_g(d['position_rms_m'], scale=1e3)} / {_g(d['position_peak_m'], scale=1e3)} mm | "
            f"{_g(d['rotation_rms_rad'], scale=1e3)} / {_g(d['rotation_peak_rad'], scale=1e3)} mrad | "
            f"{_g(d['leg_force_rms_N'])} / {_g(d['leg_force_peak_N'])} N | {d['samples']} |",
        ]
    )


def _sweep_rows(name: str, out: Path, workers: int | None) -> list[dict[str, Any]]:
    from cosim.campaign.cli import run_sweep
    from cosim.campaign.robustness import report_rows
    from cosim.campaign.spec import load_sweep

    sweep = load_sweep(COSIM / "sweeps" / f"{name}.yaml")
    outcome = run_sweep(sweep, out, workers=workers, progress=False)
    return report_rows(sweep, outcome.rows)


def feed_forward_table(rows: Sequence[dict[str, Any]]) -> str:
    """The main job with each feed-forward switched on (the feed-forward sweep's report rows)."""

    lines = [
        "| main job with | rotation attenuation | translation attenuation | peak leg force, window [N] | outcome |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['varies']} | {attenuation_cell(r['rotation_attenuation'])} | {attenuation_cell(r['translation_attenuation'])} | "
            f"{_g(r['peak_leg_force_window_N'], 4)} | {outcome_cell(r)} |"
        )
    return "\n".join(lines)


MONTE_CARLO_RANKED = ("rotation attenuation [x]", "translation attenuation [x]", "peak leg force, whole run [N]")


def monte_carlo_table(rows: Sequence[dict[str, Any]], draws: Sequence[dict[str, Any]] | None = None) -> str:
    """Min, 5 %, median, 95 % and max of each metric over the completed cases (linear-interpolated percentiles) and,
    given each row's drawn variables (``draws``, by row), Spearman's rank correlation of the main metrics with each."""
    import numpy as np
    from scipy.stats import spearmanr

    done = [r["summary"]["metrics"] for r in rows if r.get("status") == "completed"]
    samples = {r["summary"]["metrics"].get("samples") for r in rows if r.get("status") == "completed"}
    lines = [
        f"{len(done)} of {len(rows)} cases completed; saturated samples of {', '.join(map(str, sorted(samples)))} communication points.",
        "",
        "| metric | min | 5 % | median | 95 % | max |",
        "|---|---|---|---|---|---|",
    ]
    for label, value, scale, digits in MONTE_CARLO_METRICS:
        x = np.array([float(value(m)) * scale for m in done])
        cells = [_g(v, digits) for v in np.percentile(x, [0, 5, 50, 95, 100])] if x.size else ["n/a"] * 5
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if draws is not None and len(done) > 2:
        kept = [d for d, r in zip(draws, rows, strict=True) if r.get("status") == "completed"]
        names = list(kept[0])
        lines += ["", f"Spearman rank correlation over the completed cases, of each metric with {' / '.join(names)}:", ""]
        lines += ["| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for label, value, _, _ in (m for m in MONTE_CARLO_METRICS if m[0] in MONTE_CARLO_RANKED):
            y = [float(value(m)) for m in done]
            rho = [spearmanr([float(d[n]) for d in kept], y).statistic for n in names]
            lines.append(f"| {label} | " + " | ".join(f"{r:+.2f}" for r in rho) + " |")
    return "\n".join(lines)


def _monte_carlo(runs: Path, workers: int | None) -> bool:
    from cosim.campaign.cli import run_sweep
    from cosim.campaign.spec import load_sweep

    print("running the Monte Carlo sweep (500 cases) ...", file=sys.stderr, flush=True)
    sweep = load_sweep(COSIM / "sweeps" / "monte_carlo.yaml")
    outcome = run_sweep(sweep, runs / "monte_carlo", workers=workers, progress=True)
    target = FIGURES_DIR / "sweep_monte_carlo"
    target.mkdir(exist_ok=True)
    for name, plot in MONTE_CARLO_FIGURES.items():
        shutil.copyfile(outcome.folder / "plots" / plot, target / name)
    draws = [sweep.cases[r["index"]].columns for r in outcome.rows]
    table = monte_carlo_table(outcome.rows, draws)
    RESULTS_DOC.write_text(replace_between_markers(RESULTS_DOC.read_text(), "monte-carlo", table))
    print(f"written: {RESULTS_DOC}, {target}/")
    return len(outcome.rows) == len(sweep.cases) and all(r.get("status") == "completed" for r in outcome.rows)


def main(argv: Sequence[str] | None = None) -> int:
    from cosim.campaign.robustness import markdown_table
    from cosim.execution.runner import run_scenario_file

    p = argparse.ArgumentParser(prog="python -m cosim.tools.results", description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=Path, default=Path("runs") / "results", help="where the runs go (default runs/results/)")
    p.add_argument("--workers", type=int, default=None, help="the sweeps' worker processes (default: one per core)")
    p.add_argument("--monte-carlo", action="store_true", help="run the 500-case Monte Carlo instead (tens of minutes)")
    args = p.parse_args(argv)
    runs: Path = args.runs
    if args.monte_carlo:
        return 0 if _monte_carlo(runs, args.workers) else 1
    completed = True
    for name in SINGLE_RUNS:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        outcomes = run_scenario_file(SCENARIOS / f"{name}.yaml", runs / name, animation=False, progress=False)
        completed &= all(o.summary["completed"] for o in outcomes)
    for target, (folder, figure) in FIGURES.items():
        shutil.copyfile(runs / folder / figure, FIGURES_DIR / target)
    print("running the robustness and feed-forward sweeps ...", file=sys.stderr, flush=True)
    robustness = _sweep_rows("robustness", runs / "robustness", args.workers)
    feed_forward = _sweep_rows("feed_forward", runs / "feed_forward", args.workers)
    completed &= all(r["completed"] for r in (*robustness, *feed_forward))
    text = RESULTS_DOC.read_text()
    tables = {
        "single-runs": single_runs_table(runs),
        "comparison": comparison_table(runs),
        "robustness": markdown_table(robustness),
        "feed-forward": feed_forward_table(feed_forward),
    }
    for name in TABLE_NAMES:
        text = replace_between_markers(text, name, tables[name])
    RESULTS_DOC.write_text(text)
    print(f"written: {RESULTS_DOC}, {', '.join(str(FIGURES_DIR / f) for f in FIGURES)}")
    return 0 if completed else 1


if __name__ == "__main__":
    sys.exit(main())
