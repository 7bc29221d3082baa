"""A scenario file's text: UTF-8 YAML without duplicate keys (PyYAML would keep the last of two silently), read within
the bounds of ``cosim.scenario.yaml_input`` (its size, its nodes with the aliases expanded, its nesting)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cosim.scenario.schema import ScenarioError
from cosim.scenario.yaml_input import UniqueKeyLoader, read_yaml

__all__ = ["UniqueKeyLoader", "read_mapping"]


def read_mapping(path: Path) -> dict[str, Any]:
    """A scenario file's own mapping: bounded UTF-8 YAML without duplicate keys (ScenarioError naming the file otherwise)."""
    data = read_yaml(path, "scenario file", ScenarioError)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a mapping of scenario fields, got {type(data).__name__}")
    return data
