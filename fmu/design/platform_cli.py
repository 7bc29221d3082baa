"""``stewart-design PLATFORM.yaml --out DIR``: design, verify and export the controller for a platform file.

Reads and validates the platform file (:mod:`fmu.design.platform`), checks it can hold its top in its sea
(:mod:`fmu.design.feasibility`), designs and verifies the controller (:mod:`fmu.design.platform_design`, cached by
content) and writes DIR (:mod:`fmu.design.export`) under the run folders' rules, from their one home
(:mod:`cosim.execution.ownership`, :mod:`cosim.execution.folder`): a link is followed, the lock ``DIR.lock`` is taken
before anything else, DIR must be new, empty or a previous output of ours (files that no run of ours wrote are named
and refused, or with ``--force`` kept; DIR may not hold the platform file), and the outputs are staged beside DIR and
swapped in whole.

Exit status: 0 written; 1 stopped by SIGINT, SIGTERM or SIGHUP before the outputs were swapped in (DIR unchanged; a
signal during the swap lets it finish); 2 the platform file is invalid, the platform infeasible, no design passes the
verification, DIR is refused or busy, or the outputs could not be written (a message naming the field and the
numbers; DIR unchanged); 3 internal error (one line; the traceback with ``--traceback``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from cosim.execution.stop import install_early

if Path(sys.argv[0]).name == "stewart-design":  # python -m fmu.design: its __main__ installs it
    install_early()  # before the heavy imports: a stop signal from here on is a clean exit 1, never a traceback

import argparse
import time
import traceback

from fmu.design.platform import PlatformError, load_platform

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="stewart-design", description=__doc__.splitlines()[0])
    ap.add_argument("platform", type=Path, help="the platform file (YAML: sections platform, sea, design)")
    ap.add_argument("--out", type=Path, required=True, help="the directory to write (new, empty, or a previous output)")
    ap.add_argument(
        "--force",
        action="store_true",
        help="write into a DIR holding files no run of ours wrote: they are kept (moved into the new DIR, still not ours)",
    )
    ap.add_argument("--grid", type=int, default=5, help="values per uncertain quantity in the loop check (default 5)")
    ap.add_argument("--quiet", action="store_true", help="no progress messages")
    ap.add_argument("--traceback", action="store_true", help="print the traceback of an internal error")
    args = ap.parse_args(argv)
    if args.grid < 2:
        ap.exit(2, f"error: --grid {args.grid}: at least 2 values (both ends of each range)\n")
    t0 = time.perf_counter()

    def progress(message: str) -> None:
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:6.1f} s] {message}", flush=True)

    from cosim.execution.folder import FolderLock, StagedRun
    from cosim.execution.ownership import OwnershipError, check_out_folder, real_folder
    from cosim.execution.stop import RaiseOnStop, Stopped
    from cosim.scenario.schema import ScenarioError
    from fmu.design.export import cached_design, write_outputs

    try:
        with RaiseOnStop() as stop:
            out = real_folder(args.out)
            with FolderLock(out) as lock:
                check_out_folder(args.out, inputs=[args.platform], force=args.force)
                platform = load_platform(args.platform)
                record = cached_design(platform, args.grid, progress)
                with StagedRun(out, lock) as run:
                    written = write_outputs(platform, record, run, progress)
                    stop.hold()  # the swap runs to its end; a signal now is only reported
                    run.commit()
    except Stopped as exc:
        print(f"{exc}: nothing written, --out {args.out} unchanged", file=sys.stderr)
        return 1
    except (PlatformError, OwnershipError, ScenarioError) as exc:  # ScenarioError: the folder is busy or cannot be written
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the staging folder beside DIR cannot be made
        print(f"error: --out {args.out}: cannot write beside it: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, or the FMU's compiler failing: one line, never a traceback unless asked
        if args.traceback:
            traceback.print_exc()
        print(f"internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 3
    if stop.reason is not None:
        print(f"{stop.reason} during the swap: it was finished, --out {args.out} holds the new outputs", file=sys.stderr)
    report = record["gains"]["report"]
    loop = report["loop_check"]
    print(
        f"wrote {len(written)} files into {args.out} in {time.perf_counter() - t0:.1f} s: worst loop case {loop['worst_radius']:.6f} "
        f"(margin {loop['margin']:+.6f}); run it: python cosim/run.py {args.out / 'main.yaml'}"
    )
    print(f"beyond the design sea, at the workspace governor's poses (report.md): {report['governed_poses']['summary']}")
    return 0
