"""Variables of a slave: registration from tables, units, ranges and the model structure in the XML.

A slave that registers state derivatives (:meth:`Variables.derivative`) is
also a Model Exchange FMU: its model description gets ``ModelExchange``
beside ``CoSimulation`` (one binary, the same capabilities), the number of
event indicators, each derivative's ``derivative`` attribute and
``ModelStructure/Derivatives``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real

__all__ = ["CAPABILITIES", "UNITS", "Variables"]

# What both interfaces declare of the FMU (the builder passes them to pythonfmu, which writes them into
# CoSimulation after to_xml; ModelExchange takes them from here)
CAPABILITIES = {"needsExecutionTool": False, "canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

# SI exponents of the units (FMI 2.0 BaseUnit) and display units (name, factor).
UNITS: dict[str, tuple[dict[str, str], tuple[tuple[str, float], ...]]] = {
    "1": ({}, ()),
    "s": ({"s": "1"}, ()),
    "m": ({"m": "1"}, ()),
    "rad": ({"rad": "1"}, (("deg", 180.0 / math.pi),)),
    "rad/s": ({"rad": "1", "s": "-1"}, (("deg/s", 180.0 / math.pi),)),
    "rad/s2": ({"rad": "1", "s": "-2"}, (("deg/s2", 180.0 / math.pi),)),
    "1/m": ({"m": "-1"}, ()),
    "m/s": ({"m": "1", "s": "-1"}, (("km/h", 3.6),)),
    "m/s2": ({"m": "1", "s": "-2"}, ()),
    "kg": ({"kg": "1"}, ()),
    "kg.m2": ({"kg": "1", "m": "2"}, ()),
    "N": ({"kg": "1", "m": "1", "s": "-2"}, ()),
    "N.m": ({"kg": "1", "m": "2", "s": "-2"}, ()),
    "N.m/rad": ({"kg": "1", "m": "2", "s": "-2", "rad": "-1"}, ()),
    "N.m.s/rad": ({"kg": "1", "m": "2", "s": "-1", "rad": "-1"}, ()),
    "N.m.s/m": ({"kg": "1", "m": "1", "s": "-1"}, ()),
    "N.m/m": ({"kg": "1", "m": "1", "s": "-2"}, ()),
    "J": ({"kg": "1", "m": "2", "s": "-2"}, ()),
}


class Variables:
    """What pythonfmu's model description lacks: units, ranges, output dependencies, InitialUnknowns.

    Subclasses register variables with :meth:`parameter`, :meth:`input`,
    :meth:`output` and give :meth:`initial_dependencies` (and, for direct
    feedthrough, :meth:`output_dependencies`).
    """

    def _getter(self, name: str) -> Callable[[], Any]:
        return lambda: self.values[name]

    def _setter(self, name: str, kind: type) -> Callable[[Any], None]:
        def set_value(value: Any) -> None:
            self.values[name] = kind(value)
        return set_value

    def parameter(self, name: str, unit: str, description: str, start: Any,
                  ranges: dict[str, str] | None = None, kind: type = float) -> None:
        """A fixed parameter (initial exact); ``kind`` float, int or bool."""
        self.values[name] = kind(start)
        variable = {float: Real, int: Integer, bool: Boolean}[kind]
        self.register_variable(variable(
            name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            initial=Fmi2Initial.exact, start=kind(start), description=description,
            getter=self._getter(name), setter=self._setter(name, kind)))
        if kind is float:
            self.xml_attributes[name] = {"unit": unit, **(ranges or {})}
        elif ranges:
            self.xml_attributes[name] = dict(ranges)

    def input(self, name: str, unit: str, description: str, start: float = 0.0, *,
              ranges: dict[str, str] | None = None) -> None:
        """A continuous Real input (``ranges``: its min and max, as XML attribute text)."""
        self.values[name] = float(start)
        self.register_variable(Real(
            name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            start=float(start), description=description, getter=self._getter(name),
            setter=self._setter(name, float)))
        self.xml_attributes[name] = {"unit": unit, **(ranges or {})}

    def output(self, name: str, unit: str, description: str, *, boolean: bool = False,
               ranges: dict[str, str] | None = None) -> None:
        """An output (continuous Real, or discrete Boolean) read from ``self.outputs``."""
        if boolean:
            self.register_variable(Boolean(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                initial=Fmi2Initial.calculated, description=description,
                getter=lambda: bool(self.outputs.get(name, False))))
            return
        self.register_variable(Real(
            name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
            initial=Fmi2Initial.calculated, description=description,
            getter=lambda: float(self.outputs.get(name, 0.0))))
        self.xml_attributes[name] = {"unit": unit, **(ranges or {})}

    def derivative(self, state: str, unit: str, description: str, getter: Callable[[], float]) -> str:
        """The continuous local ``der(<state>)``, the time derivative of the Real ``state``; its name.

        ``state`` becomes a continuous state of Model Exchange, in the order
        of registration.
        """
        name = f"der({state})"
        self.register_variable(Real(
            name, causality=Fmi2Causality.local, variability=Fmi2Variability.continuous,
            initial=Fmi2Initial.calculated, description=description, getter=getter))
        self.xml_attributes[name] = {"unit": unit}
        self.states[state] = name
        return name

    def output_names(self) -> list[str]:
        """Names of the outputs, in registration order."""
        return [v.name for v in self.vars.values() if v.causality == Fmi2Causality.output]

    # -- model structure ------------------------------------------------------------------
    def event_indicators(self) -> int:
        """The number of event indicators of Model Exchange (default: none)."""
        return 0

    def output_dependencies(self) -> dict[str, Iterable[str]]:
        """Inputs and continuous states each output depends on directly (default: none)."""
        return dict.fromkeys(self.output_names(), ())

    def derivative_dependencies(self) -> dict[str, Iterable[str]]:
        """Inputs and continuous states each state derivative depends on (needed with :meth:`derivative`)."""
        raise NotImplementedError

    def initial_dependencies(self) -> dict[str, Iterable[str]]:
        """Parameters and inputs each output (and each state derivative) depends on at initialization."""
        raise NotImplementedError

    def _model_exchange(self, root: Element) -> None:
        """``ModelExchange`` beside ``CoSimulation`` (one binary, the same capabilities); the indicators."""
        cs = root.find("CoSimulation")
        shared = ("modelIdentifier", "canBeInstantiatedOnlyOncePerProcess",
                  "canNotUseMemoryManagementFunctions")
        me = Element("ModelExchange", {k: cs.get(k) for k in shared if cs.get(k) is not None})
        for name, value in CAPABILITIES.items():
            me.set(name, str(value).lower())
        me.set("completedIntegratorStepNotNeeded", "false")  # it tells a host that stepped over an event
        me.set("providesDirectionalDerivative", "false")
        root.insert(list(root).index(cs), me)
        root.set("numberOfEventIndicators", str(self.event_indicators()))

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """Pythonfmu's model description plus units, ranges and the model structure."""
        root = super().to_xml(model_options or {})
        units = Element("UnitDefinitions")
        used = {a["unit"] for a in self.xml_attributes.values() if "unit" in a}
        for unit, (exponents, displays) in UNITS.items():
            if unit not in used:
                continue
            u = SubElement(units, "Unit", name=unit)
            SubElement(u, "BaseUnit", exponents)
            for display, factor in displays:
                SubElement(u, "DisplayUnit", name=display, factor=f"{factor:.16g}")
        unknown_units = used - set(UNITS)
        if unknown_units:
            msg = f"units without a definition: {sorted(unknown_units)}"
            raise ValueError(msg)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        if self.states:
            self._model_exchange(root)

        index = {}
        for i, sv in enumerate(root.find("ModelVariables"), start=1):
            index[sv.get("name")] = i
            for key, value in self.xml_attributes.get(sv.get("name"), {}).items():
                sv[0].set(key, value)
            if sv[0].tag == "Real" and sv[0].get("start") is not None:
                # pythonfmu writes 16 significant digits, which do not always
                # round-trip (9.2 -> 9.199999999999999); repr does
                sv[0].set("start", repr(float(self.vars[int(sv.get("valueReference"))].getter())))

        def indices(names: Iterable[str]) -> str:
            return " ".join(str(i) for i in sorted(index[n] for n in names))

        variables = root.find("ModelVariables")
        for state, derivative in self.states.items():
            variables[index[derivative] - 1][0].set("derivative", str(index[state]))
        structure = root.find("ModelStructure")
        direct = self.output_dependencies()
        for unknown in structure.find("Outputs"):
            name = variables[int(unknown.get("index")) - 1].get("name")
            unknown.set("dependencies", indices(direct[name]))
        if self.states:
            derivatives = SubElement(structure, "Derivatives")
            of_derivative = self.derivative_dependencies()
            for derivative in self.states.values():
                SubElement(derivatives, "Unknown", index=str(index[derivative]),
                           dependencies=indices(of_derivative[derivative]))
        initial = SubElement(structure, "InitialUnknowns")
        dependencies = self.initial_dependencies()
        for name in sorted([*self.output_names(), *self.states.values()], key=index.__getitem__):
            SubElement(initial, "Unknown", index=str(index[name]),
                       dependencies=indices(dependencies[name]))
        return root


    def _bounds(self) -> list[tuple[str, str | None, float, str | None, float]]:
        """(name, min as written, min, max as written, max) of every ranged variable (made once)."""
        if getattr(self, "_bounds_table", None) is None:
            table = []
            for name, attributes in self.xml_attributes.items():
                low, high = attributes.get("min"), attributes.get("max")
                if low is not None or high is not None:
                    table.append((name, low, -math.inf if low is None else float(low), high,
                                  math.inf if high is None else float(high)))
            self._bounds_table = table
        return self._bounds_table

    def range_problems(self) -> list[str]:
        """The values outside the min/max their variables declare, one message each."""
        problems = []
        values = self.values
        for name, low_text, low, high_text, high in self._bounds():
            value = values.get(name)
            if value is None:
                continue
            if low_text is not None and not value >= low:
                problems.append(f"{name} = {value!r} is below its minimum {low_text}")
            elif high_text is not None and not value <= high:
                problems.append(f"{name} = {value!r} is above its maximum {high_text}")
        return problems
