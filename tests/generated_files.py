"""A committed generated file (urdf/stewart.urdf, urdf/stewart.xml) compared with what its generator writes now."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

_NUMBER = re.compile(r"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")


def assert_committed_is_generated(committed: Path, generated: str, command: str) -> None:
    """Same text around the numbers, and the same numbers to 1e-12 (their last digits follow the machine's libm)."""
    text = committed.read_text()
    stale = f"{committed.parent.name}/{committed.name} is stale: run `{command}`"
    assert _NUMBER.sub("#", text) == _NUMBER.sub("#", generated), stale
    a = np.array([float(x) for x in _NUMBER.findall(text)])
    b = np.array([float(x) for x in _NUMBER.findall(generated)])
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15, err_msg=stale)
