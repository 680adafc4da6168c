"""The package's shape, checked: no import cycles, and the three parts depend
on each other only in one direction.

Read from the source with :mod:`ast` (nothing is imported), so a cycle hidden
inside a function body counts too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "context_discovery"
SOURCE = Path(__file__).resolve().parents[1] / "python" / PACKAGE

#: Which part may import which (a part is the first component below the
#: package; a top-level module is a part of its own). Leaves import no part.
LEAVES = {"errors", "validation", "files", "memory", "_native"}
ALLOWED: dict[str, set[str]] = {
    "learning": LEAVES,
    "worlds": LEAVES,
    # the fitted model in an agent's loop: joins the library and the worlds
    "agents": LEAVES | {"learning", "worlds"},
    "reproduction": LEAVES | {"learning", "worlds"},
    "cli": LEAVES | {"learning", "worlds", "reproduction"},
    "__main__": {"cli"},
    "__init__": LEAVES | {"learning", "worlds", "reproduction", "cli"},
}



def _module_name(path: Path) -> str:
    rel = path.relative_to(SOURCE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    """Every module of the package; the compiled core by its stub."""
    found = {_module_name(p): p for p in sorted(SOURCE.rglob("*.py"))}
    found[f"{PACKAGE}._native"] = SOURCE / "_native.pyi"
    return found


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that ``name`` imports, anywhere in its body."""
    is_package = path.name == "__init__.py"
    base = name.split(".") if is_package else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                root = base[: len(base) - node.level + 1]
                prefix = ".".join(root + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            # "from X import y" imports X.y when that is a module, else X
            targets = [f"{prefix}.{a.name}" if f"{prefix}.{a.name}" in known else prefix
                       for a in node.names]
        else:
            continue
        found.update(t for t in targets if t in known and t != name)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    known = set(modules)
    return {name: _imports(name, path, known) for name, path in modules.items()}


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_checker_sees_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    assert _cycles(_graph()) == []


@pytest.mark.parametrize("module", sorted(_modules()))
def test_parts_depend_in_one_direction(module):
    part = _part(module)
    allowed = ALLOWED.get(part, LEAVES) | {part}
    if part in LEAVES:
        allowed = {part, "_native"} | ({"errors"} if part != "errors" else set())
    wrong = sorted(m for m in _graph()[module] if _part(m) not in allowed)
    assert wrong == [], f"{module} ({part}) must not import {wrong}"
