"""The native kernels (native_kernels): one list, and each found where it runs.

A kernel not beside its sources is compiled once into the per-user cache on
first use, saying so: :func:`native_kernels.locate` takes the library beside
the sources first, else the cache's, else compiles it into the cache with one
line on stderr; without a compiler, None and the reason (the caller's Python
path).  These tests use the master's small loop.c, compiled for real.

The list of kernels (``native_kernels.KERNELS``) is the one that setup.py
reads; the Makefile, pyproject.toml and each package's own literals are
checked against it here, and the checks are shown to fail on a disagreeing
copy.
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import importlib
import os
import re
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from collections.abc import Iterable
from fnmatch import fnmatch
from pathlib import Path

import native_kernels
import pytest

from cosim.engine import native as loop

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache" / "bicycle-fmu" / "native"


def _locate(beside):
    kernel = loop.KERNEL
    return native_kernels.locate(beside, [loop.HERE / s for s in kernel.sources], kernel.cflags, kernel.libs,
                                 "the stepping loop")


def test_beside_the_sources_is_used_as_it_is(tmp_path, cache, capsys):
    beside = tmp_path / "_loop.so"
    beside.write_bytes(b"not even a library: locate only finds it")
    assert _locate(beside) == (beside, "")
    assert capsys.readouterr().err == "" and not cache.exists()


def test_compiled_into_the_cache_once_with_one_line(tmp_path, cache, capsys):
    beside = tmp_path / "_loop.so"
    path, why = _locate(beside)
    assert why == "" and path.is_file() and path.parent.parent == cache and path.name == "_loop.so"
    assert capsys.readouterr().err == (f"compiling the stepping loop into {path} (once; {beside} is not built) "
                                       "...\n")
    assert ctypes.PyDLL(str(path)).cl_version() == loop.VERSION
    assert sorted(p.name for p in path.parent.iterdir()) == ["_loop.so", "_loop.so.sha256"]  # no temporary
    assert (path.parent / "_loop.so.sha256").read_text() == hashlib.sha256(path.read_bytes()).hexdigest() + "\n"
    assert _locate(beside) == (path, "")
    assert capsys.readouterr().err == "", "the second time: found, not compiled"
    assert not beside.exists()


def test_other_flags_are_another_cached_library(cache):
    sources = [loop.HERE / s for s in loop.KERNEL.sources]
    a = native_kernels.cached_path("_loop.so", sources, loop.KERNEL.cflags)
    b = native_kernels.cached_path("_loop.so", sources, (*loop.KERNEL.cflags, "-DX"))
    assert a != b and a.parent.parent == b.parent.parent == cache


def test_without_a_compiler_the_reason(tmp_path, cache, monkeypatch, capsys):
    monkeypatch.setenv("CC", str(tmp_path / "no-cc"))
    beside = tmp_path / "_loop.so"
    path, why = _locate(beside)
    assert path is None
    assert why.startswith(f"{beside} is not built, and there is no C compiler (CC='{tmp_path / 'no-cc'}')")
    assert capsys.readouterr().err == "" and not cache.exists()


def test_a_failing_compiler_gives_its_last_word(tmp_path, cache, monkeypatch):
    cc = tmp_path / "cc"
    cc.write_text("#!/bin/sh\necho 'loop.c:1: error: something broke' >&2\nexit 1\n")
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    path, why = _locate(tmp_path / "_loop.so")
    assert path is None and why.endswith("failed: loop.c:1: error: something broke")
    assert not any(cache.rglob("*.so*")), "nothing half-written left in the cache"


def test_a_library_in_the_cache_is_loaded_by_the_package(tmp_path):
    """The physics kernel of a package whose own library is missing: compiled into the cache, used natively."""
    script = textwrap.dedent("""
        import dataclasses
        from bicycle import native
        native._library.kernel = dataclasses.replace(native.KERNEL, name="missing.so")
        from bicycle import BenchmarkParameters, model
        print(model.whipple(BenchmarkParameters.benchmark()).backend, native._library.path)
    """)
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          check=True, env=env)
    backend, path = done.stdout.split()
    assert backend == "native" and path.startswith(str(tmp_path / "cache" / "bicycle-fmu" / "native"))
    (line,) = done.stderr.splitlines()
    assert line.startswith(f"compiling the native kernel into {path} (once; ") and "missing.so is not built" in line


# what a cached library may be: cut short, garbage, another file than the one compiled, or of an older cache
DAMAGES = {
    "truncated": (lambda data: data[: len(data) // 2], "its headers end beyond its {n} bytes (cut short)"),
    "garbage": (lambda data: b"garbage" * 100, "no ELF header (700 bytes)"),
    "another": (lambda data: data.replace(b"bk_", b"xx_", 1), "its SHA-256 is not the one written beside it "
                "(missing.so.sha256)"),
}
PHYSICS = textwrap.dedent("""
    import dataclasses, sys
    from bicycle import native
    native._library.kernel = dataclasses.replace(native.KERNEL, name=sys.argv[1])  # not beside the sources
    from bicycle import BenchmarkParameters, model
    print(model.whipple(BenchmarkParameters.benchmark()).backend, native._library.path)
""")


@pytest.mark.parametrize("damage", DAMAGES)
def test_a_damaged_library_in_the_cache_is_compiled_again_or_passed_over_with_one_line(tmp_path, damage):
    """Planted where the cache keeps the physics kernel: never loaded (a cut library kills with SIGBUS)."""
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}

    def run(**more: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", PHYSICS, "missing.so"], capture_output=True,
                              text=True, timeout=300, check=False, env={**env, **more})

    first = run()
    assert first.returncode == 0, first.stderr
    path = Path(first.stdout.split()[1])
    change, said = DAMAGES[damage]
    path.write_bytes(change(path.read_bytes()))
    said = said.format(n=path.stat().st_size)
    again = run()
    assert again.returncode == 0, again.stderr  # no signal
    assert again.stdout.split() == ["native", str(path)]
    assert again.stderr.splitlines() == [f"compiling the native kernel into {path} (once; {path} is damaged: "
                                         f"{said}) ..."]
    path.write_bytes(change(path.read_bytes()))
    without = run(PATH=str(tmp_path))  # no cc on it
    assert without.returncode == 0, without.stderr
    assert without.stdout.split()[0] == "python"
    (line,) = without.stderr.splitlines()
    assert line.startswith("bicycle: the native kernel is not available, using the Python path: "
                           f"{path} is damaged: ")


def test_a_library_of_another_version_is_not_loaded(tmp_path):
    """The Library's abi: a kernel whose version or structures differ from the package's is refused, saying so."""
    loop.build(tmp_path / "_loop.so")
    beside = dataclasses.replace(loop.KERNEL, folder=tmp_path)
    right = native_kernels.Library(beside, loop._bind, loop._library.abi, ctypes.PyDLL)
    assert right.load() is not None and right.why_not() == "" and right.path == tmp_path / "_loop.so"
    older = native_kernels.Library(beside, loop._bind, {**loop._library.abi, "cl_version": loop.VERSION + 1},
                                   ctypes.PyDLL)
    assert older.load() is None
    assert older.why_not() == (f"{tmp_path / '_loop.so'} cannot be loaded: it is of another version of the "
                               "stepping loop: rebuild it (make, or python -m cosim.engine.native)")


# -- one list of kernels ------------------------------------------------------------------------------
def package_folder(package: str, package_dir: dict[str, str]) -> str:
    """The folder of ``package`` in the checkout, by pyproject's package-dir (its longest mapped parent)."""
    parts = package.split(".")
    for n in range(len(parts), 0, -1):
        if ".".join(parts[:n]) in package_dir:
            return "/".join([package_dir[".".join(parts[:n])], *parts[n:]])
    return "/".join(parts)


def pyproject_problems(pyproject: dict, kernels: Iterable[str], root: Path) -> list[str]:
    """Where pyproject.toml disagrees with the list: a kernel's package not packaged, a source not shipped."""
    setuptools = pyproject["tool"]["setuptools"]
    problems = []
    for package in kernels:
        if package not in setuptools["packages"]:
            problems.append(f"{package}: not in [tool.setuptools] packages")
        folder = root / package_folder(package, setuptools["package-dir"])
        patterns = setuptools["package-data"].get(package, [])
        kernel = native_kernels.KERNELS[package]
        for source in (*kernel.sources, *(p.name for p in folder.glob("*.h"))):
            if not any(fnmatch(source, pattern) for pattern in patterns):
                problems.append(f"{package}: {source} is not in its package-data {patterns}")
    return problems


def makefile_problems(makefile: str, kernels: dict[str, str]) -> list[str]:
    """Where the Makefile disagrees with ``kernels`` (package -> library path): a rule missing or stale."""
    variables = dict(re.findall(r"^(\w+) := (\S+\.so)$", makefile, re.MULTILINE))
    named = {path: name for name, path in variables.items()}
    problems = [f"{name} := {path}: no kernel of the list" for name, path in variables.items()
                if path not in kernels.values()]
    rules = {m[1]: (m[2], m[3]) for m in re.finditer(r"^(\S+):(.*)\n\t(.*)$", makefile, re.MULTILINE)}
    for package, path in kernels.items():
        if path not in named:
            problems.append(f"{package}: no variable := {path}")
            continue
        target = f"$({named[path]})"
        prerequisites, recipe = rules.get(target, ("", ""))
        if recipe != f"$(PY) -m {package}":
            problems.append(f"{package}: {target} is not made by $(PY) -m {package}")
        folder = path.rpartition("/")[0]
        sources = native_kernels.KERNELS[package].sources
        if not all(f"{folder}/{c}" in prerequisites or f"{folder}/*.c" in prerequisites for c in sources):
            problems.append(f"{package}: {target} does not depend on its C sources")
        for needs in ("test", "demo"):
            if target not in rules.get(needs, ("", ""))[0].split():
                problems.append(f"{package}: make {needs} does not build {target}")
        if target not in rules.get("clean", ("", ""))[1].split():
            problems.append(f"{package}: make clean leaves {target}")
    return problems


def _expected_libraries(package_dir: dict[str, str]) -> dict[str, str]:
    return {package: f"{package_folder(package, package_dir)}/{kernel.name}"
            for package, kernel in native_kernels.KERNELS.items()}


@pytest.fixture(scope="module")
def pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_each_package_of_the_list_takes_its_kernel_from_it(pyproject):
    package_dir = pyproject["tool"]["setuptools"]["package-dir"]
    for package, kernel in native_kernels.KERNELS.items():
        module = importlib.import_module(package)
        folder = ROOT / package_folder(package, package_dir)
        assert Path(module.__file__).parent == folder
        assert module.KERNEL == kernel.at(folder)  # what setup.py compiles is what the package loads
        assert module.LIBRARY == folder / kernel.name
        assert module._library.kernel is module.KERNEL
        assert all((folder / source).is_file() for source in kernel.sources)


def test_pyproject_packages_every_kernel_and_its_sources(pyproject):
    assert pyproject_problems(pyproject, native_kernels.KERNELS, ROOT) == []


def test_the_makefile_builds_every_kernel_of_the_list(pyproject):
    makefile = (ROOT / "Makefile").read_text()
    assert makefile_problems(makefile, _expected_libraries(pyproject["tool"]["setuptools"]["package-dir"])) == []


def test_the_checks_find_a_kernel_left_out_or_a_stale_one(pyproject):
    package_dir = pyproject["tool"]["setuptools"]["package-dir"]
    expected = _expected_libraries(package_dir)
    makefile = (ROOT / "Makefile").read_text()
    without_loop = makefile.replace("\t$(PY) -m cosim.engine.native\n", "\t$(PY) -m cosim.loop\n")
    assert makefile_problems(without_loop, expected) == [
        "cosim.engine.native: $(LOOP) is not made by $(PY) -m cosim.engine.native"]
    stale = makefile.replace("LOOP := cosim/engine/native/_loop.so", "LOOP := cosim/native/_loop.so")
    assert makefile_problems(stale, expected) == ["LOOP := cosim/native/_loop.so: no kernel of the list",
                                                  "cosim.engine.native: no variable := cosim/engine/native/_loop.so"]
    untested = makefile.replace("$(KERNEL) $(RIDER_KERNEL) $(LOOP) browser", "$(KERNEL) $(LOOP) browser", 1)
    assert makefile_problems(untested, expected) == ["rider.native: make test does not build $(RIDER_KERNEL)"]
    unpackaged = {**pyproject, "tool": {"setuptools": {**pyproject["tool"]["setuptools"], "packages": ["bicycle"],
                                                       "package-data": {"bicycle.native": ["*.c"]}}}}
    found = pyproject_problems(unpackaged, ("bicycle.native",), ROOT)
    assert found == ["bicycle.native: not in [tool.setuptools] packages",
                     "bicycle.native: kernel.h is not in its package-data ['*.c']",
                     "bicycle.native: whipple_generated.h is not in its package-data ['*.c']"]


def test_the_packages_reach_the_helper_relatively():
    from bicycle.native import _kernels as bicycle_helper
    from rider.native import _kernels as rider_helper

    for helper in (bicycle_helper, rider_helper):
        assert all(getattr(helper, name) is getattr(native_kernels, name) for name in helper.__all__)


@pytest.mark.integration
def test_the_fmus_carry_the_helper_and_need_no_project_module_by_its_global_name(fmus, tmp_path):
    """Each FMU's kernels have the helper's own file beside them; they load with no global native_kernels."""
    helper = Path(native_kernels.__file__).read_bytes()
    carried = {"Bicycle": ["bicycle/native"], "Rider": ["bicycle/native", "rider/native"]}
    for name, folders in carried.items():
        with zipfile.ZipFile(fmus[name]) as z:
            for folder in folders:
                assert z.read(f"resources/{folder}/_kernels.py") == helper
    script = textwrap.dedent("""
        import sys
        sys.modules["native_kernels"] = None  # importing the helper by its global name would now fail
        import fmpy
        for fmu in sys.argv[1:]:
            said = []
            fmpy.simulate_fmu(fmu, stop_time=0.2, output_interval=0.01, debug_logging=True,
                              logger=lambda *args: said.append(args[-1].decode()))
            print(sum("run in Python" in line for line in said), sum("runs in Python" in line for line in said))
    """)
    def run(**env: str) -> list[str]:
        done = subprocess.run([sys.executable, "-c", script, str(fmus["Bicycle"]), str(fmus["Rider"])],
                              capture_output=True, text=True, timeout=300, check=False, cwd=tmp_path,
                              env={**os.environ, **env})
        assert done.returncode == 0, done.stderr[-3000:]
        return done.stdout.split()
    assert run() == ["0", "0", "0", "0"], "both FMUs step natively (no 'in Python' line)"
    assert run(BICYCLE_BACKEND="python")[:2] == ["1", "0"], "the log would say so"
