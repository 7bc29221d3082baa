"""The code's structure, checked on the source (an AST walk, nothing imported): no private name imported across modules,
no import cycle among the project's modules even through function-local imports, cosim/'s packages in their layers,
no source file over 400 lines in model/, fmu/ and cosim/.

An import under ``if TYPE_CHECKING:`` is never executed, so it makes no cycle; it still counts for the layers (a type
from a later layer is a dependency on it all the same)."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("model", "fmu", "cosim")
MAX_LINES = 400
SOURCE_SUFFIXES = (".py", ".c", ".h", ".cpp", ".hpp")
PENDING_SPLIT: dict[str, str] = {}
"""Files still over the limit, each with the split it is waiting for (the entry goes with the split)."""

# cosim/'s layers, first to last (cosim/__init__.py's docstring): a module may import from its own layer and those before it
COSIM_LAYERS = (
    ("cosim.input_noise", "cosim.realism", "cosim.master"),
    ("cosim.fmu_check", "cosim.fmu_log", "cosim.fmu_unpacked", "cosim.fmu_controller"),
    ("cosim.run_record", "cosim.recorder", "cosim.compiled_loop"),
    ("cosim.scenario",),
    ("cosim.metrics",),
    ("cosim.report",),
    ("cosim.execution",),
    ("cosim.campaign",),
    ("cosim.tools",),
    ("cosim.run", "cosim.sweep", "cosim.bench", "cosim.robustness"),
)


@dataclass(frozen=True)
class Import:
    """One imported name: ``module`` (absolute) and, for ``from module import name``, ``name``; ``line`` in ``source``;
    ``typing_only``: under ``if TYPE_CHECKING:``; ``alias``: the name it is bound to in ``source``."""

    source: str
    module: str
    name: str | None
    line: int
    typing_only: bool
    alias: str


def _module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _project_files(suffixes: tuple[str, ...]) -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (REPO / pkg).rglob("*") if p.suffix in suffixes and "__pycache__" not in p.parts)


MODULES = {_module_name(p): p for p in _project_files((".py",))}


def _absolute(source: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    is_package = MODULES[source].name == "__init__.py"
    base = source.split(".")[: len(source.split(".")) - node.level + (1 if is_package else 0)]
    return ".".join([*base, *([node.module] if node.module else [])])


def _tree(source: str) -> ast.Module:
    return ast.parse(MODULES[source].read_text(), filename=str(MODULES[source]))


def _is_type_checking(node: ast.AST) -> bool:
    test = node.test if isinstance(node, ast.If) else None
    return isinstance(test, ast.Name | ast.Attribute) and (getattr(test, "id", None) or getattr(test, "attr", None)) == "TYPE_CHECKING"


def _imports(source: str) -> Iterator[Import]:
    """Every import statement of a module, at any depth (function-local, inside ``if TYPE_CHECKING`` too)."""
    stack: list[tuple[ast.AST, bool]] = [(_tree(source), False)]
    while stack:
        node, typing_only = stack.pop()
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield Import(source, alias.name, None, node.lineno, typing_only, alias.asname or alias.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            module = _absolute(source, node)
            for alias in node.names:
                yield Import(source, module, alias.name, node.lineno, typing_only, alias.asname or alias.name)
        body = node.body if _is_type_checking(node) else []  # type: ignore[attr-defined]
        stack.extend((child, typing_only or any(child is b for b in body)) for child in ast.iter_child_nodes(node))


def _target(imp: Import) -> str | None:
    """The project module an import loads (``from pkg import mod`` is the module ``pkg.mod``), or None if not ours."""
    if imp.name is not None and f"{imp.module}.{imp.name}" in MODULES:
        return f"{imp.module}.{imp.name}"
    return imp.module if imp.module in MODULES else None


def _graph(runtime_only: bool) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for m in MODULES:
        for imp in _imports(m):
            target = _target(imp)
            if target is not None and target != m and not (runtime_only and imp.typing_only):
                graph[m].add(target)
    return graph


def _dotted(node: ast.expr) -> list[str] | None:
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Attribute):
        head = _dotted(node.value)
        return None if head is None else [*head, node.attr]
    return None


def _private_attributes(source: str) -> Iterator[str]:
    """``module._name`` where ``module`` is a project module reached through a name ``source`` imports (the private name
    used without importing it)."""
    bound = {}
    for imp in _imports(source):
        if imp.name is None:  # import a.b.c binds a; import a.b as m binds m to a.b
            bound[imp.alias] = imp.module if imp.alias != imp.module.split(".")[0] else imp.alias
        elif f"{imp.module}.{imp.name}" in MODULES:
            bound[imp.alias] = f"{imp.module}.{imp.name}"
    for node in ast.walk(_tree(source)):
        if not (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")):
            continue
        path = _dotted(node.value)
        if path is not None and path[0] in bound and ".".join([bound[path[0]], *path[1:]]) in MODULES:
            yield f"{MODULES[source].relative_to(REPO)}:{node.lineno}: {'.'.join(path)}.{node.attr}"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def _layer(module: str) -> int | None:
    for i, layer in enumerate(COSIM_LAYERS):
        if any(module == head or module.startswith(head + ".") for head in layer):
            return i
    return None


def test_the_walk_sees_the_project() -> None:
    """The checks below see every package and function-local imports (a walk that found nothing would pass them all)."""
    assert {"cosim.master", "cosim.execution.runner", "fmu.build", "model.parameters"} <= set(MODULES)
    local = [i for i in _imports("cosim.execution.prepare") if i.module == "model.rigid"]
    assert local, "the rigid plant's function-local import in cosim/execution/prepare.py"
    typing = [i for i in _imports("cosim.execution.terminal") if i.module == "cosim.execution.runner"]
    assert typing and all(i.typing_only for i in typing), "cosim/execution/terminal.py's import under TYPE_CHECKING"
    assert not any(i.typing_only for i in _imports("cosim.execution.runner"))
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_private_name_is_imported_across_modules() -> None:
    offences = [
        f"{MODULES[i.source].relative_to(REPO)}:{i.line}: from {i.module} import {i.name}"
        for m in MODULES
        for i in _imports(m)
        if i.name is not None and i.name.startswith("_") and not i.name.startswith("__") and _target(i) is not None
    ]
    offences += [hit for m in MODULES for hit in _private_attributes(m)]
    assert not offences, "private names imported from another module:\n" + "\n".join(offences)


def test_no_import_cycle_even_through_function_local_imports() -> None:
    cycles = _cycles(_graph(runtime_only=True))
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_cosim_packages_depend_only_on_the_layers_before_them() -> None:
    graph = _graph(runtime_only=False)
    unlayered = sorted(m for m in graph if m.startswith("cosim.") and _layer(m) is None)
    assert not unlayered, f"cosim modules in no layer of COSIM_LAYERS: {unlayered}"
    upward = [
        f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
        for m in sorted(graph)
        for t in sorted(graph[m])
        if _layer(m) is not None and _layer(t) is not None and _layer(t) > _layer(m)  # type: ignore[operator]
    ]
    assert not upward, "imports against cosim/'s layers:\n" + "\n".join(upward)


@pytest.mark.parametrize("package", PACKAGES)
def test_no_source_file_over_400_lines(package: str) -> None:
    long = [
        f"{p.relative_to(REPO)}: {n} lines"
        for p in _project_files(SOURCE_SUFFIXES)
        if p.relative_to(REPO).parts[0] == package
        and (n := len(p.read_text(errors="replace").splitlines())) > MAX_LINES
        and p.relative_to(REPO).as_posix() not in PENDING_SPLIT
    ]
    assert not long, f"files over {MAX_LINES} lines in {package}/ (split them into modules of one concept):\n" + "\n".join(long)
