"""A native kernel's shared library: compiled with the system C compiler, found beside its sources or cached.

The project's three kernels (``bicycle.native``, ``rider.native`` and
``cosim.native``) are C compiled into shared libraries loaded with ctypes.
:func:`compile_library` compiles one (for ``make`` and ``python -m
bicycle.native`` beside the sources, for the FMU builder into an FMU, and
for the wheel's build step, ``setup.py``, into the wheel); :func:`locate`
finds it where it runs:

1. beside its sources (where a wheel carries it, and ``make`` puts it in a
   checkout);
2. else in the per-user cache, ``$XDG_CACHE_HOME/bicycle-fmu/native/<digest>/``
   (``~/.cache`` where that is unset, empty or relative), ``<digest>`` a
   hash of the sources, the flags, the compiler's name and the machine;
3. else it is compiled into that cache, once, with one line on stderr
   saying so and where; where that cannot be (no C compiler, a failed
   compilation), :func:`locate` gives the reason, and the kernel's package
   falls back to its Python path saying why.

Standard library only, and no imports of the package it sits in:
``setup.py`` loads this file by its path, before anything is installed.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["CompileError", "cache_root", "cached_path", "compile_library", "compiler", "locate"]


class CompileError(RuntimeError):
    """A kernel cannot be compiled: no C compiler, or the compiler failed (its messages included)."""


def compiler() -> str:
    """The C compiler: ``$CC``, default ``cc``."""
    return os.environ.get("CC") or "cc"


def compile_library(sources: Sequence[Path], out: Path, cflags: Sequence[str], libs: Sequence[str] = (),
                    what: str = "the native kernel") -> Path:
    """Compile ``sources`` into the shared library ``out`` (replaced atomically).

    Parameters
    ----------
    sources : sequence of Path
        The C files.
    out : Path
        The library to write; its folder is created.  Written beside it
        first and renamed, so that a process that loaded the old library
        keeps its copy and two compilations at once do not mix.
    cflags, libs : sequence of str
        The compiler's flags (before the sources) and libraries (after).
    what : str
        What is compiled, for the messages.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    CompileError
        No C compiler (``$CC``, default ``cc``), or it failed.
    """
    cc = compiler()
    if shutil.which(cc) is None:
        msg = f"no C compiler found (CC={cc!r}) to build {what}"
        raise CompileError(msg)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f"{out.name}.{os.getpid()}.tmp")
    command = [cc, *cflags, *map(str, sources), "-o", str(tmp), *libs]
    done = subprocess.run(command, capture_output=True, text=True, check=False)  # noqa: S603
    if done.returncode != 0:
        tmp.unlink(missing_ok=True)
        msg = f"compiling {what} failed:\n{' '.join(command)}\n{done.stderr}"
        raise CompileError(msg)
    tmp.replace(out)
    return out


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/bicycle-fmu``, or ``~/.cache/bicycle-fmu`` where that is unset, empty or relative."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".cache"
    return root / "bicycle-fmu"


def cached_path(name: str, sources: Sequence[Path], cflags: Sequence[str], libs: Sequence[str] = ()) -> Path:
    """Where the cache keeps the library ``name`` compiled from ``sources`` (and the headers beside them)."""
    digest = hashlib.sha256()
    folders = sorted({Path(s).parent for s in sources})
    files = sorted({*map(Path, sources), *(h for f in folders for h in f.glob("*.h"))})
    for part in (*(f"{p.name}\0{p.read_text()}" for p in files), *cflags, "\0", *libs, compiler(),
                 platform.machine(), sys.platform):
        digest.update(part.encode() + b"\0")
    return cache_root() / "native" / digest.hexdigest()[:16] / name


def locate(library: Path, sources: Sequence[Path], cflags: Sequence[str], libs: Sequence[str] = (),
           what: str = "the native kernel") -> tuple[Path | None, str]:
    """The library to load, compiled into the cache first where needed (see the module); or why there is none.

    Parameters
    ----------
    library : Path
        The library beside its sources (what a wheel carries, what ``make`` builds).
    sources, cflags, libs, what
        As for :func:`compile_library`.

    Returns
    -------
    tuple of (Path or None, str)
        The library's path and ``""``, or None and the reason, one line
        (``... is not built, and ...``).
    """
    if library.is_file():
        return library, ""
    cached = cached_path(library.name, sources, cflags, libs)
    if cached.is_file():
        return cached, ""
    cc = compiler()
    if shutil.which(cc) is None:
        return None, (f"{library} is not built, and there is no C compiler (CC={cc!r}) to compile it into "
                      f"{cached.parent}")
    sys.stderr.write(f"compiling {what} into {cached} (once; {library} is not built) ...\n")
    sys.stderr.flush()
    try:
        compile_library(sources, cached, cflags, libs, what)
    except (CompileError, OSError) as err:
        said = [line for line in str(err).splitlines() if line.strip()]
        return None, f"{library} is not built, and compiling it into {cached.parent} failed: {said[-1]}"
    return cached, ""
