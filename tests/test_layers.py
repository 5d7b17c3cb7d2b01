"""The project's layers, read from its imports: one-way, and no import loops.

Three layers (docs/architecture.md): the physics and control packages
``bicycle`` and ``rider`` (``fmu_src/bicycle``, ``fmu_src/rider``), the FMI
layer ``bicycle_fmi`` (``fmu_src/fmi``) and the master ``cosim``.  A module
may import from its own layer and the layers below it, never from above; no
chain of imports, lazy ones (inside functions) included, leads back to where
it started.  Imports under ``if TYPE_CHECKING:`` never run and are left out.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# package name -> its folder
PACKAGES = {"bicycle": ROOT / "fmu_src" / "bicycle", "rider": ROOT / "fmu_src" / "rider",
            "bicycle_fmi": ROOT / "fmu_src" / "fmi", "cosim": ROOT / "cosim"}
# package -> its layer (higher layers may import lower ones)
LAYER = {"bicycle": 0, "rider": 0, "bicycle_fmi": 1, "cosim": 2}


def modules(packages: dict[str, Path]) -> dict[str, Path]:
    """Module name -> file, for every module of ``packages``."""
    found = {}
    for package, folder in packages.items():
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join((package, *parts))] = path
    return found


def _type_checking_only(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> bool:
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            return True
    return False


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules that module ``name`` (file ``path``) imports, anywhere in its code."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Import | ast.ImportFrom) or _type_checking_only(node, parents):
            continue
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        else:
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
        for target in targets:
            while target and target not in known and "." in target:
                target = target.rpartition(".")[0]
            if target in known and target != name:
                found.add(target)
    return found


def graph(packages: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    files = modules(packages)
    return {name: imports(name, path, set(files)) for name, path in files.items()}


def upward(edges: dict[str, set[str]]) -> list[str]:
    """Imports from a lower layer into a higher one, as ``a -> b``."""
    def layer(module: str) -> int:
        return LAYER[module.split(".")[0]]
    return sorted(f"{a} -> {b}" for a, targets in edges.items() for b in targets if layer(b) > layer(a))


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The import loops: the strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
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
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


@pytest.fixture(scope="module")
def edges() -> dict[str, set[str]]:
    return graph(PACKAGES)


def test_every_layer_is_read(edges):
    assert {m.split(".")[0] for m in edges} == set(PACKAGES)
    assert "bicycle_fmi.builder" in edges["cosim.system.dist"]  # cosim builds the FMUs through the builder
    assert "bicycle.parameters" in edges["bicycle.measured"]


def test_no_import_goes_up_a_layer(edges):
    assert upward(edges) == []


def test_no_import_loops(edges):
    assert cycles(edges) == []


def test_the_checks_find_a_loop_and_an_upward_import(tmp_path):
    """The two checks on a made-up project: a lazy import closing a loop, and physics importing the master."""
    (tmp_path / "bicycle").mkdir()
    (tmp_path / "cosim").mkdir()
    (tmp_path / "bicycle" / "__init__.py").write_text("")
    (tmp_path / "bicycle" / "a.py").write_text("from .b import f\n")
    (tmp_path / "bicycle" / "b.py").write_text("def f():\n    from bicycle import a\n    import cosim.run\n")
    (tmp_path / "bicycle" / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                               "    import cosim.run\n")
    (tmp_path / "cosim" / "__init__.py").write_text("")
    (tmp_path / "cosim" / "run.py").write_text("import json\n")
    made_up = graph({"bicycle": tmp_path / "bicycle", "cosim": tmp_path / "cosim"})
    assert cycles(made_up) == [["bicycle.a", "bicycle.b"]]
    assert upward(made_up) == ["bicycle.b -> cosim.run"]
