"""Writing SSP 1.0 system packages (``.ssp``) and parameter sets (``.ssv``).

:func:`write_ssp` packs FMUs, their connections and one parameter set into
an ``.ssp`` zip: ``SystemStructure.ssd`` (every component's connectors,
read from the FMUs' model descriptions, with types and units; the
connections; a ``DefaultExperiment`` carrying the step size as the OSP
annotation that libcosim reads; the same master as the annotation of the
system that OMSimulator reads), ``resources/<Name>.fmu`` and
``resources/parameters.ssv`` (one parameter set bound to the components
named).  Both XML files validate against the SSP 1.0 schemas that FMPy
bundles (``fmpy/ssp/schema``).  Everything is checked against the FMUs
before anything is written (:mod:`.ssp`); the master's reader
(``cosim.ssp``) reads what this writes.
"""

from __future__ import annotations

import math
import numbers
import os
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any
from urllib.parse import quote

from fmpy.model_description import ModelDescription, ScalarVariable
from lxml import etree

from .ssp import (
    BASE_UNITS,
    FMU_TYPE,
    GENERATION_TOOL,
    KINDS,
    NSMAP,
    OMS_ANNOTATION,
    OMS_NS,
    OSP_ANNOTATION,
    SSD_FILE,
    SSP_KIND,
    SSV_FILE,
    SSV_NS,
    SSV_TYPE,
    Connection,
    SystemPackageError,
    Value,
    Variables,
    connection_problems,
    format_real,
    model_problems,
    parameter_problem,
    q,
    read_model,
    schema_problems,
    unit_of,
    xml_bytes,
)

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping, Sequence

__all__ = ["parameter_set_xml", "write_ssp", "write_ssv"]


def _connector(parent: etree._Element, var: ScalarVariable, units: set[str]) -> None:
    connector = etree.SubElement(parent, q("ssd", "Connector"), name=var.name,
                                 kind=KINDS[var.causality])
    typed = etree.SubElement(connector, q("ssc", var.type))
    unit = unit_of(var)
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
            key = tuple(getattr(base, k, 0) for k in (*BASE_UNITS, "factor", "offset")) if base else None
            if unit.name not in units:
                units[unit.name], owner[unit.name] = (key, base), component
            elif units[unit.name][0] != key:
                problems.append(f"{where}: unit {unit.name!r} is defined differently by "
                                f"{owner[unit.name]!r} and {component!r}")
    return {name: base for name, (_, base) in units.items()}, problems


def _unit_element(parent: etree._Element, name: str, base: Any) -> None:
    unit = etree.SubElement(parent, q("ssc", "Unit"), name=name)
    attributes = {}
    if base is not None:
        attributes = {k: str(getattr(base, k)) for k in BASE_UNITS if getattr(base, k, 0)}
        if getattr(base, "factor", 1.0) != 1.0:
            attributes["factor"] = format_real(base.factor)
        if getattr(base, "offset", 0.0) != 0.0:
            attributes["offset"] = format_real(base.offset)
    etree.SubElement(unit, q("ssc", "BaseUnit"), attributes)


def _ssv_value(var: ScalarVariable, value: Any) -> tuple[str, str] | str:
    """(ssv element, attribute text) for a parameter value, or the problem with it."""
    if var.type == "Real":
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            return f"value {value!r} is not a finite number"
        return "Real", format_real(value)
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


def _ssv_entry(at: str, parameter: str, value: Any, bound: list[tuple[str, Variables | None]],
               problems: list[str]) -> tuple[str, str, str] | None:
    """(name, ssv type, value text) of one parameter bound to components; problems appended."""
    entry: tuple[str, str, str] | None = None
    for name, variables in bound:
        var = None if variables is None else variables.get(parameter)
        kind = entry[1] if entry else SSP_KIND.get(var.type, "Real") if var is not None else "Real"
        problem = parameter_problem(variables, name, parameter, kind)
        if problem:
            problems.append(f"{at}: {problem}")
        elif var is not None and entry is None:
            converted = _ssv_value(var, value)
            if isinstance(converted, str):
                problems.append(f"{at}: {converted}")
                return None
            entry = (parameter, *converted)
    return entry


def _tolerance(models: Iterable[ModelDescription], tolerance: float | None) -> float:
    """``tolerance``, or the smallest the FMUs' ``DefaultExperiment`` declares, else OMSimulator's 1e-4."""
    if tolerance is not None:
        return tolerance
    declared = [float(m.defaultExperiment.tolerance) for m in models
                if m.defaultExperiment is not None and m.defaultExperiment.tolerance is not None]
    return min(declared, default=1e-4)


def _oms_master(system: etree._Element, step_size: float, tolerance: float) -> None:
    """The system's OMSimulator annotation: a fixed-step master (``oms-ma``) of ``step_size``.

    OMSimulator 3.0 reads the kind of a system from nothing else (without it, it cannot
    add the system); it passes ``relativeTolerance`` to each FMU's fmi2SetupExperiment.
    """
    def oms(tag: str) -> str:
        return f"{{{OMS_NS}}}{tag}"

    annotations = etree.SubElement(system, q("ssd", "Annotations"))
    annotation = etree.SubElement(annotations, q("ssc", "Annotation"), type=OMS_ANNOTATION)
    information = etree.SubElement(etree.SubElement(annotation, oms("Annotations")),
                                   oms("SimulationInformation"))
    etree.SubElement(information, oms("FixedStepMaster"), description="oms-ma",
                     stepSize=format_real(step_size), absoluteTolerance=format_real(tolerance),
                     relativeTolerance=format_real(tolerance))


def parameter_set_xml(name: str, entries: Iterable[tuple[str, str, str]]) -> etree._ElementTree:
    """An ``ssv:ParameterSet`` of (name, SSP type, value text) entries."""
    root = etree.Element(q("ssv", "ParameterSet"), nsmap={"ssv": SSV_NS}, version="1.0", name=name,
                         generationTool=GENERATION_TOOL)
    parameters = etree.SubElement(root, q("ssv", "Parameters"))
    for parameter, kind, text in entries:
        element = etree.SubElement(parameters, q("ssv", "Parameter"), name=parameter)
        etree.SubElement(element, q("ssv", kind), value=text)
    return etree.ElementTree(root)


def write_ssp(path: str | Path, components: Mapping[str, str | Path],
              connections: Iterable[Sequence[str]], parameter_set: Mapping[str, Any] | None = None,
              bound_to: Iterable[str] | None = None, start_time: float = 0.0, stop_time: float = 10.0,
              step_size: float = 0.01, description: str | None = None, *,
              system_name: str = "BicycleRider", parameter_set_name: str = "parameters",
              more_sets: Sequence[tuple[str, Mapping[str, Any], Iterable[str]]] = (),
              tolerance: float | None = None) -> Path:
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
        more_sets           further parameter sets (name, parameter name -> value,
                            components bound to), each written as
                            ``resources/<name>.ssv`` and bound after the first
                            (a later binding overrides an earlier one)
        tolerance           the relative tolerance OMSimulator's master passes to
                            each FMU's ``fmi2SetupExperiment`` (None: the smallest
                            ``DefaultExperiment`` tolerance the FMUs declare, else
                            1e-4, OMSimulator's own default)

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
    if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0):
        problems.append(f"{where}: tolerance {tolerance!r} must be positive and finite")

    # the FMUs and their model descriptions
    models: dict[str, ModelDescription] = {}
    variables: dict[str, Variables | None] = {}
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
        model, problem = read_model(fmu, at)
        if model is None:
            problems.append(problem)
            continue
        problems += model_problems(model, at)
        models[name] = model
        variables[name] = {v.name: v for v in model.modelVariables}

    problems += connection_problems(where, connections, variables)

    # the parameter sets: (file, name, bound to, entries)
    sets: list[tuple[str, str, list[str], list[tuple[str, str, str]]]] = []
    given = [(SSV_FILE, parameter_set_name, parameter_set,
              list(components) if bound_to is None else list(bound_to))] if parameter_set is not None else []
    if parameter_set is None and bound_to is not None and list(bound_to):
        problems.append(f"{where}: bound_to is given but there is no parameter set")
    given += [(f"resources/{name}.ssv", name, values, list(bound)) for name, values, bound in more_sets]
    for file, set_name, values, bound in given:
        if file in (f for f, *_ in sets) or file == SSD_FILE:
            problems.append(f"{where}: a second parameter set named {set_name!r}")
            continue
        problems += [f"{where}, {file}: bound to {name!r}, which is no component"
                     for name in bound if name not in components]
        entries: list[tuple[str, str, str]] = []
        for parameter, value in values.items():
            entry = _ssv_entry(f"{where}, {file}, parameter {parameter!r}", parameter, value,
                               [(name, variables[name]) for name in bound if name in components],
                               problems)
            if entry is not None:
                entries.append(entry)
        sets.append((file, set_name, bound, entries))

    unit_defs, unit_problems = _unit_definitions(models, where)
    problems += unit_problems
    if problems:
        raise SystemPackageError(problems)

    # SystemStructure.ssd
    root = etree.Element(q("ssd", "SystemStructureDescription"), nsmap={**NSMAP, "oms": OMS_NS},
                         version="1.0", name=system_name, generationTool=GENERATION_TOOL)
    system = etree.SubElement(root, q("ssd", "System"), name=system_name)
    if description:
        system.set("description", description)
    elements = etree.SubElement(system, q("ssd", "Elements"))
    used_units: set[str] = set()
    for name, model in models.items():
        component = etree.SubElement(elements, q("ssd", "Component"), name=name, type=FMU_TYPE,
                                     source=quote(resources[name][0]))
        declared = [v for v in model.modelVariables
                    if v.causality in KINDS and v.type in ("Real", "Integer", "Boolean", "String")]
        if declared:
            connectors = etree.SubElement(component, q("ssd", "Connectors"))
            for var in declared:
                _connector(connectors, var, set(unit_defs))
                if var.type == "Real" and unit_of(var) in unit_defs:
                    used_units.add(unit_of(var))
        mine = [file for file, _, bound, _ in sets if name in bound]
        if mine:
            bindings = etree.SubElement(component, q("ssd", "ParameterBindings"))
            for file in mine:
                etree.SubElement(bindings, q("ssd", "ParameterBinding"), type=SSV_TYPE, source=file)
    if connections:
        links = etree.SubElement(system, q("ssd", "Connections"))
        for c in connections:
            etree.SubElement(links, q("ssd", "Connection"), startElement=c.from_component,
                             startConnector=c.from_var, endElement=c.to_component, endConnector=c.to_var)
    _oms_master(system, step_size, _tolerance(models.values(), tolerance))
    if used_units:
        units = etree.SubElement(root, q("ssd", "Units"))
        for name in sorted(used_units):
            _unit_element(units, name, unit_defs[name])
    experiment = etree.SubElement(root, q("ssd", "DefaultExperiment"), startTime=format_real(start_time),
                                  stopTime=format_real(stop_time))
    annotation = etree.SubElement(etree.SubElement(experiment, q("ssd", "Annotations")),
                                  q("ssc", "Annotation"), type=OSP_ANNOTATION)
    algorithm = etree.SubElement(annotation, q("osp", "Algorithm"))
    etree.SubElement(algorithm, q("osp", "FixedStepAlgorithm"), baseStepSize=format_real(step_size))
    ssd = etree.ElementTree(root)
    ssvs = [(file, parameter_set_xml(set_name, entries)) for file, set_name, _, entries in sets]

    # our own output must be valid: check it the way read_ssp would
    problems = schema_problems(ssd, "SystemStructureDescription.xsd", f"{where}, {SSD_FILE}")
    for file, ssv in ssvs:
        problems += schema_problems(ssv, "SystemStructureParameterValues.xsd", f"{where}, {file}")
    if problems:  # pragma: no cover - a bug of this module
        raise SystemPackageError(problems)

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(SSD_FILE, xml_bytes(ssd))
            for file, ssv in ssvs:
                zf.writestr(file, xml_bytes(ssv))
            for resource, fmu in by_resource.items():
                zf.write(fmu, resource, compress_type=zipfile.ZIP_STORED)
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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
            raise SystemPackageError([f"{path}: parameter {parameter!r} = {value!r}: not a Real, Integer, "
                                      "Boolean or String"])
        text = (format_real(value) if kind == "Real" else str(value).lower() if kind == "Boolean"
                else str(value))
        entries.append((parameter, kind, text))
    tree = parameter_set_xml(name, entries)
    root = tree.getroot()
    for attribute, text in (("description", description), ("author", author)):
        if text is not None:
            root.set(attribute, text)
    problems = schema_problems(tree, "SystemStructureParameterValues.xsd", str(path))
    if problems:
        raise SystemPackageError(problems)
    path = Path(path)
    path.write_bytes(xml_bytes(tree))
    return path
