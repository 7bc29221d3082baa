"""Reading a YAML input file within bounds: its size, its nodes with every alias expanded, its nesting depth.

Scenario and sweep files are small (a few kB); a file far beyond that is a mistake or an attack (a "billion laughs"
alias bomb is a few hundred bytes that expand to 10^9 nodes, which validation would walk for hours). :func:`read_yaml`
refuses, before anything is built from the file:

- a file larger than :data:`MAX_FILE_BYTES` (only that many bytes plus one are ever read, so a FIFO or ``/dev/zero``
  is refused too);
- a document of more than :data:`MAX_NODES` nodes once every alias is expanded (counted on the composed node graph,
  where an alias is a second reference to the same node, so the count costs one visit per distinct node);
- nesting deeper than :data:`MAX_DEPTH`;
- a mapping with the same key twice (PyYAML would keep the last one silently).

Each refusal is the caller's error class with a message naming the file and the limit.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = ["MAX_DEPTH", "MAX_FILE_BYTES", "MAX_NODES", "UniqueKeyLoader", "read_yaml"]

MAX_FILE_BYTES = 1 * 2**20
"""[B] largest scenario or sweep file read (1 MiB; the project's files are under 10 kB)."""
MAX_NODES = 200_000
"""most YAML nodes (scalars, lists, mappings) a file may hold with its aliases expanded."""
MAX_DEPTH = 100
"""deepest nesting of lists and mappings."""


class UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a mapping with the same key twice (PyYAML keeps the last one silently)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:
                continue  # unhashable key: the base constructor reports it
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, f"found duplicate key {key!r}", key_node.start_mark
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def expanded_size(root: yaml.Node) -> tuple[int, int]:
    """(nodes with every alias expanded, deepest nesting) of a composed document; iterative, one visit per distinct node.

    A recursive document (an alias inside its own anchor) has no finite expansion: its size is reported as unbounded.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            kids = _children(node)
            size[key] = 1 + sum(size[id(k)] for k in kids)
            depth[key] = 1 + max((depth[id(k)] for k in kids), default=0) if kids else 0
            on_path.discard(key)
            continue
        if key in size:
            continue
        if key in on_path:
            return 2**63, 2**63  # a cycle
        on_path.add(key)
        stack.append((node, True))
        stack.extend((k, False) for k in _children(node) if id(k) not in size)
    return size[id(root)], depth[id(root)]


def _read_bounded(path: Path, what: str, error: type[Exception]) -> str:
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        try:
            size = f"{path.stat().st_size / 2**20:.1f} MiB"
        except OSError:
            size = "more than that"
        raise error(
            f"{path}: the {what} is {size}; at most {MAX_FILE_BYTES / 2**20:.0f} MiB is read (cosim.scenario.yaml_input.MAX_FILE_BYTES)"
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a UTF-8 text file (byte {exc.start}: {raw[exc.start : exc.start + 1]!r})") from None


def read_yaml(path: str | Path, what: str, error: type[Exception]) -> Any:
    """The content of a YAML file within the module's limits; any problem raises ``error`` naming the file (``what``: 'scenario file')."""
    path = Path(path)
    text = _read_bounded(path, what, error)
    loader = UniqueKeyLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        nodes, depth = expanded_size(node)
        if nodes > MAX_NODES:
            shown = "unbounded (an alias inside its own anchor)" if nodes >= 2**63 else f"{nodes:.3g}"
            raise error(
                f"{path}: the {what} has {shown} YAML nodes with its aliases expanded; at most {MAX_NODES} "
                "(cosim.scenario.yaml_input.MAX_NODES)"
            )
        if depth > MAX_DEPTH:
            raise error(f"{path}: the {what} nests {depth} levels deep; at most {MAX_DEPTH} (cosim.scenario.yaml_input.MAX_DEPTH)")
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from None
    except RecursionError:
        raise error(f"{path}: the {what} nests too deeply to read; at most {MAX_DEPTH} levels") from None
    finally:
        loader.dispose()
