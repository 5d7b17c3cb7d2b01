"""The project's layers, read from its imports: one-way, and no import loops; the master's groups too.

Three layers (docs/architecture.md): the physics and control packages
``bicycle`` and ``rider`` (``fmu_src/bicycle``, ``fmu_src/rider``), the FMI
layer ``bicycle_fmi`` (``fmu_src/fmi``) and the master ``cosim``; below them
all, the kernels' helper ``native_kernels`` (``fmu_src/native_kernels``).  A module
may import from its own layer and the layers below it, never from above; no
chain of imports, lazy ones (inside functions) included, leads back to where
it started.  Imports under ``if TYPE_CHECKING:`` never run and are left out
of the loops.

Inside ``cosim``, the groups (:data:`GROUPS`, lowest first): a module imports
only its own group and the groups below it, type-only imports included (they
name what the code depends on); ``results`` and ``pictures`` take from the
engine only the result type and the columns (:data:`ENGINE_FOR_FILES`).  And no
private name (one leading underscore) is used outside the file that defines
it (:func:`private_uses`).  A module whose own name starts with an underscore
(``cosim._safe_path``) is private to its package: every module of ``cosim``
may import it; the names in it are public or private as anywhere else.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# package name -> its folder
PACKAGES = {"bicycle": ROOT / "fmu_src" / "bicycle", "rider": ROOT / "fmu_src" / "rider",
            "bicycle_fmi": ROOT / "fmu_src" / "fmi", "cosim": ROOT / "cosim",
            "native_kernels": ROOT / "fmu_src" / "native_kernels"}
# package -> its layer (higher layers may import lower ones); native_kernels (compiling and loading the
# kernels, standard library only) is below the packages that have a kernel
LAYER = {"native_kernels": -1, "bicycle": 0, "rider": 0, "bicycle_fmi": 1, "cosim": 2}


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


def imports(name: str, path: Path, known: set[str], typing: bool = False) -> set[str]:
    """The project modules that module ``name`` (file ``path``) imports, anywhere in its code.

    ``typing``: the imports under ``if TYPE_CHECKING:`` too.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"))
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Import | ast.ImportFrom) or (
                not typing and _type_checking_only(node, parents)):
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


def graph(packages: dict[str, Path], typing: bool = False) -> dict[str, set[str]]:
    """Module -> the project modules it imports (``typing``: type-only imports too)."""
    files = modules(packages)
    return {name: imports(name, path, set(files), typing) for name, path in files.items()}


# the master's groups, lowest first (docs/architecture.md); "common" is used by all, "top" the command
# line and the one-scenario run
GROUPS = ("common", "fmi", "system", "engine", "results", "pictures", "sweep", "top")
COMMON = {"cosim.errors", "cosim.workdir", "cosim._safe_path"}
TOP = {"cosim", "cosim.__main__", "cosim.cli", "cosim.run"}
ENGINE_FOR_FILES = {"cosim.engine.result", "cosim.engine.columns"}  # what results/ and pictures/ take


def group(module: str) -> str | None:
    """The group of a module of ``cosim`` (None: in none)."""
    if module in COMMON:
        return "common"
    if module in TOP:
        return "top"
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in GROUPS[1:-1] else None


def group_problems(edges: dict[str, set[str]]) -> list[str]:
    """Modules of ``cosim`` in no group, imports from a higher group, and of the engine beyond its result."""
    def ours(module: str) -> bool:
        return module.split(".")[0] == "cosim"

    problems = [f"{m}: in no group" for m in sorted(edges) if ours(m) and group(m) is None]
    for a, targets in sorted(edges.items()):
        if not ours(a) or group(a) is None:
            continue
        for b in sorted(t for t in targets if ours(t) and group(t) is not None):
            if GROUPS.index(group(b)) > GROUPS.index(group(a)):
                problems.append(f"{a} -> {b}")
            elif group(a) in ("results", "pictures") and group(b) == "engine" and b not in ENGINE_FOR_FILES:
                problems.append(f"{a} -> {b}: results and pictures take only the engine's result and columns")
    return problems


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


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _defined(tree: ast.AST) -> set[str]:
    """The private names a file defines: functions, classes, module and class names, attributes it sets."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            found.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            found.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            found.add(node.attr)
    return {name for name in found if _private(name)}


def private_uses(files: dict[str, Path]) -> list[str]:
    """Private names used outside the file that defines them, as ``file:line: how``.

    Three ways: imported by name (``from .report import _numbers``); read off anything but
    ``self`` and ``cls`` (``plots._DRAW``, ``exchange._check(...)``) where the name is defined in another
    file of ``files`` and not in this one (a private name of another package, fmpy's ``dll._name``, is
    that package's affair).
    """
    trees = {name: ast.parse(path.read_text(encoding="utf-8")) for name, path in files.items()}
    defined = {name: _defined(tree) for name, tree in trees.items()}
    everywhere = set().union(*defined.values())
    found = []
    for name, tree in trees.items():
        where = files[name].relative_to(ROOT) if files[name].is_relative_to(ROOT) else files[name]
        package = name if files[name].name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")
                    base = ".".join([*anchor[:len(anchor) - node.level + 1], *([base] if base else [])])
                if base.split(".")[0] in {m.split(".")[0] for m in files}:
                    found += [f"{where}:{node.lineno}: {alias.name} imported from {base}" for alias in node.names
                              if _private(alias.name) and f"{base}.{alias.name}" not in files]
            elif (isinstance(node, ast.Attribute) and _private(node.attr) and node.attr in everywhere
                  and node.attr not in defined[name]
                  and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                found.append(f"{where}:{node.lineno}: {ast.unparse(node)}")
    return sorted(found)


@pytest.fixture(scope="module")
def edges() -> dict[str, set[str]]:
    return graph(PACKAGES)


def test_every_layer_is_read(edges):
    assert {m.split(".")[0] for m in edges} == set(PACKAGES)
    assert "bicycle_fmi.builder" in edges["cosim.system.dist"]  # cosim builds the FMUs through the builder
    assert "bicycle.parameters" in edges["bicycle.measured"]
    assert "native_kernels" in edges["cosim.engine.native"] and "native_kernels" in edges["bicycle.native._kernels"]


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



@pytest.fixture(scope="module")
def typed_edges() -> dict[str, set[str]]:
    return graph({"cosim": PACKAGES["cosim"]}, typing=True)


def test_every_module_of_the_master_is_in_a_group_and_imports_only_its_own_and_those_below(typed_edges):
    assert {group(m) for m in typed_edges} == set(GROUPS)
    assert "cosim.engine.result" in typed_edges["cosim.pictures.ride_page"]  # its result type
    assert group_problems(typed_edges) == []


def test_no_private_name_is_used_outside_its_file():
    assert private_uses(modules({"cosim": PACKAGES["cosim"]})) == []


def test_every_group_of_the_master_has_tests_named_after_it():
    for name in GROUPS[1:-1]:
        assert sorted(Path(__file__).parent.glob(f"test_{name}*.py")), name


def test_the_group_and_private_name_checks_find_what_is_wrong_in_a_made_up_master(tmp_path):
    """On a made-up cosim: an import up a group, a picture taking the master, a module in no group, a
    type-only import up a group, and three private names used outside their files; the rest allowed."""
    files = {
        "__init__.py": "",
        "errors.py": "class CosimError(Exception):\n    pass\n_HIDDEN = 1\n",
        "_safe_path.py": "def without_current_folder():\n    pass\n",
        "stray.py": "from cosim._safe_path import without_current_folder\n",
        "fmi/__init__.py": "",
        "fmi/fmu.py": ("from cosim.engine import master\n\nclass Exchange:\n    def _check(self):\n"
                       "        return self._seen\n\n    def check(self):\n        return self._check()\n"),
        "engine/__init__.py": "",
        "engine/result.py": "from cosim.errors import CosimError\n\nclass RunResult:\n    pass\n",
        "engine/master.py": ("from cosim.errors import _HIDDEN\nfrom cosim.fmi.fmu import Exchange\n\n"
                             "def run(exchange: Exchange):\n    return exchange._check(), _HIDDEN\n"),
        "pictures/__init__.py": "",
        "pictures/plots.py": ("from typing import TYPE_CHECKING\nfrom cosim.engine.master import run\n"
                              "from cosim.engine.result import RunResult\nif TYPE_CHECKING:\n"
                              "    from cosim.sweep.page import Page\n_DRAW = {}\n"),
        "pictures/painter.py": "from . import plots\n\ndef draw():\n    return plots._DRAW\n",
        "sweep/__init__.py": "",
        "sweep/page.py": "from cosim.pictures import plots\n\nclass Page:\n    pass\n",
    }
    for name, text in files.items():
        (tmp_path / "cosim" / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "cosim" / name).write_text(text)
    made_up = {"cosim": tmp_path / "cosim"}
    assert group_problems(graph(made_up, typing=True)) == [
        "cosim.stray: in no group",
        "cosim.fmi.fmu -> cosim.engine.master",
        "cosim.pictures.plots -> cosim.engine.master: results and pictures take only the engine's result "
        "and columns",
        "cosim.pictures.plots -> cosim.sweep.page"]
    top = tmp_path / "cosim"
    assert private_uses(modules(made_up)) == [
        f"{top / 'engine/master.py'}:1: _HIDDEN imported from cosim.errors",
        f"{top / 'engine/master.py'}:5: exchange._check",
        f"{top / 'pictures/painter.py'}:4: plots._DRAW"]
