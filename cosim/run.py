"""Run a scenario: ``python cosim/run.py SCENARIO.yaml [--out DIR] [--duration S] [--no-animation]``.

Also the console script ``stewart-run``. The command line only: it parses the arguments, calls
``cosim.runner.run_scenario_file`` (validate the scenario and build the controller FMU with
``fmu.build.ensure_fmu`` if it is missing or stale before anything is written; run the master
with a progress bar; write the run folder, default ``runs/<scenario name>/``: timeseries.csv,
uncontrolled_baseline.csv, summary.json, the Fig. 3-5 PNGs and animation.html; a scenario with
``compare: [rigid, multibody]`` runs once per plant into sub-folders and adds comparison.json /
comparison.png, see ``cosim.comparison``) and prints each run's one-screen summary.

Exit status: 0 run completed, 1 run stopped early (partial outputs written, summary says
why), 2 the scenario or its setup is invalid (nothing written).
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script path: make the repo importable, keep cosim/ itself off sys.path
    _here = Path(__file__).resolve().parent
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _here]
    try:
        import cosim  # noqa: F401  (installed editable)
    except ImportError:
        sys.path.insert(0, str(_here.parent))

import argparse

from cosim.runner import run_scenario_file, summary_text
from cosim.scenario import ScenarioError

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stewart-run", description="Run a Stewart-platform co-simulation scenario.")
    parser.add_argument("scenario", type=Path, help="scenario YAML file (see cosim/scenarios/)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default runs/<scenario name>/)")
    parser.add_argument("--duration", type=float, default=None, help="override the scenario's duration [s]")
    parser.add_argument("--no-animation", action="store_true", help="skip animation.html")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``stewart-run``."""
    args = _parser().parse_args(argv)
    try:
        outcomes = run_scenario_file(
            args.scenario, args.out, args.duration, False if args.no_animation else None, progress=not args.no_progress
        )
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for o in outcomes:
        print(summary_text(o))
    return 0 if all(o.result.completed for o in outcomes) else 1


if __name__ == "__main__":
    sys.exit(main())
