"""The tree's layers: every import inside ncs/ points down, and no module imports itself in a circle.

Imports are read from the source with ast, every one of them: top-level, inside functions (lazy)
and under TYPE_CHECKING, since a lazy import that points up knots the layers just the same.
"""

from __future__ import annotations

import ast
from pathlib import Path

from support import ROOT

PACKAGE = ROOT / "ncs"
# bottom to top; a module may import from its own layer or any layer below
LAYERS = (
    ("ncs.version", "ncs.errors", "ncs.files", "ncs.numeric", "ncs.shipped", "ncs.paper", "ncs.plugins"),
    ("ncs.scenario",),
    ("ncs.scheme",),
    ("ncs.network",),  # shared networks: pure models over the tick grid, the bounds, the gamma fixed point
    ("ncs.plants",),
    ("ncs.roles",),
    ("ncs.verdict",),  # the guarantee table, the monitor, the checks and the typed results
    ("ncs.record", "ncs.transport"),
    ("ncs.runtime",),
    ("ncs.studies",),
    ("ncs", "ncs.api"),  # the Python interface: `ncs` declares the names of ncs.api and the typed results
    ("ncs.cli", "ncs.__main__"),
)


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    base = ROOT.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def _imports(path: Path) -> set[str]:
    """The ncs modules `path` imports; `from ncs.x import y` counts ncs.x.y when y is a module."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "ncs"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "ncs":
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if _is_module(sub) else node.module)
    return found


def _graph() -> dict[str, set[str]]:
    return {_module_name(p): _imports(p) - {_module_name(p)} for p in PACKAGE.rglob("*.py")}


def _layer(module: str) -> int:
    best = max(((i, len(prefix)) for i, layer in enumerate(LAYERS) for prefix in layer
                if module == prefix or module.startswith(prefix + ".")), key=lambda t: t[1])
    return best[0]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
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


def test_no_import_cycles_inside_ncs_lazy_imports_included() -> None:
    assert _cycles(_graph()) == []


def test_every_import_points_down_the_layers() -> None:
    upward = [f"{m} (layer {_layer(m)}) imports {i} (layer {_layer(i)})"
              for m, imports in sorted(_graph().items()) for i in sorted(imports) if _layer(i) > _layer(m)]
    assert upward == []


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
