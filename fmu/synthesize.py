"""``python -m fmu.synthesize``: the controller-design CLI, :func:`fmu.design.cli.main` (flags there)."""

import sys

from fmu.design.cli import main

if __name__ == "__main__":
    sys.exit(main())
