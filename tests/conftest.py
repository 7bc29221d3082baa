"""Fixtures shared by the test modules: the controller FMU (built once per run), the FMU's home inputs, random rotations."""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from controller_fmu import BuiltFmu, build_test_fmu

from model import signals


@pytest.fixture(scope="session")
def built_fmu(tmp_path_factory: pytest.TempPathFactory) -> BuiltFmu:
    """The FMU for the default parameters and the committed synthesis (``fmu/gains.json``), built once per test run."""
    return build_test_fmu(tmp_path_factory.mktemp("fmu"))


@pytest.fixture
def home_inputs(built_fmu: BuiltFmu) -> dict[str, np.ndarray]:
    """The FMU inputs' start values by group name (top at home, base at the origin, reference = home); a fresh dict per test."""
    return signals.home_inputs(built_fmu.params).groups()


def random_rotation(rng: np.random.Generator, max_angle: float) -> np.ndarray:
    """A unit quaternion (scalar first) about a random axis by an angle uniform in [-max_angle, max_angle]."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(-max_angle, max_angle)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


@pytest.fixture(name="random_rotation")
def random_rotation_fixture() -> Callable[[np.random.Generator, float], np.ndarray]:
    """:func:`random_rotation`, for tests that draw rotations from their own seeded generator."""
    return random_rotation


@pytest.fixture(scope="session")
def built_fmu3(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(.fmu, extracted folder) of the FMI 3.0 variant for the default parameters, built once per test run."""
    from fmu.build import build_fmu

    root = tmp_path_factory.mktemp("fmu3")
    path = build_fmu(out=root / "StewartController3.fmu", fmi_version=3)
    with zipfile.ZipFile(path) as zf:
        zf.extractall(root / "extracted")
    return path, root / "extracted"
