"""The SSP 1.0 system package: its vocabulary and the checks that writing and reading share.

Namespaces and file names, the SSP types and what FMI types they stand
for, XML helpers (qualified names, the SSP 1.0 schemas FMPy bundles), and
the consistency of connections and parameter values with the FMUs' model
descriptions: :func:`connection_problems` and :func:`parameter_problem`,
used by :mod:`.write` before it writes a package and by the master's
reader (``cosim.ssp``) when it reads one.  Every problem is one line that
names the file and the element::

    BicycleRider.ssp, connection 4: no output 'rol' on 'bicycle'
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import fmpy
from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ScalarVariable
from lxml import etree

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

__all__ = ["COMPATIBLE", "FMU_TYPE", "NSMAP", "OMS_ANNOTATION", "OMS_NS", "OSP_ANNOTATION", "SCHEMA_DIR",
           "SSD_FILE", "SSV_FILE", "SSV_TYPE", "Connection", "SystemPackageError", "Value", "Variables",
           "article", "connection_problems", "format_real", "model_problems", "parameter_problem", "q",
           "read_model", "schema_problems", "unit_of", "xml_bytes"]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
NSMAP = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS}
PREFIX = {uri: prefix for prefix, uri in NSMAP.items()}

SSD_FILE = "SystemStructure.ssd"
SSV_FILE = "resources/parameters.ssv"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
OSP_ANNOTATION = "com.opensimulationplatform"
# OMSimulator takes a system's kind (its master) only from its own annotation of the system, which it
# reads by the literal names oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster
OMS_NS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
OMS_ANNOTATION = "org.openmodelica"
GENERATION_TOOL = "bicycle_fmi.system (bicycle-fmu)"

SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"

# FMI causality -> connector kind (local and independent variables get no connector)
KINDS = {"input": "input", "output": "output", "parameter": "parameter",
          "calculatedParameter": "calculatedParameter"}
# FMI types a connector or parameter value of each SSP type can stand for
COMPATIBLE = {"Real": {"Real"}, "Integer": {"Integer", "Enumeration"}, "Boolean": {"Boolean"},
               "String": {"String"}, "Enumeration": {"Enumeration"}, "Binary": set()}
SSP_TYPES = tuple(COMPATIBLE)
# FMI type -> SSP type of its connector or parameter value
SSP_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
             "String": "String"}
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

Value = float | int | bool | str


class SystemPackageError(ValueError):
    """A system package, or what it is written from, is inconsistent: ``problems`` lists each, one line."""

    def __init__(self, problems: Sequence[str]) -> None:
        super().__init__("\n".join(problems))
        self.problems = list(problems)


class Connection(NamedTuple):
    """A connection: an output of one component drives an input of another."""

    from_component: str
    from_var: str
    to_component: str
    to_var: str



# -- model descriptions against connections and parameters -----------------------------------

Variables = dict[str, ScalarVariable]


def article(word: str) -> str:
    """``word`` with its indefinite article."""
    return f"an {word}" if word[:1] in "aeiou" else f"a {word}"


def unit_of(var: ScalarVariable) -> str | None:
    """The unit of a variable (its own, else its declared type's)."""
    unit = getattr(var, "unit", None)
    if not unit and var.declaredType is not None:
        unit = getattr(var.declaredType, "unit", None)
    return unit or None


def endpoint(variables: Variables | None, component: str, name: str,
              role: str) -> tuple[ScalarVariable | None, str | None]:
    """The variable at one end of a connection, or the problem with it.

    ``variables`` is None when the component's FMU could not be read (that
    is reported once, elsewhere).
    """
    if variables is None:
        return None, None
    var = variables.get(name)
    if var is None:
        return None, f"no {role} {name!r} on {component!r}"
    if var.causality != role:
        return None, f"{name!r} on {component!r} is {article(var.causality)}, not {article(role)}"
    return var, None


def connection_problems(where: str, connections: Sequence[Connection],
                         models: Mapping[str, Variables | None],
                         declared: Mapping[str, Mapping[str, object]] | None = None,
                         found: Mapping[int, list[str]] | None = None) -> list[str]:
    """Problems of the connections, each prefixed ``{where}, connection {i}``.

    ``models`` maps every component name to its variables (None: FMU
    unreadable, reported elsewhere); when reading, ``declared`` maps it to
    the connectors its SSD declares and ``found`` gives problems already
    found in connection ``i`` (listed first).
    """
    problems: list[str] = []
    driven: dict[tuple[str, str], int] = {}
    for i, c in enumerate(connections, start=1):
        at = f"{where}, connection {i}"
        problems += [f"{at}: {p}" for p in (found or {}).get(i, [])]
        ends: list[ScalarVariable | None] = []
        for component, name, role in ((c.from_component, c.from_var, "output"),
                                      (c.to_component, c.to_var, "input")):
            if component not in models:
                problems.append(f"{at}: no component {component!r}")
                ends.append(None)
                continue
            var, problem = endpoint(models[component], component, name, role)
            if problem:
                problems.append(f"{at}: {problem}")
            elif var is not None and declared is not None and name not in declared.get(component, {}):
                problems.append(f"{at}: {component!r} declares no connector {name!r} in {SSD_FILE}")
            ends.append(var)
        out, inp = ends
        if out is not None and inp is not None:
            source, target = f"{c.from_component}.{c.from_var}", f"{c.to_component}.{c.to_var}"
            if out.type != inp.type:
                problems.append(f"{at}: type mismatch: {source} is {out.type}, {target} is {inp.type}")
            elif unit_of(out) and unit_of(inp) and unit_of(out) != unit_of(inp):
                problems.append(f"{at}: unit mismatch: {source} is in {unit_of(out)}, "
                                f"{target} in {unit_of(inp)} (unit conversion is not supported)")
        key = (c.to_component, c.to_var)
        if key in driven:
            problems.append(f"{at}: input {c.to_var!r} on {c.to_component!r} is already driven "
                            f"by connection {driven[key]}")
        else:
            driven[key] = i
    return problems


def parameter_problem(variables: Variables | None, component: str, name: str,
                       kind: str) -> str | None:
    """The problem with setting parameter ``name`` (SSP type ``kind``) on ``component``."""
    if variables is None:
        return None
    var = variables.get(name)
    if var is None:
        return f"no parameter {name!r} on {component!r}"
    if var.causality not in ("parameter", "input"):
        return f"{name!r} on {component!r} is {article(var.causality)}, not a parameter"
    if var.variability == "constant":
        return f"{name!r} on {component!r} is a constant"
    if var.type not in COMPATIBLE.get(kind, set()):
        return f"{name!r} on {component!r} is {var.type}, the parameter set gives {kind}"
    return None


# -- XML helpers ------------------------------------------------------------------------------

def q(prefix: str, tag: str) -> str:
    """The qualified name of ``tag`` in the namespace of ``prefix`` (``ssd``, ``ssc``, ``ssv``, ``osp``)."""
    return f"{{{NSMAP[prefix]}}}{tag}"


@cache
def xsd_schema(name: str) -> etree.XMLSchema:
    """One of the SSP 1.0 schemas FMPy bundles, by file name."""
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / name)))


def schema_problems(tree: etree._ElementTree, schema: str, where: str) -> list[str]:
    """XSD violations of ``tree``, one line each."""
    xsd = xsd_schema(schema)
    if xsd.validate(tree):
        return []
    return [f"{where} line {e.line}: {' '.join(e.message.split())}" for e in xsd.error_log]


def format_real(value: float) -> str:
    """A float as an xs:double that reads back to the same value."""
    return repr(float(value))


def model_problems(model: ModelDescription, where: str) -> list[str]:
    """What the master does not support in this model description (FMI 1.0 or 3.0, no co-simulation)."""
    problems = []
    if not str(model.fmiVersion).startswith("2."):
        problems.append(f"{where}: FMI {model.fmiVersion} is not supported (only FMI 2.0)")
    if model.coSimulation is None:
        problems.append(f"{where}: the FMU does not support co-simulation")
    return problems


def read_model(fmu: Path, where: str) -> tuple[ModelDescription | None, str | None]:
    """The model description of ``fmu``, or the one-line problem reading it."""
    try:
        return read_model_description(str(fmu)), None
    except Exception as err:  # noqa: BLE001 - any unreadable FMU is one problem
        return None, f"{where}: cannot read the model description: {' '.join(str(err).split())}"


def xml_bytes(tree: etree._ElementTree) -> bytes:
    """The document with a double-quoted XML declaration (what every SSP reader parses)."""
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + etree.tostring(tree, encoding="UTF-8", pretty_print=True))
