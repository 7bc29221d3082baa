"""Run a sweep or Monte Carlo campaign: ``python cosim/sweep.py SWEEP.yaml [--out DIR] ...`` (``cosim.campaign.cli``)."""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script path: this checkout's packages first (not an installed copy), cosim/ itself off sys.path
    _here = Path(__file__).resolve().parent
    sys.path[:] = [str(_here.parent), *(p for p in sys.path if Path(p or ".").resolve() != _here)]

from cosim.execution.stop import install_early

if __name__ == "__main__" or Path(sys.argv[0]).name == "stewart-sweep":
    install_early()  # before the heavy imports: a stop signal from here on is a clean exit 1, never a traceback

from cosim.campaign.cli import main

if __name__ == "__main__":
    sys.exit(main())
