"""A kernel not beside its sources is compiled once into the per-user cache on first use, saying so.

bicycle.native.shared_library.locate: the library beside the sources first,
else the cache's, else compiled into the cache with one line on stderr;
without a compiler, None and the reason (the caller's Python path).  The
tests use the master's small loop.c, compiled for real.
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
import textwrap

import pytest

from bicycle.native import shared_library
from cosim.engine import native as loop


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache" / "bicycle-fmu" / "native"


def _locate(beside):
    return shared_library.locate(beside, [loop.HERE / s for s in loop.SOURCES], loop.CFLAGS, loop.LIBS,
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
    assert sorted(p.name for p in path.parent.iterdir()) == ["_loop.so"]  # no temporary left
    assert _locate(beside) == (path, "")
    assert capsys.readouterr().err == "", "the second time: found, not compiled"
    assert not beside.exists()


def test_other_flags_are_another_cached_library(cache):
    sources = [loop.HERE / s for s in loop.SOURCES]
    a = shared_library.cached_path("_loop.so", sources, loop.CFLAGS)
    b = shared_library.cached_path("_loop.so", sources, (*loop.CFLAGS, "-DX"))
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
        from bicycle import native
        native.LIBRARY = native.LIBRARY.with_name("missing.so")
        from bicycle import BenchmarkParameters, model
        print(model.whipple(BenchmarkParameters.benchmark()).backend, native._path)
    """)
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300,
                          check=True, env=env)
    backend, path = done.stdout.split()
    assert backend == "native" and path.startswith(str(tmp_path / "cache" / "bicycle-fmu" / "native"))
    (line,) = done.stderr.splitlines()
    assert line.startswith(f"compiling the native kernel into {path} (once; ") and "missing.so is not built" in line
