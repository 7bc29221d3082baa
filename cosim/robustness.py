"""The robustness set: ``python -m cosim.robustness [...]`` (``cosim.campaign.robustness``)."""

from cosim.campaign.robustness import main

if __name__ == "__main__":
    raise SystemExit(main())
