"""``stewart-design PLATFORM.yaml --out DIR`` (also ``python -m fmu.design``): :func:`fmu.design.platform_cli.main`."""

import sys

from fmu.design.platform_cli import main

if __name__ == "__main__":
    sys.exit(main())
