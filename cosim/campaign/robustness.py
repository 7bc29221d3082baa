"""The robustness report: ``python -m cosim.campaign.robustness [--out DIR] [--duration S] [--jobs N] [--cases NAME[,NAME]]``.

Runs the main job (``cosim/scenarios/paper_controlled_multibody.yaml``, animation off) and every scenario of
``cosim/scenarios/robustness/`` (each the main job with one change, see their header comments), each into
``DIR/<case>/`` (default ``runs/robustness/``), sequentially unless ``--jobs 2`` (processes); then prints and writes
``robustness.md`` (a markdown table, one row per case) and ``robustness.json`` (the same figures, unrounded).

Columns, read from each run's ``summary.json`` (``cosim/execution/runner.py``, ``cosim/metrics/reference.py``): rotation and translation
attenuation against the legs locked (``metrics.rotation_attenuation`` / ``translation_attenuation``), peak leg force
in the metric window and over the whole run (``metrics.leg_force.peak_N`` / ``peak_whole_run_N``), saturated samples,
end-stop hits (``metrics.end_stop_hits``) and whether the run completed (``completed`` / ``stop_reason``).
summary.json records no saturation: the count here is the communication points of ``timeseries.csv`` at which
``max_i |f_i_cmd|`` reaches the force limit (``parameters.legs.force_limit``; the FMU scales the forces down to it
exactly, so "reaches" is to within 1e-6 relative), over the whole run.

The "checked" set (actuator damping 0/0.5/2/8 N s/m, leg masses x0.5/x1.5, payload 0/6.5 kg, one step of delay,
5 ms actuator lag) is what the controller must hold; measurement noise, the deck frequency 2 % off and the
irregular sea are "reported". Exit status: 0 every run completed, 1 a run stopped early or could not start (its row
says why), 2 bad arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CASES", "Case", "collect_row", "main", "markdown_table", "outcome_cell", "run_case"]

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
ROBUSTNESS = SCENARIOS / "robustness"
DEFAULT_OUT = Path("runs") / "robustness"
SATURATION_TOLERANCE = 1e-6
"""relative: a sample is saturated when max |f_cmd| >= (1 - this) force_limit."""


@dataclass(frozen=True)
class Case:
    """One row: a scenario file, what it varies (short), and whether it is in the checked set."""

    name: str
    path: Path
    varies: str
    checked: bool


CASES: tuple[Case, ...] = (
    Case("main", SCENARIOS / "paper_controlled_multibody.yaml", "main job (damping 2 N s/m, legs x1, +6.5 kg)", True),
    Case("damping_0", ROBUSTNESS / "damping_0.yaml", "actuator damping 0 N s/m", True),
    Case("damping_0p5", ROBUSTNESS / "damping_0p5.yaml", "actuator damping 0.5 N s/m", True),
    Case("damping_8", ROBUSTNESS / "damping_8.yaml", "actuator damping 8 N s/m", True),
    Case("leg_mass_x0p5", ROBUSTNESS / "leg_mass_x0p5.yaml", "leg masses x0.5", True),
    Case("leg_mass_x1p5", ROBUSTNESS / "leg_mass_x1p5.yaml", "leg masses x1.5", True),
    Case("payload_0", ROBUSTNESS / "payload_0.yaml", "payload 0 kg", True),
    Case("delay_1_step", ROBUSTNESS / "delay_1_step.yaml", "1 step (10 ms) measurement delay", True),
    Case("actuator_lag_5ms", ROBUSTNESS / "actuator_lag_5ms.yaml", "5 ms actuator lag", True),
    Case("measurement_noise", ROBUSTNESS / "measurement_noise.yaml", "measurement noise (data-sheet levels)", False),
    Case("frequency_off_2pct", ROBUSTNESS / "frequency_off_2pct.yaml", "deck frequency +2 % vs internal model", False),
    Case("irregular_sea", ROBUSTNESS / "irregular_sea.yaml", "irregular sea (JONSWAP, ship-like)", False),
)
"""Every case, in table order; tests/test_robustness.py checks every robustness scenario file is one."""


# ---- one case ----------------------------------------------------------------------------------
def saturated_samples(folder: Path, force_limit: float) -> tuple[int, int]:
    """(saturated samples, samples) of a run folder's timeseries.csv: ``max_i |f_i_cmd| >= (1 - tol) force_limit``."""
    path = folder / "timeseries.csv"
    with path.open() as fh:
        header = fh.readline().strip().split(",")
    cols = [header.index(f"f{i}_cmd_N") for i in range(1, 7)]
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=cols, ndmin=2)
    if data.size == 0:
        return 0, 0
    peak = np.nanmax(np.abs(data), axis=1)
    return int(np.sum(peak >= (1.0 - SATURATION_TOLERANCE) * force_limit)), int(data.shape[0])


def collect_row(case: Case, folder: Path) -> dict[str, Any]:
    """The table row of a finished run, from its summary.json and timeseries.csv."""
    s = json.loads((folder / "summary.json").read_text())
    m = s["metrics"]
    force_limit = float(s["parameters"]["legs"]["force_limit"])
    saturated, samples = saturated_samples(folder, force_limit)
    return {
        "case": case.name,
        "set": "checked" if case.checked else "reported",
        "varies": case.varies,
        "scenario": str(case.path),
        "folder": str(folder),
        "rotation_attenuation": m.get("rotation_attenuation"),
        "translation_attenuation": m.get("translation_attenuation"),
        "peak_leg_force_window_N": m["leg_force"]["peak_N"],
        "peak_leg_force_run_N": m["leg_force"]["peak_whole_run_N"],
        "force_limit_N": force_limit,
        "saturated_samples": saturated,
        "samples": samples,
        "end_stop_hits": m["end_stop_hits"],
        "window": m["window"],
        "completed": bool(s["completed"]),
        "stop_reason": s["stop_reason"],
        "t_end_s": s["t_end_s"],
        "error": None,
    }


def run_case(case: Case, folder: Path, duration: float | None = None) -> dict[str, Any]:
    """Run one case into ``folder`` (animation off, no progress bar) and return its row; a setup error gives a row saying so."""
    from cosim.execution.runner import run_scenario_file  # in the worker process
    from cosim.scenario.schema import ScenarioError

    try:
        run_scenario_file(case.path, folder, duration=duration, animation=False, progress=False)
    except ScenarioError as exc:
        return {
            "case": case.name,
            "set": "checked" if case.checked else "reported",
            "varies": case.varies,
            "scenario": str(case.path),
            "folder": str(folder),
            "completed": False,
            "stop_reason": None,
            "error": str(exc),
        }
    return collect_row(case, folder)


# ---- the table ---------------------------------------------------------------------------------
def _num(x: Any, digits: int = 3, suffix: str = "") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}{suffix}"


def _cell(text: str) -> str:
    """Text safe in one markdown table cell (one line, no column separators)."""
    return " ".join(text.split()).replace("|", "/")


def outcome_cell(row: dict[str, Any]) -> str:
    """'completed', or where and why the run stopped: the stop reason's first line and the FMU's last error, if it logged one."""
    if row.get("error"):
        return "not run: " + _cell(row["error"].splitlines()[0])
    if row["completed"]:
        return "completed"
    reason = str(row["stop_reason"] or "unknown")
    lines = reason.splitlines()
    first = re.sub(r"^stopped at t = [0-9.]+ s: ", "", lines[0])
    errors = [line.split("]", 2)[-1] for line in lines[1:] if "[ERROR]" in line]
    if errors:  # the FMU said why: keep the exception's type and that
        first = f"{first.split(':', 1)[0]} ({errors[-1].split(' at t =')[0].strip()})"
    return _cell(f"stopped at {row['t_end_s']:.2f} s: {first}")


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """One markdown row per case (n/a: no disturbance in the window to attenuate, e.g. a run shorter than the waves' start)."""
    head = (
        "| case | set | varies | rotation attenuation | translation attenuation | peak leg force, window [N] | "
        "peak leg force, run [N] | saturated samples | end-stop hits | outcome |"
    )
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        if r.get("error"):
            cells = [r["case"], r["set"], r["varies"], *(["n/a"] * 6), outcome_cell(r)]
        else:
            sat = f"{r['saturated_samples']} / {r['samples']}"
            cells = [
                r["case"],
                r["set"],
                r["varies"],
                _num(r["rotation_attenuation"], suffix="x"),
                _num(r["translation_attenuation"], suffix="x"),
                _num(r["peak_leg_force_window_N"], 4),
                _num(r["peak_leg_force_run_N"], 4),
                sat,
                str(r["end_stop_hits"]),
                outcome_cell(r),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _report(rows: Sequence[dict[str, Any]], duration: float | None) -> str:
    span = "the scenarios' own durations" if duration is None else f"--duration {duration:g} s"
    return (
        "# Robustness report\n\n"
        f"Main job and robustness scenarios (cosim/scenarios/robustness/), {span}; figures from each run's summary.json "
        "(attenuation: legs-locked RMS over the run's RMS in the metric window; saturated samples: communication points "
        "with max |f| at the force limit, whole run, from timeseries.csv; a run that stopped early is measured over what it "
        "ran). Checked set: what the controller must hold; reported: measured, not pass/fail.\n\n" + markdown_table(rows) + "\n"
    )


def _select(names: str | None) -> list[Case]:
    if names is None:
        return list(CASES)
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    known = {c.name: c for c in CASES}
    unknown = [n for n in wanted if n not in known]
    if unknown or not wanted:
        raise ValueError(f"--cases {names!r}: unknown case(s) {unknown or '(none given)'}; one of {', '.join(known)}")
    return [known[n] for n in dict.fromkeys(wanted)]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m cosim.campaign.robustness", description="Run the robustness set and tabulate it.")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT}/)")
    p.add_argument("--duration", type=float, default=None, help="override every scenario's duration [s]")
    p.add_argument("--jobs", type=int, default=1, help="runs at once (processes; default 1; 2 cores: at most 2)")
    p.add_argument("--cases", default=None, help="comma-separated case names (default all: " + ", ".join(c.name for c in CASES) + ")")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        cases = _select(args.cases)
    except ValueError as exc:
        parser.error(str(exc))
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: must be >= 1")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        parser.error(f"--duration {args.duration}: must be a positive number of seconds")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    folders = [out / c.name for c in cases]
    if args.jobs == 1:
        rows = []
        for c, f in zip(cases, folders, strict=True):
            print(f"running {c.name} ...", file=sys.stderr, flush=True)
            rows.append(run_case(c, f, args.duration))
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            rows = list(pool.map(run_case, cases, folders, [args.duration] * len(cases)))
    report = _report(rows, args.duration)
    (out / "robustness.md").write_text(report)
    summary = {"duration_override_s": args.duration, "cases": rows}
    (out / "robustness.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    print(report)
    print(f"written: {out / 'robustness.md'}, {out / 'robustness.json'}")
    return 0 if all(r["completed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
