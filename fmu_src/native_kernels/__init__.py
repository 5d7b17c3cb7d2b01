"""The project's native kernels: which there are, how each is compiled, found and loaded where it runs.

The three kernels are C compiled into shared libraries loaded with ctypes:
``bicycle.native`` (the equations and the integrator), ``rider.native``
(the control law's step) and ``cosim.engine.native`` (the master's stepping loop).
:data:`KERNELS` lists them with how each is compiled (its library's name,
sources, flags): the one table that ``setup.py`` reads, that each package
takes its :class:`Kernel` from, and that the Makefile and
``pyproject.toml`` are checked against (``tests/test_native_kernels.py``).
A kernel is compiled by :meth:`Kernel.build` (``make``, ``python -m
<package>``, the FMU builder, the wheel's build) and found
(:func:`locate`):

1. beside its sources (where a wheel carries it, ``make`` puts it in a
   checkout and the FMU builder in an FMU);
2. else in the per-user cache, ``$XDG_CACHE_HOME/bicycle-fmu/native/<digest>/``
   (``~/.cache`` where that is unset, empty or relative), ``<digest>`` a
   hash of the sources, the flags, the compiler's name and the machine,
   once it is checked (:func:`damage`: its ELF headers and segments all in
   the file, its SHA-256 the one written beside it at compilation): a
   truncated library would kill the process that maps it (SIGBUS);
3. else (or where the cached one is damaged) it is compiled into that
   cache, once, with one line on stderr saying so, where and why; where
   that cannot be (no C compiler, a failed compilation), the reason, and
   the package runs its Python path saying why.

A :class:`Library` loads a kernel once per process and keeps why it could
not.  Standard library only, and no import of the project: ``setup.py``
loads this file by its path before anything is installed, and each FMU
carries this file as ``_kernels.py`` beside the kernels it bundles (see
``bicycle/native/_kernels.py``).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import struct
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

__all__ = ["KERNELS", "CompileError", "Kernel", "KernelError", "Library", "cache_root", "cached_path",
           "compile_library", "compiler", "damage", "elf_problem", "locate"]


class KernelError(RuntimeError):
    """A native kernel cannot be built or loaded."""


class CompileError(KernelError):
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
    why = f"{library} is not built"
    if cached.is_file():
        damaged = damage(cached)
        if not damaged:
            return cached, ""
        why = f"{cached} is damaged: {damaged}"
    cc = compiler()
    if shutil.which(cc) is None:
        return None, f"{why}, and there is no C compiler (CC={cc!r}) to compile it into {cached.parent}"
    sys.stderr.write(f"compiling {what} into {cached} (once; {why}) ...\n")
    sys.stderr.flush()
    try:
        compile_library(sources, cached, cflags, libs, what)
        _write_digest(cached)
    except (CompileError, OSError) as err:
        said = [line for line in str(err).splitlines() if line.strip()]
        return None, f"{why}, and compiling it into {cached.parent} failed: {said[-1]}"
    return cached, ""


def _digest_file(library: Path) -> Path:
    return library.with_name(f"{library.name}.sha256")


def _write_digest(library: Path) -> None:
    """Write the SHA-256 of ``library`` beside it (replaced atomically)."""
    target = _digest_file(library)
    tmp = target.with_name(f"{target.name}.{os.getpid()}.tmp")
    tmp.write_text(hashlib.sha256(library.read_bytes()).hexdigest() + "\n", encoding="ascii")
    tmp.replace(target)


def damage(library: Path) -> str:
    """Why the cached ``library`` must not be loaded, or '' where it is whole.

    Whole: an ELF file whose headers and segments are all in it
    (:func:`elf_problem`), with the SHA-256 written beside it
    (``<name>.sha256``) when it was compiled.
    """
    try:
        data = library.read_bytes()
    except OSError as err:
        return f"it cannot be read ({err.strerror})"
    problem = elf_problem(data)
    if problem:
        return problem
    try:
        written = _digest_file(library).read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return f"no digest beside it ({_digest_file(library).name})"
    if hashlib.sha256(data).hexdigest() != written:
        return f"its SHA-256 is not the one written beside it ({_digest_file(library).name})"
    return ""


def elf_problem(data: bytes) -> str:
    """Why ``data`` is no whole ELF file (no ELF header, headers or segments beyond its end), or ''."""
    if len(data) < 64 or data[:4] != b"\x7fELF" or data[4] not in (1, 2) or data[5] not in (1, 2):
        return f"no ELF header ({len(data)} bytes)"
    wide, order = data[4] == 2, "<" if data[5] == 1 else ">"
    # e_phoff, e_shoff; e_phentsize, e_phnum, e_shentsize, e_shnum (ELF64 and ELF32 layouts)
    phoff, shoff = struct.unpack_from(order + ("QQ" if wide else "II"), data, 0x20 if wide else 0x1C)
    phsize, phnum, shsize, shnum = struct.unpack_from(order + "HHHH", data, 0x36 if wide else 0x2A)
    if phoff + phsize * phnum > len(data) or shoff + shsize * shnum > len(data):
        return f"its headers end beyond its {len(data)} bytes (cut short)"
    for k in range(phnum):
        at = phoff + k * phsize
        kind, offset, size = (struct.unpack_from(order + "I4xQ16xQ", data, at) if wide
                              else struct.unpack_from(order + "II8xI", data, at))
        if kind == 1 and offset + size > len(data):  # PT_LOAD
            return f"a segment ends at byte {offset + size}, beyond its {len(data)} bytes (cut short)"
    return ""


@dataclass(frozen=True)
class Kernel:
    """One kernel: its package, the library's file name, how it is compiled; and its folder once known."""

    package: str
    name: str
    sources: tuple[str, ...]
    cflags: tuple[str, ...]
    libs: tuple[str, ...]
    what: str
    folder: Path | None = None  # the package's folder, where the sources are (:meth:`at`)

    def at(self, folder: Path) -> Kernel:
        """The same kernel, its sources in ``folder``."""
        return replace(self, folder=Path(folder))

    @property
    def library(self) -> Path:
        """The library beside the sources."""
        return self._folder() / self.name

    def build(self, out: Path | None = None) -> Path:
        """Compile the kernel into ``out`` (default: :attr:`library`); :func:`compile_library`'s errors."""
        sources = [self._folder() / s for s in self.sources]
        out = self.library if out is None else out
        return compile_library(sources, out, self.cflags, self.libs, self.what)

    def locate(self) -> tuple[Path | None, str]:
        """:func:`locate` of this kernel: beside its sources, else the cache's (compiled there first)."""
        sources = [self._folder() / s for s in self.sources]
        return locate(self.library, sources, self.cflags, self.libs, self.what)

    def _folder(self) -> Path:
        if self.folder is None:
            msg = f"{self.package}: the kernel's folder is not known (Kernel.at)"
            raise KernelError(msg)
        return self.folder


# the flags of the physics' and the control law's kernels (-ffp-contract=off: no fused multiply-add,
# so that the C rounds as the Python paths do)
_MODEL_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fvisibility=default",
                "-Wall", "-Wextra", "-Werror")
# the packages with a native kernel (the folder of each is pyproject.toml's package-dir), and how each
# is compiled
KERNELS = {kernel.package: kernel for kernel in (
    Kernel("bicycle.native", "_kernel.so", ("kernel.c", "whipple_generated.c", "canonical.c"), _MODEL_FLAGS,
           ("-lm",), "the native kernel"),
    Kernel("rider.native", "_rider_kernel.so", ("rider_kernel.c", "gain_schedule.c"), _MODEL_FLAGS, ("-lm",),
           "the native rider kernel"),
    Kernel("cosim.engine.native", "_loop.so", ("loop.c",),
           ("-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"), (),
           "the stepping loop"),
)}


class Library:
    """A kernel's library in this process: located, opened and bound once, or why not.

    Parameters
    ----------
    kernel : Kernel
        The kernel.
    bind : callable
        Declares the opened library's signatures and returns it (``AttributeError`` where one is missing).
    abi : mapping of str to int
        What the library's functions without arguments must answer for the
        library to be the one the package was written for: its version, the
        sizes of the structures it shares with Python.
    dll : callable
        Opens the file: ``ctypes.CDLL``, or ``ctypes.PyDLL`` for a library
        that calls back into Python (``OSError`` where it cannot).
    """

    def __init__(self, kernel: Kernel, bind: Callable[[Any], Any], abi: Mapping[str, int],
                 dll: Callable[[str], Any] = ctypes.CDLL) -> None:
        self.kernel = kernel
        self.bind = bind
        self.abi = abi
        self.dll = dll
        self.opened: Any = None
        self.path: Path | None = None  # the file opened: beside the sources, or the cache's
        self.reason = ""  # why there is none ('' while there is, or before the first try)
        self.tried = False

    def load(self) -> Any:
        """The opened library, or None (:attr:`reason` says why); tried once."""
        if not self.tried:
            path, self.reason = self.kernel.locate()
            self.tried = True
            if path is not None:
                try:
                    self.opened, self.path = self._checked(self.bind(self.dll(str(path)))), path
                except (OSError, AttributeError, KernelError) as err:
                    self.reason = f"{path} cannot be loaded: {err}"
        return self.opened

    def _checked(self, lib: Any) -> Any:
        if any(getattr(lib, function)() != value for function, value in self.abi.items()):
            msg = (f"it is of another version of {self.kernel.what}: rebuild it (make, or python -m "
                   f"{self.kernel.package})")
            raise KernelError(msg)
        return lib

    def refuse(self, reason: str) -> None:
        """Never load it in this process, for ``reason``."""
        self.tried, self.reason = True, reason

    def why_not(self) -> str:
        """Why there is no library ('' if there is), after the one try."""
        self.load()
        return self.reason
