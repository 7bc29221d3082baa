"""Run a sweep or Monte Carlo campaign: ``python cosim/sweep.py SWEEP.yaml [--out DIR] ...`` (``cosim.campaign.cli``)."""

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

from cosim.campaign.cli import main

if __name__ == "__main__":
    sys.exit(main())
