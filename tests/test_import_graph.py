"""STYLE: modules import along the data's path, never in a circle, and a function-local import
that hides a circle is still one. Read from the source, so a lazy import counts too."""

from __future__ import annotations

import ast
from pathlib import Path

import proxexp

PACKAGE = Path(proxexp.__file__).parent


def import_graph() -> dict[str, set[str]]:
    """Module -> the proxexp modules it imports anywhere in its body."""
    files = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        files[name] = path
    graph: dict[str, set[str]] = {name: set() for name in files}
    for name, path in files.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            graph[name] |= {t for t in targets if t in files and t != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as ``[a, b, ..., a]``, or None."""
    done: set[str] = set()
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        if node in path:
            return path[path.index(node) :] + [node]
        if node in done:
            return None
        path.append(node)
        for nxt in sorted(graph[node]):
            if (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        done.add(node)
        return None

    for start in sorted(graph):
        if (cycle := visit(start)) is not None:
            return cycle
    return None


def test_the_graph_sees_what_analysis_imports():
    graph = import_graph()
    assert "proxexp.analysis.dataset" in graph["proxexp.analysis.grouping"]
    assert "proxexp.analysis.grouping" in graph["proxexp.analysis.loading"]


def test_find_cycle_finds_a_lazy_circle():
    assert find_cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_proxexp_module_imports_itself_through_others():
    assert find_cycle(import_graph()) is None
