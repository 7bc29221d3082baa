"""The end-to-end benchmark: ``python -m cosim.bench [...]`` (``cosim.tools.bench``)."""

from cosim.tools.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
