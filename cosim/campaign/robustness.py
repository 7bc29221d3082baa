"""The robustness report: ``python -m cosim.robustness [--out DIR] [--duration S] [--workers N] [--cases NAME[,NAME]]``.

Runs the robustness sweep (``cosim/sweeps/robustness.yaml``: the main job and each case of
``cosim/scenarios/robustness/``, a file that extends the main job with its one change) with the sweep's own runner
(``cosim.campaign.cli.run_sweep``, into ``DIR``, default ``runs/sweeps/robustness/``, resumable like any sweep), then
writes ``robustness.md`` (a markdown table, one row per case) and ``robustness.json`` (the same figures, unrounded).

Columns, from each case's summary metrics (``cosim.metrics``): rotation and translation attenuation against the legs
locked (``rotation_attenuation`` / ``translation_attenuation``), peak leg force in the metric window and over the whole
run (``leg_force.peak_N`` / ``peak_whole_run_N``), saturated samples (``saturated_samples`` of ``samples``: the
communication points at which ``max_i |f_i_cmd|`` reaches the force limit), end-stop hits and the outcome.

The "checked" set is what the controller must hold; measurement noise, the deck frequency 2 % off and the irregular sea
are "reported". Exit status: 0 every run completed, 1 a run stopped early or could not start (its row says why), 2 bad
arguments or a sweep file the schema refuses.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["ROBUSTNESS_SWEEP", "attenuation_cell", "main", "markdown_table", "outcome_cell", "report_rows", "select_cases"]

ROBUSTNESS_SWEEP = Path(__file__).resolve().parents[1] / "sweeps" / "robustness.yaml"
DEFAULT_OUT = Path("runs") / "sweeps" / "robustness"


def report_rows(sweep: Any, rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One report row per sweep row (in case order): the case's labels and the figures of its summary."""
    out = []
    for r in sorted(rows, key=lambda r: r["index"]):
        columns = sweep.cases[r["index"]].columns
        s = r.get("summary") or {}
        m = s.get("metrics") or {}
        leg = m.get("leg_force") or {}
        out.append(
            {
                "case": columns.get("case"),
                "set": columns.get("set"),
                "varies": columns.get("varies"),
                "status": r["status"],
                "completed": r["status"] == "completed",
                "stop_reason": r.get("stop_reason"),
                "t_end_s": r.get("t_end_s"),
                "rotation_attenuation": m.get("rotation_attenuation"),
                "translation_attenuation": m.get("translation_attenuation"),
                "peak_leg_force_window_N": leg.get("peak_N"),
                "peak_leg_force_run_N": leg.get("peak_whole_run_N"),
                "force_limit_N": ((s.get("parameters") or {}).get("legs") or {}).get("force_limit"),
                "saturated_samples": m.get("saturated_samples"),
                "samples": m.get("samples"),
                "end_stop_hits": m.get("end_stop_hits"),
                "window": m.get("window"),
            }
        )
    return out


def _num(x: Any, digits: int = 3, suffix: str = "") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}{suffix}"


def attenuation_cell(x: Any) -> str:
    """An attenuation as read in a table: whole numbers from 100x up (2164x, not 2.16e+03x), 3 digits below."""
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.0f}x" if x >= 100 else f"{x:.3g}x"


def _cell(text: str) -> str:
    """Text safe in one markdown table cell (one line, no column separators)."""
    return " ".join(text.split()).replace("|", "/")


def outcome_cell(row: dict[str, Any]) -> str:
    """'completed', or where and why the run stopped: the stop reason's first line and the FMU's last error, if it logged one."""
    if row.get("completed"):
        return "completed"
    if row.get("status") not in (None, "stopped"):
        return f"not run ({row['status']}): " + _cell(str(row.get("stop_reason") or "").splitlines()[0] if row.get("stop_reason") else "")
    reason = str(row.get("stop_reason") or "unknown")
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
        sat = "n/a" if r["samples"] is None else f"{r['saturated_samples']} / {r['samples']}"
        cells = [
            str(r["case"]),
            str(r["set"]),
            str(r["varies"]),
            attenuation_cell(r["rotation_attenuation"]),
            attenuation_cell(r["translation_attenuation"]),
            _num(r["peak_leg_force_window_N"], 4),
            _num(r["peak_leg_force_run_N"], 4),
            sat,
            "n/a" if r["end_stop_hits"] is None else str(r["end_stop_hits"]),
            outcome_cell(r),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _report(rows: Sequence[dict[str, Any]], duration: float | None) -> str:
    span = "the scenarios' own durations" if duration is None else f"--duration {duration:g} s"
    return (
        "# Robustness report\n\n"
        f"The robustness sweep (cosim/sweeps/robustness.yaml), {span}; figures from each case's summary metrics "
        "(attenuation: legs-locked RMS over the run's RMS in the metric window; saturated samples: communication points "
        "with max |f| at the force limit, whole run; a run that stopped early is measured over what it ran). Checked set: "
        "what the controller must hold; reported: measured, not pass/fail.\n\n" + markdown_table(rows) + "\n"
    )


def select_cases(sweep: Any, names: str | None) -> Any:
    """The sweep with only the named cases (in the sweep's order, renumbered); ValueError naming an unknown one."""
    if names is None:
        return sweep
    wanted = [n.strip() for n in names.split(",") if n.strip()]
    known = [c.columns.get("case") for c in sweep.cases]
    unknown = [n for n in wanted if n not in known]
    if unknown or not wanted:
        raise ValueError(f"--cases {names!r}: unknown case(s) {unknown or '(none given)'}; one of {', '.join(map(str, known))}")
    kept = [c for c in sweep.cases if c.columns.get("case") in wanted]
    return dataclasses.replace(sweep, cases=[dataclasses.replace(c, index=i) for i, c in enumerate(kept)])


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m cosim.robustness", description="Run the robustness sweep and tabulate it.")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"results folder (default {DEFAULT_OUT}/)")
    p.add_argument("--duration", type=float, default=None, help="override every case's duration [s]")
    p.add_argument(
        "--workers", "--jobs", type=int, default=None, help="the sweep's worker processes (default: one per core; --jobs: the same)"
    )
    p.add_argument("--cases", default=None, help="comma-separated case names (default all)")
    p.add_argument("--fresh", action="store_true", help="run every case again (ignore the rows of an earlier run)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from cosim.campaign.cli import run_sweep
    from cosim.campaign.schema import SweepError
    from cosim.campaign.spec import load_sweep

    parser = _parser()
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers {args.workers}: must be >= 1")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        parser.error(f"--duration {args.duration}: must be a positive number of seconds")
    try:
        sweep = select_cases(load_sweep(ROBUSTNESS_SWEEP, args.duration), args.cases)
    except (SweepError, ValueError) as exc:
        parser.error(str(exc))
    out: Path = args.out
    outcome = run_sweep(sweep, out, workers=args.workers, progress=False, fresh=args.fresh)
    rows = report_rows(sweep, outcome.rows)
    report = _report(rows, args.duration)
    (out / "robustness.md").write_text(report)
    (out / "robustness.json").write_text(json.dumps({"duration_override_s": args.duration, "cases": rows}, indent=2) + "\n")
    print(report)
    print(f"written: {out / 'robustness.md'}, {out / 'robustness.json'}")
    return 0 if len(rows) == len(sweep.cases) and all(r["completed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
