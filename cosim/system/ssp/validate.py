"""Validating an extracted SSP package against its FMUs: one pass that gathers every problem."""

from __future__ import annotations

from pathlib import Path

from bicycle_fmi.system.ssp import (
    COMPATIBLE,
    FMU_TYPE,
    KINDS,
    OSP_ANNOTATION,
    SSC_NS,
    SSD_FILE,
    SSV_TYPE,
    Connection,
    Value,
    Variables,
    article,
    connection_problems,
    model_problems,
    parameter_problem,
    q,
    read_model,
    schema_problems,
    unit_of,
)
from lxml import etree

from .model import Component, Connector, System
from .parse import local_file, number, parameter_entries, prefix_problems, ssv_entries, typed_child

__all__ = ["Checker"]


class Checker:
    """One pass over an extracted package, gathering every problem."""

    def __init__(self, ssp: Path, unzip_dir: Path) -> None:
        self.ssp = ssp
        self.where = ssp.name
        self.dir = unzip_dir
        self.problems: list[str] = []
        self._ssv: dict[Path, list[tuple[str, str, Value | None]] | None] = {}
        self._units: set[str] = set()

    def read(self, tree: etree._ElementTree) -> System | None:
        """The system ``tree`` (the package's SSD) describes; its problems gathered in ``problems``."""
        ssd_where = f"{self.where}, {SSD_FILE}"
        self.problems += schema_problems(tree, "SystemStructureDescription.xsd", ssd_where)
        self.problems += prefix_problems(tree, ssd_where)
        root = tree.getroot()
        self._units = {u.get("name") for u in root.iterfind(f"{q('ssd', 'Units')}/{q('ssc', 'Unit')}")}
        system = root.find(q("ssd", "System"))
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
        elements = system.find(q("ssd", "Elements"))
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
        fmu = local_file(self.dir, source)
        component = Component(name=name, source=source, fmu=fmu or Path(source))
        connectors = element.find(q("ssd", "Connectors"))
        for connector in () if connectors is None else connectors.iterfind(q("ssd", "Connector")):
            typed = typed_child(connector, SSC_NS)
            c = Connector(name=connector.get("name", ""), kind=connector.get("kind", ""),
                          type=None if typed is None else etree.QName(typed).localname,
                          unit=None if typed is None else typed.get("unit"))
            component.connectors[c.name] = c
        if fmu is None:
            self.problems.append(f"{at}: source {source!r} is not a relative path in the package")
        elif not fmu.is_file():
            self.problems.append(f"{at}: FMU {source} not found in the package")
        else:
            component.model, problem = read_model(fmu, at)
            if problem:
                self.problems.append(problem)
            else:
                self.problems += model_problems(component.model, at)
        variables = self._variables(component)
        self._check_connectors(component, variables, at)
        self._bindings(element, component, variables, at)
        return component

    @staticmethod
    def _variables(component: Component) -> Variables | None:
        if component.model is None:
            return None
        return {v.name: v for v in component.model.modelVariables}

    def _check_connectors(self, component: Component, variables: Variables | None, at: str) -> None:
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
            if KINDS.get(var.causality) != c.kind:
                self.problems.append(f"{here}: declared {article(c.kind)}, but {c.name!r} is "
                                     f"{article(var.causality)} in {component.source}")
            if c.type is not None and var.type not in COMPATIBLE.get(c.type, set()):
                self.problems.append(f"{here}: declared {c.type}, but {c.name!r} is {var.type} "
                                     f"in {component.source}")
            if c.unit and c.unit != unit_of(var):
                self.problems.append(f"{here}: declared in {c.unit}, but {c.name!r} is in "
                                     f"{unit_of(var) or 'no unit'} in {component.source} "
                                     "(unit conversion is not supported)")

    # -- parameter bindings -------------------------------------------------------------------
    def _bindings(self, element: etree._Element, component: Component, variables: Variables | None,
                  at: str) -> None:
        bindings = element.find(q("ssd", "ParameterBindings"))
        for j, binding in enumerate(() if bindings is None else
                                    bindings.iterfind(q("ssd", "ParameterBinding")), start=1):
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
            if binding.find(q("ssd", "ParameterMapping")) is not None:
                self.problems.append(f"{here}: parameter mappings are not supported")
            source = binding.get("source")
            if not supported:
                continue
            if source is not None:
                ssv = local_file(self.dir, source)
                if ssv is None:
                    self.problems.append(f"{here}: source {source!r} is not a relative path in the package")
                    continue
                label = source
                parameters = self._ssv_file(ssv, source, here)
            else:
                values = binding.find(q("ssd", "ParameterValues"))
                inline = None if values is None else values.find(q("ssv", "ParameterSet"))
                if inline is None:
                    self.problems.append(f"{here}: neither a source nor a ParameterSet")
                    continue
                label = f"component {component.name!r}, parameter binding {j}"
                parameters = parameter_entries(inline, f"{self.where}, {label}", self.problems)
            for name, kind, value in parameters or ():
                problem = None if value is None else parameter_problem(variables, component.name,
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
        self._ssv[path], problems = ssv_entries(path, f"{self.where}, {source}")
        self.problems += problems
        return self._ssv[path]

    # -- connections and experiment -----------------------------------------------------------
    def _connections(self, system: etree._Element, components: dict[str, Component]) -> list[Connection]:
        connections: list[Connection] = []
        found: dict[int, list[str]] = {}
        container = system.find(q("ssd", "Connections"))
        for i, element in enumerate(() if container is None else
                                    container.iterfind(q("ssd", "Connection")), start=1):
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
        self.problems += connection_problems(self.where, connections, models, declared, found)
        return connections

    def _experiment(self, root: etree._Element) -> tuple[float, float | None, float | None]:
        at = f"{self.where}, DefaultExperiment"
        experiment = root.find(q("ssd", "DefaultExperiment"))
        if experiment is None:
            return 0.0, None, None
        start = number(experiment.get("startTime", "0")) or 0.0
        stop = number(experiment.get("stopTime"))
        if stop is not None and stop <= start:
            self.problems.append(f"{at}: stop time {stop!r} is not after the start time {start!r}")
        step = None
        for annotation in experiment.iterfind(f"{q('ssd', 'Annotations')}/{q('ssc', 'Annotation')}"):
            if annotation.get("type") != OSP_ANNOTATION:
                continue
            algorithm = annotation.find(q("osp", "Algorithm"))
            if algorithm is None:
                self.problems.append(f"{at}: the {OSP_ANNOTATION} annotation has no osp:Algorithm")
                continue
            for child in algorithm:
                if not isinstance(child.tag, str):
                    continue
                if child.tag != q("osp", "FixedStepAlgorithm"):
                    self.problems.append(f"{at}: algorithm {etree.QName(child).localname} is not "
                                         "supported (only osp:FixedStepAlgorithm)")
                    continue
                text = child.get("baseStepSize")
                value = number(text)
                if value is None or value <= 0:
                    self.problems.append(f"{at}: baseStepSize {text!r} is not a positive number")
                else:
                    step = value
        return start, stop, step
