"""Byte-identical FMUs: fixed metadata, a GUID derived from the interface, a normalized zip.

pythonfmu 0.7.0 writes a random GUID (``uuid1``) and the build's wall-clock
time into ``modelDescription.xml``, and its zip entries carry the files'
modification times in the order the file system lists them.  The builder
therefore, after pythonfmu:

* :func:`stamp_model_description` sets ``generationTool``, ``version``,
  ``generationDateAndTime`` (:func:`build_time`) and a GUID that is a
  ``uuid5`` of the model description without its GUID and time, so that it
  changes when (and only when) the interface or the metadata changes;
* :func:`write_zip` writes the entries sorted by name, each with the build
  time, fixed permissions and the same compression.

The build time is ``SOURCE_DATE_EPOCH`` when set (reproducible-builds.org);
else the time of the last commit of the checkout the sources are in; else
:data:`FIXED_TIME`.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import os
import re
import subprocess
import tomllib
import uuid
import zipfile
from importlib import metadata
from pathlib import Path

__all__ = ["FIXED_TIME", "GUID_NAMESPACE", "build_time", "package_version", "stamp_model_description",
           "write_zip"]

# when neither SOURCE_DATE_EPOCH nor a git commit gives the time: 2026-01-01T00:00:00Z
FIXED_TIME = 1767225600
# the namespace of the FMUs' GUIDs (a uuid5 of the project's name in the URL namespace)
GUID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "bicycle-fmu")
_ZIP_EPOCH = 315532800  # 1980-01-01, the earliest time a zip entry can hold
_ROOT_TAG = re.compile(rb"<fmiModelDescription\b[^>]*>")


def build_time(checkout: Path | None = None) -> int:
    """The build's time stamp, seconds since 1970 (see the module docstring)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if epoch:
        try:
            return int(epoch)
        except ValueError:
            msg = f"SOURCE_DATE_EPOCH={epoch!r} is not an integer number of seconds"
            raise ValueError(msg) from None
    if checkout is not None and (checkout / ".git").exists():
        try:
            done = subprocess.run(["git", "-C", str(checkout), "log", "-1", "--format=%ct"],  # noqa: S603, S607
                                  capture_output=True, text=True, check=False, timeout=30)
        except (OSError, subprocess.SubprocessError):
            done = None
        if done is not None and done.returncode == 0 and done.stdout.strip().isdigit():
            return int(done.stdout.strip())
    return FIXED_TIME


def package_version(checkout: Path | None = None) -> str:
    """The project's version: the checkout's ``pyproject.toml``, else the installed distribution's."""
    pyproject = checkout / "pyproject.toml" if checkout is not None else None
    if pyproject is not None and pyproject.is_file():
        return tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]["version"]
    return metadata.version("bicycle-fmu")


def _set_attribute(tag: bytes, name: str, value: str) -> bytes:
    encoded = value.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").encode()
    pattern = re.compile(rb"(\s" + name.encode() + rb')="[^"]*"')
    if pattern.search(tag):
        return pattern.sub(lambda m: m.group(1) + b'="' + encoded + b'"', tag, count=1)
    return tag[:-1] + b" " + name.encode() + b'="' + encoded + b'">'


def stamp_model_description(xml: bytes, *, version: str, tool: str, epoch: int) -> bytes:
    """``xml`` with the build's metadata and a GUID derived from the rest of it.

    Only attributes of the root element change; the text keeps pythonfmu's layout.
    """
    match = _ROOT_TAG.search(xml)
    if match is None:
        msg = "no fmiModelDescription element in the model description"
        raise ValueError(msg)
    when = dt.datetime.fromtimestamp(epoch, dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    tag = match.group(0)
    for name, value in (("generationTool", tool), ("version", version),
                        ("generationDateAndTime", when), ("guid", "")):
        tag = _set_attribute(tag, name, value)
    unstamped = xml[:match.start()] + _set_attribute(tag, "generationDateAndTime", "") + xml[match.end():]
    guid = uuid.uuid5(GUID_NAMESPACE, hashlib.sha256(unstamped).hexdigest())
    tag = _set_attribute(tag, "guid", str(guid))
    return xml[:match.start()] + tag + xml[match.end():]


def write_zip(path: Path, entries: dict[str, bytes], epoch: int, stored: tuple[str, ...] = ()) -> Path:
    """Write ``entries`` (name -> bytes) as a zip whose bytes depend only on them and ``epoch``.

    Entries are deflated, except those named in ``stored``.
    """
    stamp = dt.datetime.fromtimestamp(max(epoch, _ZIP_EPOCH), dt.UTC).timetuple()[:6]
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w") as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=stamp)
            info.compress_type = zipfile.ZIP_STORED if name in stored else zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix, for the permissions below
            info.external_attr = 0o100644 << 16
            archive.writestr(info, entries[name], compresslevel=9)
    tmp.replace(path)
    return path


def read_zip(path: Path) -> dict[str, bytes]:
    """The files of a zip, by name (directories left out)."""
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist() if not info.is_dir()}
