"""Archives and binaries from outside: zip extraction with limits, shared libraries checked before loading.

An SSP package or an FMU is a zip file that anyone can hand the master.
:func:`extract` unpacks one with limits (a problem is an
:class:`~cosim.errors.ArchiveError`, bad input), and
:func:`check_fmu_binaries` looks at an FMU's binaries before they are
loaded (a problem is an :class:`~cosim.errors.FmuLoadError`: the FMU cannot
be loaded).  Each is one line naming the file and what is wrong.

Limits of :func:`extract`:

- at most ``MAX_TOTAL`` = 1 GiB uncompressed in all;
- a compression ratio (uncompressed / compressed) of at most
  ``MAX_RATIO`` = 100, for the archive and for each member, once more than
  ``RATIO_FLOOR`` = 16 MiB are uncompressed (the project's FMUs compress
  about 3 to 1; a zip bomb, hundreds to 1);
- members that are plain files or folders (no symbolic links, devices or
  pipes), neither encrypted nor compressed by a method other than stored,
  deflate, bzip2 or lzma, named once, with names that stay inside the
  target folder, none of them both a file and a folder (a file
  ``resources`` and a member ``resources/x``), each part of a name at most
  ``NAME_MAX`` bytes (255 on Linux) and the whole path at most
  ``PATH_MAX`` = 4096 bytes.

Every member is checked (:func:`check_members`) before anything is
extracted, so a refused archive leaves nothing behind but an empty target.
The sizes are counted while writing, so an archive whose headers lie about
them is stopped at the limit too.

:func:`check_shared_library` reads an ELF shared object's header and its
program and section header tables, and refuses a file that is not a
64-bit ELF shared library for this machine or that is shorter than its
headers say (a truncated binary, which the dynamic loader maps and then
faults on with SIGBUS).
"""

from __future__ import annotations

import lzma
import os
import platform
import stat
import struct
import zipfile
import zlib
from pathlib import Path, PurePosixPath

import fmpy

from cosim.errors import ArchiveError, FmuLoadError

__all__ = ["MAX_RATIO", "MAX_TOTAL", "PATH_MAX", "RATIO_FLOOR", "check_fmu_binaries", "check_members",
           "check_shared_library", "extract"]

MAX_TOTAL = 1 << 30
MAX_RATIO = 100.0
RATIO_FLOOR = 16 << 20
PATH_MAX = 4096  # bytes of a path, its terminating NUL included (Linux)
_CHUNK = 1 << 20
_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflate", zipfile.ZIP_BZIP2: "bzip2",
            zipfile.ZIP_LZMA: "lzma"}
_UNIX = 3  # ZipInfo.create_system of archives made on Unix: the file type is in external_attr's high bits


def _label(name: str) -> str:
    """A member's name as messages show it (a very long one shortened, with its length)."""
    return repr(name) if len(name) <= 100 else f"{name[:60]!r}... ({len(name)} characters)"


def _name_max(target: Path) -> int:
    try:
        return os.pathconf(target, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _member_problem(member: zipfile.ZipInfo, target: Path, name_max: int) -> str | None:
    """What is wrong with one member on its own (None: nothing)."""
    name = member.filename
    kind = stat.S_IFMT(member.external_attr >> 16) if member.create_system == _UNIX else 0
    if kind == stat.S_IFLNK:
        return "is a symbolic link; only files and folders are extracted"
    if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        return "is a special file (a device, pipe or socket); only files and folders are extracted"
    if member.flag_bits & 0x1:
        return "is encrypted; encrypted members are not supported"
    if member.compress_type not in _METHODS:
        return (f"is compressed by method {member.compress_type}, which is not supported "
                f"(only {', '.join(_METHODS.values())})")
    parts = PurePosixPath(name).parts
    if "\x00" in name or not parts or name.startswith("/") or ".." in parts:
        return "would be written outside the folder it is extracted to"
    longest = max(len(os.fsencode(part)) for part in parts)
    if longest > name_max:
        return f"has a name of {longest} bytes, more than the {name_max} a file name may have here"
    length = len(os.fsencode(str(target / name))) + 1
    if length > PATH_MAX:
        return f"would have a path of {length} bytes, more than the {PATH_MAX} a path may have"
    return None


def check_members(members: list[zipfile.ZipInfo], target: Path, where: str) -> None:
    """Refuse the archive unless every member can be extracted as itself (see the module docstring).

    Raises
    ------
    ArchiveError
        Naming the archive and the first member refused, and why.
    """
    name_max = _name_max(target)
    files: dict[PurePosixPath, str] = {}
    folders: dict[PurePosixPath, str] = {}  # each folder a member needs, and the first member needing it
    for member in members:
        problem = _member_problem(member, target, name_max)
        if problem:
            msg = f"{where}: member {_label(member.filename)} {problem}"
            raise ArchiveError(msg)
        path = PurePosixPath(member.filename)
        if not member.is_dir():
            if path in files:
                msg = f"{where}: member {_label(member.filename)} is given twice"
                raise ArchiveError(msg)
            files[path] = member.filename
        for folder in (path, *path.parents[:-1]) if member.is_dir() else path.parents[:-1]:
            folders.setdefault(folder, member.filename)
    for path, name in files.items():
        if path in folders:
            msg = (f"{where}: member {_label(name)} is a file, but member {_label(folders[path])} "
                   "would be inside it")
            raise ArchiveError(msg)


def _member_target(target: Path, name: str, where: str) -> Path:
    path = (target / name).resolve()
    if name.startswith("/") or not path.is_relative_to(target.resolve()):
        msg = f"{where}: member {_label(name)} would be written outside the folder it is extracted to"
        raise ArchiveError(msg)
    return path


def extract(archive: str | Path, target: str | Path, what: str = "archive") -> Path:
    """Extract the zip file ``archive`` into ``target`` within the limits above; returns ``target``.

    Parameters
    ----------
    archive : path
        The zip file (an ``.ssp`` or ``.fmu``).
    target : path
        The folder to extract to (created).
    what : str
        How messages name the archive, e.g. ``"BicycleRider.ssp"``.
    """
    archive, target = Path(archive), Path(target)
    where = what
    try:
        zf = zipfile.ZipFile(archive)
    except zipfile.BadZipFile as err:
        msg = f"{where}: not a zip file: {err}"
        raise ArchiveError(msg) from err
    except OSError as err:
        msg = f"{where}: cannot read ({err.strerror or err})"
        raise ArchiveError(msg) from err
    target.mkdir(parents=True, exist_ok=True)
    with zf:
        members = zf.infolist()
        check_members(members, target, where)
        declared = sum(m.file_size for m in members)
        packed = sum(m.compress_size for m in members)
        _check_sizes(where, declared, packed)
        for member in members:
            _check_sizes(f"{where}: member {_label(member.filename)}", member.file_size, member.compress_size)
        written = 0
        for member in members:
            path = _member_target(target, member.filename, where)
            try:
                if member.is_dir():
                    path.mkdir(parents=True, exist_ok=True)
                    continue
                path.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(member) as source, path.open("wb") as sink:
                    own = 0
                    while chunk := source.read(_CHUNK):
                        written += len(chunk)
                        own += len(chunk)
                        _check_sizes(where, written, packed)
                        _check_sizes(f"{where}: member {_label(member.filename)}", own, member.compress_size)
                        sink.write(chunk)
            except (zipfile.BadZipFile, zlib.error, lzma.LZMAError, EOFError) as err:
                msg = f"{where}: member {_label(member.filename)} is corrupt ({err})"
                raise ArchiveError(msg) from err
            except OSError as err:
                msg = f"{where}: cannot extract {_label(member.filename)} ({err.strerror or err})"
                raise ArchiveError(msg) from err
    return target


def _check_sizes(where: str, size: int, packed: int) -> None:
    if size > MAX_TOTAL:
        msg = (f"{where}: more than {MAX_TOTAL >> 20} MiB uncompressed (cosim.fmi.archive.MAX_TOTAL); "
               "refused as a zip bomb")
        raise ArchiveError(msg)
    if size > RATIO_FLOOR and size > MAX_RATIO * max(packed, 1):
        msg = (f"{where}: compressed more than {MAX_RATIO:g} to 1 ({size >> 20} MiB from {packed >> 10} KiB; "
               "cosim.fmi.archive.MAX_RATIO); refused as a zip bomb")
        raise ArchiveError(msg)


_ELF_MACHINES = {"x86_64": 62, "AMD64": 62, "aarch64": 183, "arm64": 183}


def check_shared_library(path: str | Path, where: str) -> None:
    """Refuse ``path`` unless it is a complete 64-bit ELF shared library for this machine."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            header = f.read(64)
            if len(header) < 64 or header[:4] != b"\x7fELF":
                msg = f"{where}: not an ELF shared library"
                raise FmuLoadError(msg)
            if header[4] != 2 or header[5] != 1:
                msg = f"{where}: not a 64-bit little-endian ELF file"
                raise FmuLoadError(msg)
            (e_type, e_machine, _, _, e_phoff, e_shoff, _, _, e_phentsize, e_phnum, e_shentsize,
             e_shnum, _) = struct.unpack("<HHIQQQIHHHHHH", header[16:64])
            if e_type != 3:  # ET_DYN
                msg = f"{where}: not a shared library (ELF type {e_type})"
                raise FmuLoadError(msg)
            wanted = _ELF_MACHINES.get(platform.machine())
            if wanted is not None and e_machine != wanted:
                msg = f"{where}: built for another processor (ELF machine {e_machine}, here {wanted})"
                raise FmuLoadError(msg)
            needed = max(e_phoff + e_phnum * e_phentsize, e_shoff + e_shnum * e_shentsize)
            if e_phentsize >= 56 and e_phoff + e_phnum * e_phentsize <= size:
                f.seek(e_phoff)
                table = f.read(e_phnum * e_phentsize)
                for i in range(e_phnum):
                    entry = table[i * e_phentsize:i * e_phentsize + 56]
                    p_type, _, p_offset, _, _, p_filesz, _, _ = struct.unpack("<IIQQQQQQ", entry)
                    if p_type == 1:  # PT_LOAD
                        needed = max(needed, p_offset + p_filesz)
    except OSError as err:
        msg = f"{where}: cannot read ({err.strerror or err})"
        raise FmuLoadError(msg) from err
    if size < needed:
        msg = f"{where}: truncated ({size} bytes, its headers need {needed}); not loadable"
        raise FmuLoadError(msg)


def check_fmu_binaries(unzip_dir: str | Path, model_identifier: str, where: str) -> None:
    """The extracted FMU's binary for this platform exists, and it and its siblings are loadable."""
    folder = Path(unzip_dir) / "binaries" / fmpy.platform  # the folder and suffix fmpy loads from
    main = folder / f"{model_identifier}{fmpy.sharedLibraryExtension}"
    if not main.is_file():
        msg = f"{where}: no binary for this platform (binaries/{fmpy.platform}/{main.name} is missing)"
        raise FmuLoadError(msg)
    if fmpy.sharedLibraryExtension != ".so":
        return
    for library in sorted(folder.glob("*.so")):
        check_shared_library(library, f"{where}: binaries/{fmpy.platform}/{library.name}")
    for library in sorted((Path(unzip_dir) / "resources").rglob("*.so")):
        check_shared_library(library, f"{where}: {library.relative_to(unzip_dir)}")

