"""Reading SSP 1.0 packages and parameter sets: extract, parse, validate in one pass.

:func:`read_ssp` extracts a package and returns a :class:`~.model.System`.
Like FMPy's ``ValidationError(problems)`` it checks everything in one pass
(the XSD, then consistency with the FMUs: components, connectors,
connections, parameter bindings; :mod:`.validate`) and raises one
:class:`~cosim.errors.SspError` listing every problem, one line each,
naming the file and the element.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from bicycle_fmi.system.ssp import SSD_FILE, Value

from cosim.errors import ArchiveError, SspError
from cosim.fmi.archive import extract

from .model import System
from .parse import parse_xml, ssv_entries
from .validate import Checker

__all__ = ["read_ssp", "read_ssv"]


def read_ssv(path: str | Path) -> dict[str, Value]:
    """The parameters of a stand-alone SSP parameter value file (``.ssv``), by name.

    Raises
    ------
    SspError
        Listing every problem (not found, malformed XML, XSD violations,
        values that are not of their type), one line each, naming the file.
    """
    path = Path(path)
    if not path.is_file():
        msg = f"{path}: parameter file not found"
        raise SspError(msg)
    entries, problems = ssv_entries(path, str(path))
    if problems or entries is None:
        raise SspError("\n".join(problems))
    return {name: value for name, _, value in entries if value is not None}


def read_ssp(path: str | Path, unzip_dir: str | Path | None = None) -> System:
    """Read and validate an SSP 1.0 package.

    Parameters
    ----------
        path        the ``.ssp`` file
        unzip_dir   folder to extract the package to (None: a new temporary
                    folder, which the caller may remove when done with the
                    system; it is removed at once if the package is invalid)

    Raises :class:`SspError` listing every problem, one per line.
    """
    ssp = Path(path)
    where = ssp.name
    if not ssp.is_file():
        msg = f"{where}: no such file ({ssp})"
        raise SspError(msg)
    own = unzip_dir is None
    target = Path(tempfile.mkdtemp(prefix="ssp_")) if own else Path(unzip_dir)
    try:
        return _read(ssp, target)
    except BaseException:
        if own:
            shutil.rmtree(target, ignore_errors=True)
        raise


def _extract(ssp: Path, target: Path) -> None:
    """Extract the package within the limits of :func:`cosim.fmi.archive.extract`; one line if it fails."""
    if not ssp.is_file():
        msg = f"{ssp.name}: not a file" if ssp.exists() else f"{ssp.name}: not found"
        raise SspError(msg)
    try:
        extract(ssp, target, ssp.name)
    except ArchiveError as err:
        raise SspError(str(err).replace("not a zip file", "not an SSP package", 1)) from None
    if not (target / SSD_FILE).is_file():
        msg = f"{ssp.name}: no {SSD_FILE} in the package"
        raise SspError(msg)


def _read(ssp: Path, target: Path) -> System:
    """Extract, parse and check the package (see :func:`read_ssp`)."""
    _extract(ssp, target)
    tree, problem = parse_xml(target / SSD_FILE, f"{ssp.name}, {SSD_FILE}")
    if tree is None:
        raise SspError(problem)
    reader = Checker(ssp, target)
    system = reader.read(tree)
    if reader.problems or system is None:
        raise SspError("\n".join(reader.problems), reader.problems)
    return system
