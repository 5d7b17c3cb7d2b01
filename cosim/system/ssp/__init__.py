"""SSP 1.0 packages (``.ssp``) of the bicycle-rider system: read and validate; write through the FMI layer.

:func:`read_ssp` extracts a package and returns a :class:`System`.  Like
FMPy's ``ValidationError(problems)`` it checks everything in one pass (the
XSD, then consistency with the FMUs: components, connectors, connections,
parameter bindings) and raises one :class:`~cosim.errors.SspError` listing
every problem, one line each, naming the file and the element::

    BicycleRider.ssp, connection 4: no output 'rol' on 'bicycle'

A package that is not a zip file, or whose ``SystemStructure.ssd`` is not
well-formed XML, gives a one-line error naming the file.

Supported subset (anything else is reported as a problem, not ignored):
FMU components (no nested systems, no signal dictionaries), connections
between component connectors without transformations, parameter bindings
from ``.ssv`` files or inline ``ParameterValues`` without prefix or
parameter mapping, and the OSP fixed-step algorithm.  As libcosim reads
the XML without namespaces, the namespace prefixes must be ``ssd``, ``ssc``,
``ssv`` and ``osp``.

The modules: :mod:`.model` (the system read), :mod:`.parse` (XML and
parameter values), :mod:`.validate` (the one-pass check against the FMUs),
:mod:`.read` (extract, parse, validate).  Writing lives beside the FMUs'
builder (``bicycle_fmi.system.write``); :func:`write_ssp` and
:func:`write_ssv` here call it and raise :class:`~cosim.errors.SspError`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from bicycle_fmi.system import write as _write
from bicycle_fmi.system.ssp import SCHEMA_DIR, Connection, SystemPackageError, Value

from cosim.errors import SspError

from .model import Component, Connector, System
from .read import read_ssp, read_ssv

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping, Sequence

__all__ = ["SCHEMA_DIR", "Component", "Connection", "Connector", "System", "read_ssp", "read_ssv",
           "write_ssp", "write_ssv"]


def _ssp_error(err: SystemPackageError) -> SspError:
    return SspError(str(err), err.problems)


def write_ssp(path: str | Path, components: Mapping[str, str | Path],
              connections: Iterable[Sequence[str]], parameter_set: Mapping[str, Any] | None = None,
              bound_to: Iterable[str] | None = None, start_time: float = 0.0, stop_time: float = 10.0,
              step_size: float = 0.01, description: str | None = None, *,
              system_name: str = "BicycleRider", parameter_set_name: str = "parameters",
              more_sets: Sequence[tuple[str, Mapping[str, Any], Iterable[str]]] = ()) -> Path:
    """Write an SSP 1.0 package (``bicycle_fmi.system.write.write_ssp``, whose parameters it takes).

    Raises
    ------
    SspError
        Listing every problem; nothing is written.
    """
    try:
        return _write.write_ssp(path, components, connections, parameter_set, bound_to, start_time, stop_time,
                                step_size, description, system_name=system_name,
                                parameter_set_name=parameter_set_name, more_sets=more_sets)
    except SystemPackageError as err:
        raise _ssp_error(err) from None


def write_ssv(path: str | Path, name: str, values: Mapping[str, Value], *, description: str | None = None,
              author: str | None = None) -> Path:
    """Write a stand-alone ``.ssv`` parameter set (``bicycle_fmi.system.write.write_ssv``).

    Raises
    ------
    SspError
        If a value is of no SSP type, or the result is not valid.
    """
    try:
        return _write.write_ssv(path, name, values, description=description, author=author)
    except SystemPackageError as err:
        raise _ssp_error(err) from None
