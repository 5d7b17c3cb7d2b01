"""The C front's files, read from their object code: no two call each other, and front.h's map says so.

Each file of ``fmu_src/fmi/front`` (and the generated ``front_model.c``) is
compiled alone with the front's own flags (``bicycle_fmi.builder.front``);
``nm`` gives the functions each defines and the symbols it leaves undefined,
so file A calls file B where A leaves undefined a function B defines (data,
such as the C API table ``python``, is not a call).  The checks are shown to
fail on a made-up pair of files that call each other and on a map that
leaves a call out.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from bicycle_fmi.builder import front

MODEL = b"""<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{0}" generationTool="t">
  <CoSimulation modelIdentifier="M"/>
  <LogCategories><Category name="logAll"/></LogCategories>
  <ModelVariables><ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1" dependencies=""/></Outputs></ModelStructure>
</fmiModelDescription>
"""

pytestmark = pytest.mark.skipif(shutil.which("nm") is None, reason="no nm (binutils)")


@pytest.fixture(scope="module", autouse=True)
def compiler() -> str:
    try:
        return front.compiler()
    except front.FrontBuildError as err:
        pytest.skip(str(err))


def symbols(objects: dict[str, Path]) -> dict[str, tuple[set[str], set[str]]]:
    """File -> (the functions it defines, the symbols it leaves undefined), by ``nm``."""
    found = {}
    for name, obj in objects.items():
        lines = [line.split() for line in subprocess.run(["nm", str(obj)], capture_output=True, text=True,
                                                         check=True).stdout.splitlines()]
        found[name] = ({f[2] for f in lines if len(f) == 3 and f[1] == "T"},
                       {f[1] for f in lines if len(f) == 2 and f[0] == "U"})
    return found


def calls(objects: dict[str, Path]) -> dict[str, set[str]]:
    """File -> the other files whose functions it calls."""
    table = symbols(objects)
    owner = {function: name for name, (defined, _) in table.items() for function in defined}
    return {name: {owner[u] for u in undefined if u in owner} - {name} for name, (_, undefined) in table.items()}


def mutual(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """The pairs of files that call each other."""
    return sorted((a, b) for a in graph for b in graph[a] if a < b and a in graph.get(b, ()))


def compiled_front(folder: Path) -> dict[str, Path]:
    """Every file of the front and the generated front_model.c, each compiled alone into ``folder``."""
    generated = folder / "front"
    generated.mkdir()
    for name, text in front.model_files(MODEL, slave_module="m").items():
        (generated / name).write_text(text)
    headers = front._fmi_headers()
    flags = [f for f in front.CFLAGS if f != "-shared"]
    objects = {}
    for source in (*front.SOURCES, generated / "front_model.c"):
        obj = folder / f"{source.stem}.o"
        subprocess.run([front.compiler(), *flags, f"-I{generated}", f"-I{front.FRONT}", f"-I{headers}", "-c",
                        str(source), "-o", str(obj)], check=True, capture_output=True, text=True)
        objects[source.stem] = obj
    return objects


def front_map(header: str) -> dict[str, set[str]]:
    """front.h's file-by-file map: file -> the files it says it calls (the bracket ending its entry)."""
    block = header[header.index(" * The files, each with"):header.index("*/")]
    entries = re.findall(r"^ \*   (\w+)\.c\s.*?\[([^\]]*)\]", block, re.MULTILINE | re.DOTALL)
    return {name: {c.strip() for c in callees.split(",") if c.strip()} for name, callees in entries}


@pytest.fixture(scope="module")
def graph(tmp_path_factory) -> dict[str, set[str]]:
    return calls(compiled_front(tmp_path_factory.mktemp("front")))


def test_no_two_files_of_the_front_call_each_other(graph):
    assert len(graph) == len(front.SOURCES) + 1
    assert mutual(graph) == []
    assert graph["values"] >= {"calls", "text"} and graph["calling_sequence"] >= {"calls", "values"}


def test_front_h_maps_every_file_with_the_files_it_calls(graph):
    assert front_map((front.FRONT / "front.h").read_text()) == graph


def test_the_checks_find_a_pair_that_calls_each_other_and_a_map_that_leaves_a_call_out(graph, tmp_path):
    (tmp_path / "a.c").write_text("int b(int);\nint a(int n) { return n ? b(n - 1) : 0; }\n")
    (tmp_path / "b.c").write_text("int a(int);\nint b(int n) { return n ? a(n - 1) : 1; }\n")
    (tmp_path / "c.c").write_text("int a(int);\nint c(void) { return a(3); }\n")
    objects = {}
    for name in "abc":
        subprocess.run([front.compiler(), "-std=c99", "-O2", "-c", str(tmp_path / f"{name}.c"), "-o",
                        str(tmp_path / f"{name}.o")], check=True)
        objects[name] = tmp_path / f"{name}.o"
    made_up = calls(objects)
    assert made_up == {"a": {"b"}, "b": {"a"}, "c": {"a"}}
    assert mutual(made_up) == [("a", "b")]
    header = (front.FRONT / "front.h").read_text().replace("[calls, log, text]", "[calls, log]", 1)
    assert front_map(header) != graph
    assert front_map(header)["values"] == {"calls", "log"}
