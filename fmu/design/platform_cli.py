"""``stewart-design PLATFORM.yaml --out DIR``: design, verify and export the controller for a platform file.

Reads and validates the platform file (:mod:`fmu.design.platform`), checks it can hold its top in its sea
(:mod:`fmu.design.feasibility`), designs and verifies the controller (:mod:`fmu.design.platform_design`, cached by
content) and writes DIR (:mod:`fmu.design.export`). Exit status: 0 written; 2 the platform file is invalid, the
platform infeasible, no design passes the verification, DIR holds files the tool did not write, or the outputs could
not be written (a message naming the field and the numbers; DIR unchanged, or after a failed write still the tool's
own); 3 internal error (one line; the traceback with ``--traceback``).
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

from fmu.design.platform import PlatformError, load_platform

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="stewart-design", description=__doc__.splitlines()[0])
    ap.add_argument("platform", type=Path, help="the platform file (YAML: sections platform, sea, design)")
    ap.add_argument("--out", type=Path, required=True, help="the directory to write (new, empty, or a previous output)")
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

    from cosim.execution.folder import FolderLock
    from cosim.execution.ownership import OwnershipError, real_folder
    from cosim.scenario.schema import ScenarioError
    from fmu.design.export import cached_design, check_out_dir, write_outputs

    try:
        # the run folders' rules (cosim.execution.ownership, .folder): a symbolic link is followed (its target is
        # written, the link stays), the sibling <out>.lock is taken before anything else (a second stewart-design or
        # a run into the same folder is refused at once, naming the holder; removed again)
        out = real_folder(args.out)
        with FolderLock(out):
            platform = load_platform(args.platform)
            check_out_dir(out)
            record = cached_design(platform, args.grid, progress)
            written = write_outputs(platform, record, out, progress)
    except (PlatformError, OwnershipError, ScenarioError) as exc:  # ScenarioError: the folder is busy
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, or the FMU's compiler failing: one line, never a traceback unless asked
        if args.traceback:
            traceback.print_exc()
        print(f"internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 3
    loop = record["gains"]["report"]["loop_check"]
    print(
        f"wrote {len(written)} files into {args.out} in {time.perf_counter() - t0:.1f} s: worst loop case {loop['worst_radius']:.6f} "
        f"(margin {loop['margin']:+.6f}); run it: python cosim/run.py {args.out / 'main.yaml'}"
    )
    return 0
