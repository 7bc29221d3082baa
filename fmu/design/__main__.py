"""``stewart-design PLATFORM.yaml --out DIR`` (also ``python -m fmu.design``): :func:`fmu.design.platform_cli.main`."""

import sys

from cosim.execution.stop import install_early

install_early()  # before the heavy imports: a stop signal from here on is a clean exit 1, never a traceback

from fmu.design.platform_cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
