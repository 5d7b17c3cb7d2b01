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
builder (``bicycle_fmi.system.write``): :func:`write_ssp` and
:func:`write_ssv` here are its functions, with its parameters, raising
:class:`~cosim.errors.SspError` where it raises ``SystemPackageError``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from bicycle_fmi.system import write as _write
from bicycle_fmi.system.ssp import SCHEMA_DIR, Connection, SystemPackageError

from cosim.errors import SspError

from .model import Component, Connector, System
from .read import read_ssp, read_ssv

__all__ = ["SCHEMA_DIR", "Component", "Connection", "Connector", "System", "read_ssp", "read_ssv",
           "write_ssp", "write_ssv"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _raising_ssp_error(write: Callable[_P, _R]) -> Callable[_P, _R]:
    """``write`` (a writer of ``bicycle_fmi.system.write``), raising SspError for its SystemPackageError."""
    @functools.wraps(write)
    def call(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return write(*args, **kwargs)
        except SystemPackageError as err:
            raise SspError(str(err), err.problems) from None

    return call


write_ssp = _raising_ssp_error(_write.write_ssp)
write_ssv = _raising_ssp_error(_write.write_ssv)
