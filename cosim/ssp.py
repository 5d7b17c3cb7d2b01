"""SSP 1.0 packages (``.ssp``) of the bicycle-rider system: write, read and validate.

:func:`write_ssp` packs FMUs, their connections and one parameter set into
an ``.ssp`` zip: ``SystemStructure.ssd`` (every component's connectors,
read from the FMUs' model descriptions, with types and units; the
connections; a ``DefaultExperiment`` carrying the step size as the OSP
annotation that libcosim reads), ``resources/<Name>.fmu`` and
``resources/parameters.ssv`` (one parameter set bound to the components
named).  Both XML files validate against the SSP 1.0 schemas that FMPy
bundles (``fmpy/ssp/schema``).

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
"""

from __future__ import annotations

import math
import numbers
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple
from urllib.parse import quote, unquote, urlsplit

import fmpy
from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ScalarVariable
from lxml import etree

from .errors import ArchiveError, SspError

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping, Sequence

__all__ = ["Component", "Connection", "Connector", "System", "read_ssp", "read_ssv", "write_ssp", "write_ssv"]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
NSMAP = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS, "osp": OSP_NS}
_PREFIX = {uri: prefix for prefix, uri in NSMAP.items()}

SSD_FILE = "SystemStructure.ssd"
SSV_FILE = "resources/parameters.ssv"
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSV_TYPE = "application/x-ssp-parameter-set"
OSP_ANNOTATION = "com.opensimulationplatform"
GENERATION_TOOL = "cosim.ssp (bicycle-fmu)"

SCHEMA_DIR = Path(fmpy.__file__).parent / "ssp" / "schema"

# FMI causality -> connector kind (local and independent variables get no connector)
_KINDS = {"input": "input", "output": "output", "parameter": "parameter",
          "calculatedParameter": "calculatedParameter"}
# FMI types a connector or parameter value of each SSP type can stand for
_COMPATIBLE = {"Real": {"Real"}, "Integer": {"Integer", "Enumeration"}, "Boolean": {"Boolean"},
               "String": {"String"}, "Enumeration": {"Enumeration"}, "Binary": set()}
_SSP_TYPES = tuple(_COMPATIBLE)
# FMI type -> SSP type of its connector or parameter value
_SSP_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
             "String": "String"}
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

Value = float | int | bool | str


class Connection(NamedTuple):
    """A connection: an output of one component drives an input of another."""

    from_component: str
    from_var: str
    to_component: str
    to_var: str


@dataclass(frozen=True)
class Connector:
    """A connector of a component as ``SystemStructure.ssd`` declares it.

    ``type`` is ``Real``, ``Integer``, ``Boolean``, ``String``, ``Enumeration``
    or ``Binary`` (None: not given); ``unit`` is None where not given.
    """

    name: str
    kind: str
    type: str | None
    unit: str | None = None


@dataclass
class Component:
    """An FMU component of the system.

    ``source`` is the URI the SSD gives, ``fmu`` the extracted file,
    ``parameters`` the values of its parameter bindings (in binding order,
    a later binding overriding an earlier one), ``model`` its model
    description.
    """

    name: str
    source: str
    fmu: Path
    parameters: dict[str, Value] = field(default_factory=dict)
    connectors: dict[str, Connector] = field(default_factory=dict)
    model: ModelDescription | None = field(default=None, repr=False)


@dataclass
class System:
    """An SSP system read by :func:`read_ssp`.

    ``stop_time`` is None where the ``DefaultExperiment`` gives none;
    ``step_size`` comes from the OSP ``FixedStepAlgorithm`` annotation (None
    without one); ``unzip_dir`` is the folder the package was extracted to.
    """

    name: str
    components: dict[str, Component]
    connections: list[Connection]
    start_time: float
    stop_time: float | None
    step_size: float | None
    description: str | None
    path: Path
    unzip_dir: Path

    @property
    def fmus(self) -> dict[str, Path]:
        """Component name -> extracted FMU file."""
        return {name: c.fmu for name, c in self.components.items()}

    @property
    def parameters(self) -> dict[str, dict[str, Value]]:
        """Component name -> its parameter values from the bindings."""
        return {name: dict(c.parameters) for name, c in self.components.items()}


# -- shared checks: model descriptions against connections and parameters ---------------------

_Variables = dict[str, ScalarVariable]


def _a(word: str) -> str:
    """``word`` with its indefinite article."""
    return f"an {word}" if word[:1] in "aeiou" else f"a {word}"


def _unit(var: ScalarVariable) -> str | None:
    """The unit of a variable (its own, else its declared type's)."""
    unit = getattr(var, "unit", None)
    if not unit and var.declaredType is not None:
        unit = getattr(var.declaredType, "unit", None)
    return unit or None


def _endpoint(variables: _Variables | None, component: str, name: str,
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
        return None, f"{name!r} on {component!r} is {_a(var.causality)}, not {_a(role)}"
    return var, None


def _connection_problems(where: str, connections: Sequence[Connection],
                         models: Mapping[str, _Variables | None],
                         declared: Mapping[str, Mapping[str, Connector]] | None = None,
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
            var, problem = _endpoint(models[component], component, name, role)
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
            elif _unit(out) and _unit(inp) and _unit(out) != _unit(inp):
                problems.append(f"{at}: unit mismatch: {source} is in {_unit(out)}, "
                                f"{target} in {_unit(inp)} (unit conversion is not supported)")
        key = (c.to_component, c.to_var)
        if key in driven:
            problems.append(f"{at}: input {c.to_var!r} on {c.to_component!r} is already driven "
                            f"by connection {driven[key]}")
        else:
            driven[key] = i
    return problems


def _parameter_problem(variables: _Variables | None, component: str, name: str,
                       kind: str) -> str | None:
    """The problem with setting parameter ``name`` (SSP type ``kind``) on ``component``."""
    if variables is None:
        return None
    var = variables.get(name)
    if var is None:
        return f"no parameter {name!r} on {component!r}"
    if var.causality not in ("parameter", "input"):
        return f"{name!r} on {component!r} is {_a(var.causality)}, not a parameter"
    if var.variability == "constant":
        return f"{name!r} on {component!r} is a constant"
    if var.type not in _COMPATIBLE.get(kind, set()):
        return f"{name!r} on {component!r} is {var.type}, the parameter set gives {kind}"
    return None


# -- XML helpers ------------------------------------------------------------------------------

def _q(prefix: str, tag: str) -> str:
    return f"{{{NSMAP[prefix]}}}{tag}"


@cache
def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(SCHEMA_DIR / name)))


def _schema_problems(tree: etree._ElementTree, schema: str, where: str) -> list[str]:
    """XSD violations of ``tree``, one line each."""
    xsd = _schema(schema)
    if xsd.validate(tree):
        return []
    return [f"{where} line {e.line}: {' '.join(e.message.split())}" for e in xsd.error_log]


def _prefix_problems(tree: etree._ElementTree, where: str) -> list[str]:
    """Elements of the SSP and OSP namespaces under other prefixes than libcosim reads."""
    wrong: dict[str, str] = {}
    for element in tree.iter(etree.Element):
        uri = etree.QName(element).namespace
        if uri in _PREFIX and element.prefix != _PREFIX[uri]:
            wrong.setdefault(uri, element.prefix or "(none)")
    return [f"{where}: namespace {uri} has the prefix {prefix}, but libcosim reads only "
            f"{_PREFIX[uri]!r}" for uri, prefix in wrong.items()]


def _parse(path: Path, where: str) -> tuple[etree._ElementTree | None, str | None]:
    """Parse an XML file (no network, no entities); the tree or a one-line problem."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    try:
        return etree.parse(str(path), parser), None
    except etree.XMLSyntaxError as err:
        return None, f"{where}: malformed XML: {' '.join(str(err).split())}"
    except OSError as err:
        return None, f"{where}: cannot read: {err}"


def _number(text: str | None) -> float | None:
    try:
        value = float(text) if text is not None else None
    except ValueError:
        return None
    return value if value is not None and math.isfinite(value) else None


def _format(value: float) -> str:
    """A float as an xs:double that reads back to the same value."""
    return repr(float(value))


def _model_problems(model: ModelDescription, where: str) -> list[str]:
    problems = []
    if not str(model.fmiVersion).startswith("2."):
        problems.append(f"{where}: FMI {model.fmiVersion} is not supported (only FMI 2.0)")
    if model.coSimulation is None:
        problems.append(f"{where}: the FMU does not support co-simulation")
    return problems


def _read_model(fmu: Path, where: str) -> tuple[ModelDescription | None, str | None]:
    try:
        return read_model_description(str(fmu)), None
    except Exception as err:  # noqa: BLE001 - any unreadable FMU is one problem
        return None, f"{where}: cannot read the model description: {' '.join(str(err).split())}"


# -- writing ----------------------------------------------------------------------------------

def _connector(parent: etree._Element, var: ScalarVariable, units: set[str]) -> None:
    connector = etree.SubElement(parent, _q("ssd", "Connector"), name=var.name,
                                 kind=_KINDS[var.causality])
    typed = etree.SubElement(connector, _q("ssc", var.type))
    unit = _unit(var)
    if var.type == "Real" and unit in units:
        typed.set("unit", unit)


def _unit_definitions(models: Mapping[str, ModelDescription], where: str) -> tuple[dict[str, Any], list[str]]:
    """Unit name -> fmpy BaseUnit, from every model; conflicting definitions are problems."""
    units: dict[str, Any] = {}
    owner: dict[str, str] = {}
    problems: list[str] = []
    for component, model in models.items():
        for unit in model.unitDefinitions:
            base = unit.baseUnit
            key = tuple(getattr(base, k, 0) for k in (*_BASE_UNITS, "factor", "offset")) if base else None
            if unit.name not in units:
                units[unit.name], owner[unit.name] = (key, base), component
            elif units[unit.name][0] != key:
                problems.append(f"{where}: unit {unit.name!r} is defined differently by "
                                f"{owner[unit.name]!r} and {component!r}")
    return {name: base for name, (_, base) in units.items()}, problems


def _unit_element(parent: etree._Element, name: str, base: Any) -> None:
    unit = etree.SubElement(parent, _q("ssc", "Unit"), name=name)
    attributes = {}
    if base is not None:
        attributes = {k: str(getattr(base, k)) for k in _BASE_UNITS if getattr(base, k, 0)}
        if getattr(base, "factor", 1.0) != 1.0:
            attributes["factor"] = _format(base.factor)
        if getattr(base, "offset", 0.0) != 0.0:
            attributes["offset"] = _format(base.offset)
    etree.SubElement(unit, _q("ssc", "BaseUnit"), attributes)


def _ssv_value(var: ScalarVariable, value: Any) -> tuple[str, str] | str:
    """(ssv element, attribute text) for a parameter value, or the problem with it."""
    if var.type == "Real":
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            return f"value {value!r} is not a finite number"
        return "Real", _format(value)
    if var.type in ("Integer", "Enumeration"):
        if (isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value)
                or value != int(value)):
            return f"value {value!r} is not an integer"
        return "Integer", str(int(value))
    if var.type == "Boolean":
        if value not in (True, False):
            return f"value {value!r} is not a boolean"
        return "Boolean", "true" if value else "false"
    return "String", str(value)


def _ssv_entry(at: str, parameter: str, value: Any, bound: list[tuple[str, _Variables | None]],
               problems: list[str]) -> tuple[str, str, str] | None:
    """(name, ssv type, value text) of one parameter bound to components; problems appended."""
    entry: tuple[str, str, str] | None = None
    for name, variables in bound:
        var = None if variables is None else variables.get(parameter)
        kind = entry[1] if entry else _SSP_KIND.get(var.type, "Real") if var is not None else "Real"
        problem = _parameter_problem(variables, name, parameter, kind)
        if problem:
            problems.append(f"{at}: {problem}")
        elif var is not None and entry is None:
            converted = _ssv_value(var, value)
            if isinstance(converted, str):
                problems.append(f"{at}: {converted}")
                return None
            entry = (parameter, *converted)
    return entry


def _parameter_set(name: str, entries: Iterable[tuple[str, str, str]]) -> etree._ElementTree:
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": SSV_NS}, version="1.0", name=name,
                         generationTool=GENERATION_TOOL)
    parameters = etree.SubElement(root, _q("ssv", "Parameters"))
    for parameter, kind, text in entries:
        element = etree.SubElement(parameters, _q("ssv", "Parameter"), name=parameter)
        etree.SubElement(element, _q("ssv", kind), value=text)
    return etree.ElementTree(root)


def _xml_bytes(tree: etree._ElementTree) -> bytes:
    """The document with a double-quoted XML declaration (what every SSP reader parses)."""
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + etree.tostring(tree, encoding="UTF-8", pretty_print=True))


def write_ssp(path: str | Path, components: Mapping[str, str | Path],
              connections: Iterable[Sequence[str]], parameter_set: Mapping[str, Any] | None = None,
              bound_to: Iterable[str] | None = None, start_time: float = 0.0, stop_time: float = 10.0,
              step_size: float = 0.01, description: str | None = None, *,
              system_name: str = "BicycleRider", parameter_set_name: str = "parameters") -> Path:
    """Write an SSP 1.0 package and return its path.

    Parameters
    ----------
        path                the ``.ssp`` file to write (replaced if it exists)
        components          component name -> FMU file; each FMU goes in as
                            ``resources/<file name>``
        connections         (from_component, from_var, to_component, to_var):
                            an output driving an input
        parameter_set       parameter name -> value, written as one ``.ssv``
                            (None: no parameter set)
        bound_to            components the parameter set is bound to (None: all)
        start_time, stop_time   the ``DefaultExperiment`` [s]
        step_size           the OSP ``FixedStepAlgorithm`` base step [s]
        description         the system's description (None: none)
        system_name         name of the SSD and of its system
        parameter_set_name  name of the parameter set

    Nothing is written if anything is inconsistent: :class:`SspError` lists
    every problem (unknown FMUs, variables, directions, types, parameters).
    """
    path = Path(path)
    where = path.name
    connections = [Connection(*c) for c in connections]
    problems: list[str] = []
    if not (math.isfinite(start_time) and math.isfinite(stop_time) and stop_time > start_time):
        problems.append(f"{where}, DefaultExperiment: stop time {stop_time!r} must be finite "
                        f"and after the start time {start_time!r}")
    if not (math.isfinite(step_size) and step_size > 0):
        problems.append(f"{where}, DefaultExperiment: step size {step_size!r} must be positive")

    # the FMUs and their model descriptions
    models: dict[str, ModelDescription] = {}
    variables: dict[str, _Variables | None] = {}
    resources: dict[str, tuple[str, Path]] = {}  # component -> (resource name, file)
    by_resource: dict[str, Path] = {}
    for name, fmu_file in components.items():
        at = f"{where}, component {name!r}"
        fmu = Path(fmu_file)
        variables[name] = None
        if not name:
            problems.append(f"{where}: a component has an empty name")
        if not fmu.is_file():
            problems.append(f"{at}: FMU file {fmu} not found")
            continue
        resource = f"resources/{fmu.name}"
        if resource in by_resource and by_resource[resource].resolve() != fmu.resolve():
            problems.append(f"{at}: another FMU is already called {fmu.name} ({by_resource[resource]})")
            continue
        by_resource[resource] = fmu
        resources[name] = (resource, fmu)
        model, problem = _read_model(fmu, at)
        if model is None:
            problems.append(problem)
            continue
        problems += _model_problems(model, at)
        models[name] = model
        variables[name] = {v.name: v for v in model.modelVariables}

    problems += _connection_problems(where, connections, variables)

    # the parameter set
    bound = list(components) if bound_to is None else list(bound_to)
    entries: list[tuple[str, str, str]] = []
    if parameter_set is not None:
        problems += [f"{where}, {SSV_FILE}: bound to {name!r}, which is no component"
                     for name in bound if name not in components]
        for parameter, value in parameter_set.items():
            entry = _ssv_entry(f"{where}, {SSV_FILE}, parameter {parameter!r}", parameter, value,
                               [(name, variables[name]) for name in bound if name in components],
                               problems)
            if entry is not None:
                entries.append(entry)
    elif bound_to is not None and list(bound_to):
        problems.append(f"{where}: bound_to is given but there is no parameter set")

    unit_defs, unit_problems = _unit_definitions(models, where)
    problems += unit_problems
    if problems:
        error = SspError("\n".join(problems))
        error.problems = problems
        raise error

    # SystemStructure.ssd
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=NSMAP, version="1.0",
                         name=system_name, generationTool=GENERATION_TOOL)
    system = etree.SubElement(root, _q("ssd", "System"), name=system_name)
    if description:
        system.set("description", description)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    used_units: set[str] = set()
    for name, model in models.items():
        component = etree.SubElement(elements, _q("ssd", "Component"), name=name, type=FMU_TYPE,
                                     source=quote(resources[name][0]))
        declared = [v for v in model.modelVariables
                    if v.causality in _KINDS and v.type in ("Real", "Integer", "Boolean", "String")]
        if declared:
            connectors = etree.SubElement(component, _q("ssd", "Connectors"))
            for var in declared:
                _connector(connectors, var, set(unit_defs))
                if var.type == "Real" and _unit(var) in unit_defs:
                    used_units.add(_unit(var))
        if parameter_set is not None and name in bound:
            bindings = etree.SubElement(component, _q("ssd", "ParameterBindings"))
            etree.SubElement(bindings, _q("ssd", "ParameterBinding"), type=SSV_TYPE, source=SSV_FILE)
    if connections:
        links = etree.SubElement(system, _q("ssd", "Connections"))
        for c in connections:
            etree.SubElement(links, _q("ssd", "Connection"), startElement=c.from_component,
                             startConnector=c.from_var, endElement=c.to_component, endConnector=c.to_var)
    if used_units:
        units = etree.SubElement(root, _q("ssd", "Units"))
        for name in sorted(used_units):
            _unit_element(units, name, unit_defs[name])
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=_format(start_time),
                                  stopTime=_format(stop_time))
    annotation = etree.SubElement(etree.SubElement(experiment, _q("ssd", "Annotations")),
                                  _q("ssc", "Annotation"), type=OSP_ANNOTATION)
    algorithm = etree.SubElement(annotation, _q("osp", "Algorithm"))
    etree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=_format(step_size))
    ssd = etree.ElementTree(root)
    ssv = _parameter_set(parameter_set_name, entries) if parameter_set is not None else None

    # our own output must be valid: check it the way read_ssp would
    problems = _schema_problems(ssd, "SystemStructureDescription.xsd", f"{where}, {SSD_FILE}")
    if ssv is not None:
        problems += _schema_problems(ssv, "SystemStructureParameterValues.xsd", f"{where}, {SSV_FILE}")
    if problems:  # pragma: no cover - a bug of this module
        raise SspError("\n".join(problems))

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(SSD_FILE, _xml_bytes(ssd))
            if ssv is not None:
                zf.writestr(SSV_FILE, _xml_bytes(ssv))
            for resource, fmu in by_resource.items():
                zf.write(fmu, resource, compress_type=zipfile.ZIP_STORED)
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# -- reading ----------------------------------------------------------------------------------

def _local_file(base: Path, uri: str) -> Path | None:
    """The file a relative URI reference names under ``base`` (None: not a relative reference)."""
    parts = urlsplit(uri)
    if parts.scheme or parts.netloc or parts.query or parts.fragment or not parts.path:
        return None
    if parts.path.startswith("/"):
        return None
    target = (base / unquote(parts.path)).resolve()
    return target if target.is_relative_to(base.resolve()) else None


def _typed_child(element: etree._Element, namespace: str) -> etree._Element | None:
    """The first child that is one of the SSP types (Real, Integer, ...) in ``namespace``."""
    for child in element:
        qname = etree.QName(child)
        if qname.namespace == namespace and qname.localname in _SSP_TYPES:
            return child
    return None


def _ssv_parameter(element: etree._Element) -> tuple[str, Value] | str:
    """(SSP type, value) of an ``ssv:Parameter``, or the problem with it."""
    typed = _typed_child(element, SSV_NS)
    if typed is None:
        return "no value"
    kind, text = etree.QName(typed).localname, typed.get("value")
    if text is None:
        return f"no value attribute on {kind}"
    if kind == "Real":
        value = _number(text)
        return (kind, value) if value is not None else f"value {text!r} is not a finite number"
    if kind == "Integer":
        try:
            return kind, int(text.strip())
        except ValueError:
            return f"value {text!r} is not an integer"
    if kind == "Boolean":
        flag = text.strip()
        if flag in ("true", "1", "false", "0"):
            return kind, flag in ("true", "1")
        return f"value {text!r} is not a boolean"
    if kind in ("String", "Enumeration"):
        return kind, text
    return f"{kind} values are not supported"


def _ssv_entries(path: Path, where: str) -> tuple[list[tuple[str, str, Value | None]] | None, list[str]]:
    """The parameters of an ``.ssv`` file, and its problems (one line each).

    The parameters are (name, SSP type, value), value None after a problem;
    None where the file is no parameter set.
    """
    tree, problem = _parse(path, where)
    if tree is None:
        return None, [problem or f"{where}: cannot read"]
    problems = _schema_problems(tree, "SystemStructureParameterValues.xsd", where)
    problems += _prefix_problems(tree, where)
    root = tree.getroot()
    if root.tag != _q("ssv", "ParameterSet"):
        if not problems:
            problems.append(f"{where}: the root element is not ssv:ParameterSet")
        return None, problems
    return _parameter_entries(root, where, problems), problems


def _parameter_entries(parameter_set: etree._Element, where: str,
                       problems: list[str]) -> list[tuple[str, str, Value | None]]:
    """(name, SSP type, value) of every parameter of an ``ssv:ParameterSet``.

    The value is None after a problem, which is appended to ``problems``.
    """
    out: list[tuple[str, str, Value | None]] = []
    container = parameter_set.find(_q("ssv", "Parameters"))
    for parameter in () if container is None else container.iterfind(_q("ssv", "Parameter")):
        name = parameter.get("name", "")
        parsed = _ssv_parameter(parameter)
        if isinstance(parsed, str):
            problems.append(f"{where}, parameter {name!r}: {parsed}")
            out.append((name, "", None))
        else:
            out.append((name, *parsed))
    return out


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
    entries, problems = _ssv_entries(path, str(path))
    names = [name for name, _, _ in entries or ()]
    problems += [f"{path}: parameter {name!r} is given twice" for name in sorted(set(names))
                 if names.count(name) > 1]
    if problems or entries is None:
        raise SspError("\n".join(problems))
    return {name: value for name, _, value in entries if value is not None}


def write_ssv(path: str | Path, name: str, values: Mapping[str, Value], *, description: str | None = None,
              author: str | None = None) -> Path:
    """Write a stand-alone ``.ssv`` parameter set (validated against the SSP 1.0 schema).

    Real values are written so that they read back to the same float.
    """
    kinds = {bool: "Boolean", int: "Integer", float: "Real", str: "String"}
    entries = []
    for parameter, value in values.items():
        kind = kinds.get(type(value))
        if kind is None:
            msg = f"{path}: parameter {parameter!r} = {value!r}: not a Real, Integer, Boolean or String"
            raise SspError(msg)
        text = _format(value) if kind == "Real" else str(value).lower() if kind == "Boolean" else str(value)
        entries.append((parameter, kind, text))
    tree = _parameter_set(name, entries)
    root = tree.getroot()
    for attribute, text in (("description", description), ("author", author)):
        if text is not None:
            root.set(attribute, text)
    problems = _schema_problems(tree, "SystemStructureParameterValues.xsd", str(path))
    if problems:
        raise SspError("\n".join(problems))
    path = Path(path)
    path.write_bytes(_xml_bytes(tree))
    return path


class _Reader:
    """One pass over an extracted package, gathering every problem."""

    def __init__(self, ssp: Path, unzip_dir: Path) -> None:
        self.ssp = ssp
        self.where = ssp.name
        self.dir = unzip_dir
        self.problems: list[str] = []
        self._ssv: dict[Path, list[tuple[str, str, Value | None]] | None] = {}
        self._units: set[str] = set()

    def read(self, tree: etree._ElementTree) -> System | None:
        ssd_where = f"{self.where}, {SSD_FILE}"
        self.problems += _schema_problems(tree, "SystemStructureDescription.xsd", ssd_where)
        self.problems += _prefix_problems(tree, ssd_where)
        root = tree.getroot()
        self._units = {u.get("name") for u in root.iterfind(f"{_q('ssd', 'Units')}/{_q('ssc', 'Unit')}")}
        system = root.find(_q("ssd", "System"))
        if system is None:
            if not self.problems:
                self.problems.append(f"{ssd_where}: no System element")
            return None
        components = self._components(system)
        connections = self._connections(system, components)
        start, stop, step = self._experiment(root)
        return System(name=system.get("name", ""), components=components, connections=connections,
                      start_time=start, stop_time=stop, step_size=step,
                      description=system.get("description"), path=self.ssp, unzip_dir=self.dir)

    # -- components ---------------------------------------------------------------------------
    def _components(self, system: etree._Element) -> dict[str, Component]:
        components: dict[str, Component] = {}
        elements = system.find(_q("ssd", "Elements"))
        for i, element in enumerate(() if elements is None else elements, start=1):
            if not isinstance(element.tag, str):
                continue
            tag = etree.QName(element).localname
            name = element.get("name", "")
            at = f"{self.where}, component {name!r}" if name else f"{self.where}, element {i}"
            if tag != "Component":
                self.problems.append(f"{at}: {tag} elements are not supported (only FMU components)")
                continue
            if name in components:
                self.problems.append(f"{at}: a second component of that name")
                continue
            component = self._component(element, name, at)
            if component is not None:
                components[name] = component
        return components

    def _component(self, element: etree._Element, name: str, at: str) -> Component | None:
        kind = element.get("type", FMU_TYPE)
        if kind != FMU_TYPE:
            self.problems.append(f"{at}: type {kind!r} is not supported (only {FMU_TYPE})")
        if element.get("implementation", "any") == "ModelExchange":
            self.problems.append(f"{at}: implementation ModelExchange is not supported")
        source = element.get("source", "")
        fmu = _local_file(self.dir, source)
        component = Component(name=name, source=source, fmu=fmu or Path(source))
        connectors = element.find(_q("ssd", "Connectors"))
        for connector in () if connectors is None else connectors.iterfind(_q("ssd", "Connector")):
            typed = _typed_child(connector, SSC_NS)
            c = Connector(name=connector.get("name", ""), kind=connector.get("kind", ""),
                          type=None if typed is None else etree.QName(typed).localname,
                          unit=None if typed is None else typed.get("unit"))
            component.connectors[c.name] = c
        if fmu is None:
            self.problems.append(f"{at}: source {source!r} is not a relative path in the package")
        elif not fmu.is_file():
            self.problems.append(f"{at}: FMU {source} not found in the package")
        else:
            component.model, problem = _read_model(fmu, at)
            if problem:
                self.problems.append(problem)
            else:
                self.problems += _model_problems(component.model, at)
        variables = self._variables(component)
        self._check_connectors(component, variables, at)
        self._bindings(element, component, variables, at)
        return component

    @staticmethod
    def _variables(component: Component) -> _Variables | None:
        if component.model is None:
            return None
        return {v.name: v for v in component.model.modelVariables}

    def _check_connectors(self, component: Component, variables: _Variables | None, at: str) -> None:
        for c in component.connectors.values():
            here = f"{at}, connector {c.name!r}"
            if c.type is None:
                self.problems.append(f"{here}: no type (libcosim needs ssc:Real, ssc:Integer, "
                                     "ssc:Boolean or ssc:String)")
            elif c.type not in ("Real", "Integer", "Boolean", "String"):
                self.problems.append(f"{here}: type {c.type} is not supported")
            if c.unit and c.unit not in self._units:
                self.problems.append(f"{here}: unit {c.unit!r} is not defined in the Units of {SSD_FILE}")
            if variables is None:
                continue
            var = variables.get(c.name)
            if var is None:
                self.problems.append(f"{here}: no variable {c.name!r} in {component.source}")
                continue
            if _KINDS.get(var.causality) != c.kind:
                self.problems.append(f"{here}: declared {_a(c.kind)}, but {c.name!r} is "
                                     f"{_a(var.causality)} in {component.source}")
            if c.type is not None and var.type not in _COMPATIBLE.get(c.type, set()):
                self.problems.append(f"{here}: declared {c.type}, but {c.name!r} is {var.type} "
                                     f"in {component.source}")
            if c.unit and c.unit != _unit(var):
                self.problems.append(f"{here}: declared in {c.unit}, but {c.name!r} is in "
                                     f"{_unit(var) or 'no unit'} in {component.source} "
                                     "(unit conversion is not supported)")

    # -- parameter bindings -------------------------------------------------------------------
    def _bindings(self, element: etree._Element, component: Component, variables: _Variables | None,
                  at: str) -> None:
        bindings = element.find(_q("ssd", "ParameterBindings"))
        for j, binding in enumerate(() if bindings is None else
                                    bindings.iterfind(_q("ssd", "ParameterBinding")), start=1):
            here = f"{at}, parameter binding {j}"
            supported = True
            if binding.get("type", SSV_TYPE) != SSV_TYPE:
                self.problems.append(f"{here}: type {binding.get('type')!r} is not supported")
                supported = False
            if binding.get("prefix"):
                self.problems.append(f"{here}: prefix {binding.get('prefix')!r} is not supported")
            if binding.get("sourceBase", "SSD") != "SSD":
                self.problems.append(f"{here}: sourceBase {binding.get('sourceBase')!r} is not supported")
                supported = False
            if binding.find(_q("ssd", "ParameterMapping")) is not None:
                self.problems.append(f"{here}: parameter mappings are not supported")
            source = binding.get("source")
            if not supported:
                continue
            if source is not None:
                ssv = _local_file(self.dir, source)
                if ssv is None:
                    self.problems.append(f"{here}: source {source!r} is not a relative path in the package")
                    continue
                label = source
                parameters = self._ssv_file(ssv, source, here)
            else:
                values = binding.find(_q("ssd", "ParameterValues"))
                inline = None if values is None else values.find(_q("ssv", "ParameterSet"))
                if inline is None:
                    self.problems.append(f"{here}: neither a source nor a ParameterSet")
                    continue
                label = f"component {component.name!r}, parameter binding {j}"
                parameters = _parameter_entries(inline, f"{self.where}, {label}", self.problems)
            for name, kind, value in parameters or ():
                problem = None if value is None else _parameter_problem(variables, component.name,
                                                                        name, kind)
                if problem:
                    self.problems.append(f"{self.where}, {label}, parameter {name!r}: {problem}")
                elif value is not None:
                    component.parameters[name] = value

    def _ssv_file(self, path: Path, source: str, binding: str) -> list[tuple[str, str, Value | None]] | None:
        """The parameters of an .ssv file (problems reported once per file)."""
        if path in self._ssv:
            return self._ssv[path]
        if not path.is_file():
            self.problems.append(f"{binding}: {source} not found in the package")
            self._ssv[path] = None
            return None
        self._ssv[path], problems = _ssv_entries(path, f"{self.where}, {source}")
        self.problems += problems
        return self._ssv[path]

    # -- connections and experiment -----------------------------------------------------------
    def _connections(self, system: etree._Element, components: dict[str, Component]) -> list[Connection]:
        connections: list[Connection] = []
        found: dict[int, list[str]] = {}
        container = system.find(_q("ssd", "Connections"))
        for i, element in enumerate(() if container is None else
                                    container.iterfind(_q("ssd", "Connection")), start=1):
            if element.get("startElement") is None or element.get("endElement") is None:
                found.setdefault(i, []).append("connections to the system's own connectors "
                                               "are not supported")
            if any(etree.QName(child).namespace == SSC_NS for child in element
                   if isinstance(child.tag, str)):
                found.setdefault(i, []).append("transformations are not supported")
            connections.append(Connection(element.get("startElement", ""), element.get("startConnector", ""),
                                          element.get("endElement", ""), element.get("endConnector", "")))
        models = {name: self._variables(c) for name, c in components.items()}
        declared = {name: c.connectors for name, c in components.items()}
        self.problems += _connection_problems(self.where, connections, models, declared, found)
        return connections

    def _experiment(self, root: etree._Element) -> tuple[float, float | None, float | None]:
        at = f"{self.where}, DefaultExperiment"
        experiment = root.find(_q("ssd", "DefaultExperiment"))
        if experiment is None:
            return 0.0, None, None
        start = _number(experiment.get("startTime", "0")) or 0.0
        stop = _number(experiment.get("stopTime"))
        if stop is not None and stop <= start:
            self.problems.append(f"{at}: stop time {stop!r} is not after the start time {start!r}")
        step = None
        for annotation in experiment.iterfind(f"{_q('ssd', 'Annotations')}/{_q('ssc', 'Annotation')}"):
            if annotation.get("type") != OSP_ANNOTATION:
                continue
            algorithm = annotation.find(_q("osp", "Algorithm"))
            if algorithm is None:
                self.problems.append(f"{at}: the {OSP_ANNOTATION} annotation has no osp:Algorithm")
                continue
            for child in algorithm:
                if not isinstance(child.tag, str):
                    continue
                if child.tag != _q("osp", "FixedStepAlgorithm"):
                    self.problems.append(f"{at}: algorithm {etree.QName(child).localname} is not "
                                         "supported (only osp:FixedStepAlgorithm)")
                    continue
                text = child.get("baseStepSize")
                value = _number(text)
                if value is None or value <= 0:
                    self.problems.append(f"{at}: baseStepSize {text!r} is not a positive number")
                else:
                    step = value
        return start, stop, step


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
    """Extract the package within the limits of :func:`cosim.archive.extract`; one line if it fails."""
    from .archive import extract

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
    tree, problem = _parse(target / SSD_FILE, f"{ssp.name}, {SSD_FILE}")
    if tree is None:
        raise SspError(problem)
    reader = _Reader(ssp, target)
    system = reader.read(tree)
    if reader.problems or system is None:
        error = SspError("\n".join(reader.problems))
        error.problems = reader.problems
        raise error
    return system
