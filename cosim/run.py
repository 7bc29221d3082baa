"""Run a scenario: ``python cosim/run.py SCENARIO.yaml [--out DIR] [--duration S] [--no-animation]``.

Also the console script ``stewart-run``. The command line only: it parses the arguments, calls
``cosim.execution.runner.run_scenario_file`` (validate the scenario and build the controller FMU with
``fmu.build.ensure_fmu`` if it is missing or stale before anything is written; run the master
with a progress bar; write the run folder, default ``runs/<scenario name>/``: timeseries.csv,
uncontrolled_baseline.csv, summary.json, the Fig. 3-5 PNGs and animation.html; a scenario with
``compare: [rigid, multibody]`` runs once per plant into sub-folders and adds comparison.json /
comparison.png, see ``cosim.execution.comparison``) and prints each run's one-screen summary.

The run folder is written in a staging folder beside it and swapped in when complete
(``cosim.execution.folder``): an interrupted or failed run leaves the previous results in place, and a
second run into a folder being written is refused (the lock is taken before the validation). A run folder owns
only the files its run wrote (``cosim.execution.ownership``): an ``--out`` holding other files is refused
(``--force``: they are kept, moved into the new folder), as is one holding the run's own inputs; a symbolic link
as ``--out`` is followed. SIGINT, SIGTERM and SIGHUP stop the run at the next step and write the outputs with the
stop reason; from the first statement of this file on (its imports included) a signal that comes before the first
step stops the run with nothing written.

Exit status: 0 run completed; 1 run stopped early (by the FMU, the plant or a signal; the
outputs are written, the summary says why; a stop before the first step writes nothing and leaves the previous
results in place); 2 the scenario, its FMU or ``--out`` is invalid,
or the outputs could not be written (nothing written, the previous results unchanged);
3 internal error (one line here, the traceback in the staging folder's crash.log, kept).
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script path: this checkout's packages first (not an installed copy), cosim/ itself off sys.path
    _here = Path(__file__).resolve().parent
    sys.path[:] = [str(_here.parent), *(p for p in sys.path if Path(p or ".").resolve() != _here)]

from cosim.execution.stop import install_early

if __name__ == "__main__" or Path(sys.argv[0]).name == "stewart-run":
    install_early()  # before the heavy imports below: a stop signal from here on is a stop request, never a traceback

import argparse

from cosim.execution.failures import InternalError, StoppedBeforeFirstStepError, crash_report
from cosim.execution.folder import StopSignals
from cosim.execution.ownership import OwnershipError
from cosim.execution.runner import run_scenario_file
from cosim.execution.terminal import summary_text
from cosim.scenario.schema import ScenarioError

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="stewart-run", description="Run a Stewart-platform co-simulation scenario.")
    parser.add_argument("scenario", type=Path, help="scenario YAML file (see cosim/scenarios/)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default runs/<scenario name>/)")
    parser.add_argument("--duration", type=float, default=None, help="override the scenario's duration [s]")
    parser.add_argument("--no-animation", action="store_true", help="skip animation.html")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into an --out that holds files no earlier run wrote (they are kept: moved into the new run folder)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``stewart-run``."""
    args = _parser().parse_args(argv)
    # the command's own stop-signal handlers, from the start to the exit: a signal after the run's (while printing
    # the summary, or a second one) cannot kill the process half-way; the run's handlers nest inside
    with StopSignals():
        code = _main(args)
    if argv is None:  # the command line: the process exits now, a late signal must not turn exit status 1 into a kill
        import signal

        for s in StopSignals.SIGNALS:
            signal.signal(s, signal.SIG_IGN)
    return code


def _main(args: argparse.Namespace) -> int:
    try:
        outcomes = run_scenario_file(
            args.scenario,
            args.out,
            args.duration,
            False if args.no_animation else None,
            progress=not args.no_progress,
            force=args.force,
        )
    except (ScenarioError, OwnershipError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except StoppedBeforeFirstStepError as exc:
        print(f"stopped: {exc}", file=sys.stderr)
        return 1
    except InternalError as exc:
        print(f"internal error: {exc} (traceback in {exc.crash_log})", file=sys.stderr)
        return 3
    except Exception as exc:  # a bug outside the run folder (validation, building): the traceback goes to a file
        print(f"internal error: {type(exc).__name__}: {exc} (traceback in {crash_report(exc)})", file=sys.stderr)
        return 3
    for o in outcomes:
        print(summary_text(o))
    for kind in outcomes.skipped:
        print(f"{kind}: not run (the run was stopped before it)")
    return 0 if all(o.result.completed for o in outcomes) and not outcomes.skipped else 1


if __name__ == "__main__":
    sys.exit(main())
