"""The tree's layers: every import inside ncs/ points down, and no module imports itself in a circle.

Imports are read from the source with ast, every one of them: top-level, inside functions (lazy)
and under TYPE_CHECKING, since a lazy import that points up knots the layers just the same.
"""

from __future__ import annotations

import ast
import re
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
    ("ncs.plot",),  # matplotlib figures of what record/ reads and verdict/ summarises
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


# --- the map: the README's tree and docs/architecture.md's table drawn from the files -------------

def _packages() -> set[str]:
    """Every package folder of ncs/, as `ncs/x/`."""
    return {f"{p.parent.relative_to(ROOT).as_posix()}/" for p in PACKAGE.rglob("__init__.py") if p.parent != PACKAGE}


def _module_files() -> set[str]:
    """Every module file of ncs/ but a folder's own __init__.py (the folder names it)."""
    return {p.relative_to(ROOT).as_posix() for p in PACKAGE.rglob("*.py")
            if p.name != "__init__.py" or p.parent == PACKAGE}


def _readme_tree(text: str) -> set[str]:
    """The ncs/ folders the README's tree (the text block under "## The tree") names."""
    block = text.split("## The tree", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    return set(re.findall(r"\b(ncs/[\w/]+/)", block))


def _table_files(text: str) -> set[str]:
    """The ncs/ module files docs/architecture.md's "Where each piece lives" names: a row's first cell
    gives its paths (`ncs/x.py`, `ncs/x/`); a bare `y.py` in its second cell lives in the row's
    folder (the one folder of the row that holds it, or the row's first folder when none does)."""
    table = text.split("## Where each piece lives", 1)[1].lstrip("\n").split("\n\n", 1)[0]
    named: set[str] = set()
    for row in table.splitlines()[2:]:
        cells = row.split(" | ")
        paths = re.findall(r"`(ncs/[\w./]*)`", cells[0])
        if not paths:
            continue  # a row of the repository's other folders (tools/, docs/)
        folders = [p for p in paths if p.endswith("/")] or ["ncs/"]
        named |= {p for p in paths if p.endswith(".py")}
        for name in re.findall(r"`([\w/]+\.py)`", " | ".join(cells[1:])):
            if name.startswith("ncs/"):
                named.add(name)
                continue
            homes = [f + name for f in folders if (ROOT / f / name).is_file()]
            named.add(homes[0] if homes else folders[0] + name)
    return named


def test_the_readme_tree_names_every_package_folder() -> None:
    named = _readme_tree((ROOT / "README.md").read_text())
    assert {"missing": sorted(_packages() - named), "gone": sorted(named - _packages())} == \
        {"missing": [], "gone": []}


def test_the_architecture_table_names_every_module_file() -> None:
    named = _table_files((ROOT / "docs" / "architecture.md").read_text())
    assert {"missing": sorted(_module_files() - named), "gone": sorted(named - _module_files())} == \
        {"missing": [], "gone": []}


def test_the_table_reader_sees_a_missing_and_a_gone_file() -> None:
    table = ("## Where each piece lives\n\n| path | what |\n|---|---|\n"
             "| `ncs/numeric/` | `exact.py`, `nowhere.py` |\n| `ncs/paper.py` | numbers |\n\nafter\n")
    assert _table_files(table) == {"ncs/numeric/exact.py", "ncs/numeric/nowhere.py", "ncs/paper.py"}
