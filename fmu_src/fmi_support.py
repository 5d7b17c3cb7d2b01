"""FMI plumbing shared by the project's pythonfmu slaves (no physics here).

* :class:`FmiSlave` extends pythonfmu's ``Fmi2Slave`` with what its model
  description lacks: units (``UnitDefinitions``) and ranges on the variables,
  ``dependencies`` of the outputs, and ``InitialUnknowns``;
* it registers variables from (name, unit, description) tables and keeps
  their values in one dict;
* no Python exception leaves it (pythonfmu 0.7.0's binary would answer
  fmi2Fatal and then release its references twice): every entry point
  reports how it went by logging at the status the call is to return, which
  the project's FMI front (``fmu_src/front``) turns into the call's status;
  Python warnings raised inside go to the FMI log as warnings;
* :func:`load_package` imports a bundled package under a private name, so
  that several FMUs and the host never share modules.

``build_fmu.py`` bundles this file into each FMU under that FMU's own module
name (``bicycle_fmu_support``, ``rider_fmu_support``).
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import sys
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import (
    Boolean,
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

__all__ = ["FRONT_CHANNEL", "HALF_PI", "UNITS", "FmiSlave", "NativeStep", "benchmark_parameters", "camel",
           "fmi_message", "load_package", "parameter_name"]

HALF_PI = f"{math.pi / 2:.16g}"

# SI exponents of the units (FMI 2.0 BaseUnit) and display units (name, factor).
UNITS: dict[str, tuple[dict[str, str], tuple[tuple[str, float], ...]]] = {
    "1": ({}, ()),
    "s": ({"s": "1"}, ()),
    "m": ({"m": "1"}, ()),
    "rad": ({"rad": "1"}, (("deg", 180.0 / math.pi),)),
    "rad/s": ({"rad": "1", "s": "-1"}, (("deg/s", 180.0 / math.pi),)),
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

# fmi2SetString of this value reference (in no model description) hands the slave the address
# of the front's mirror (fmu_src/front/fmi2_front.c): a header of 16 uint64 (mirror_header there),
# then a double per value reference, then a dirty byte per value reference.
MIRROR_VR = 0x7FFFFFFF
_MIRROR_HEADER_WORDS = 16
_MIRROR_HEADER_BYTES = 8 * _MIRROR_HEADER_WORDS
# the header's words
(_GENERATION, _SLOTS, _CONSUMES, _PENDING, _STEP_FUNCTION, _STEP_CONTEXT, _CONTEXT_BYTES, _N_INPUTS,
 _INPUT_REFS, _INPUT_MIN, _INPUT_MAX, _N_OUTPUTS, _OUTPUT_REFS, _NATIVE_STEPS) = range(14)

# The log category on which a slave tells the front the time its outputs hold after a refused
# step (fmi2LastSuccessfulTime); the front reads it and passes it on to nobody.
FRONT_CHANNEL = "frontChannel"


def camel(name: str) -> str:
    """FMI name of a physics quantity: ``rear_wheel_rate`` -> ``rearWheelRate``."""
    head, *tail = name.split("_")
    return head + "".join(t[:1].upper() + t[1:] for t in tail)


# Meijaard's steer-axis tilt is ``lam`` in Python (``lambda`` is a keyword), ``lambda`` in the FMUs.
_FMI_PARAMETER = {"lam": "lambda"}


def parameter_name(name: str) -> str:
    """FMI name of one of Meijaard's parameters (``lam`` -> ``lambda``; the rest unchanged)."""
    return _FMI_PARAMETER.get(name, name)


def benchmark_parameters(cls: type, values: dict[str, Any]) -> Any:
    """Meijaard's parameter set ``cls`` (BenchmarkParameters) from FMI-named ``values``."""
    return cls(**{name: values[parameter_name(name)] for name in cls.names()})


def fmi_message(message: str, names: Iterable[str] = ()) -> str:
    """A physics error message with the variable it starts with given its FMI name.

    ``names`` are the snake_case settings that have camelCase FMI names; the
    Meijaard parameters are mapped by :func:`parameter_name`.
    """
    head, sep, rest = message.partition(" =")
    if not sep:
        return message
    if head in _FMI_PARAMETER:
        return _FMI_PARAMETER[head] + sep + rest
    if head in set(names):
        return camel(head) + sep + rest
    return message


def load_package(resources: str | None, package: str, alias: str, fallback: Path,
                 submodules: Iterable[str] = ()) -> ModuleType:
    """Import the bundled ``package`` (and ``submodules``) under the private name ``alias``.

    Looks in the FMU's resources folder, then in ``fallback`` (the source
    tree, for the build); the package must use relative imports only.
    """
    if alias in sys.modules:
        return sys.modules[alias]
    folders = [Path(resources) / package] if resources else []
    folders.append(fallback / package)
    for folder in folders:
        init = folder / "__init__.py"
        if init.is_file():
            spec = importlib.util.spec_from_file_location(
                alias, init, submodule_search_locations=[str(folder)])
            module = importlib.util.module_from_spec(spec)
            sys.modules[alias] = module
            spec.loader.exec_module(module)
            for sub in submodules:
                importlib.import_module(f"{alias}.{sub}")
            return module
    msg = f"the {package} package is missing from {[str(f) for f in folders]}"
    raise ImportError(msg)


def _dedupe_sys_path(resources: str | None) -> None:
    """Keep one copy of the resources folder on sys.path.

    pythonfmu's binary inserts it once per instantiation; without this, a
    host that creates many instances would see sys.path grow without bound.
    """
    if not resources:
        return
    seen = False
    for i in reversed(range(len(sys.path))):
        if sys.path[i] == resources:
            if seen:
                del sys.path[i]
            seen = True


VERSION = "0.1.0"


@dataclass(frozen=True)
class NativeStep:
    """A step in native code that the FMI front may make without entering Python.

    ``function`` is the address of a C function ``int step(void *context,
    double t_end, const double *inputs, double *outputs)`` that advances
    ``context`` (the step's complete state, ``context_bytes`` long) to
    ``t_end`` with ``inputs`` held and writes ``outputs``; it returns 0 for
    a completed step, anything else for a step the slave must make itself
    (the front then restores the context and forwards the call).
    ``inputs`` and ``outputs`` are the FMI names in the function's order;
    ``bounds`` the (min, max) of each input beyond which the slave refuses
    the step.  See docs/fmi-boundary.md.
    """

    function: int
    context: int
    context_bytes: int
    inputs: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    outputs: tuple[str, ...]


class FmiSlave(Fmi2Slave):
    """pythonfmu slave with units, ranges and a complete model structure.

    Subclasses register variables with :meth:`parameter`, :meth:`input`,
    :meth:`output`, give a ``description`` and :meth:`initial_dependencies`
    (and, for direct feedthrough, :meth:`output_dependencies`).
    """

    author = "bicycle-fmu developers"
    license = "BSD-3-Clause"
    version = VERSION
    copyright = "Copyright (c) 2026 bicycle-fmu developers"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        _dedupe_sys_path(self.resources)
        self.values: dict[str, Any] = {}
        self.xml_attributes: dict[str, dict[str, str]] = {}
        self.outputs: dict[str, Any] = {}
        self._mirror: Any = None  # the front's mirror header, once attached
        self._native_seen = 0  # the front's count of native steps when this slave last ran
        self._offered: tuple[NativeStep, tuple] | None = None  # the native step offered, its C arrays
        self._publishing = False
        self._publish_refused = False

    # -- registration -----------------------------------------------------------------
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

    def output_names(self) -> list[str]:
        """Names of the outputs, in registration order."""
        return [v.name for v in self.vars.values() if v.causality == Fmi2Causality.output]

    # -- model structure ------------------------------------------------------------------
    def output_dependencies(self) -> dict[str, Iterable[str]]:
        """Inputs each output depends on directly (default: none, the outputs are states)."""
        return dict.fromkeys(self.output_names(), ())

    def initial_dependencies(self) -> dict[str, Iterable[str]]:
        """Parameters and inputs each output depends on at initialization."""
        raise NotImplementedError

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

        structure = root.find("ModelStructure")
        direct = self.output_dependencies()
        for unknown in structure.find("Outputs"):
            name = root.find("ModelVariables")[int(unknown.get("index")) - 1].get("name")
            unknown.set("dependencies", indices(direct[name]))
        initial = SubElement(structure, "InitialUnknowns")
        dependencies = self.initial_dependencies()
        for name in self.output_names():
            SubElement(initial, "Unknown", index=str(index[name]),
                       dependencies=indices(dependencies[name]))
        return root

    # -- the FMI entry points ------------------------------------------------------------
    def refuse(self, message: str) -> None:
        """Log ``message`` at error level: the current FMI call returns fmi2Error.

        The caller must leave the instance as it was (a refused call changes nothing).
        While the outputs are being published, a refusal only stops the
        publishing: the front then forwards the getter, which meets it again.
        """
        if self._publishing:
            self._publish_refused = True
            return
        self.log(message, Fmi2Status.error)

    # -- the front's mirror ---------------------------------------------------------------
    def ready_to_publish(self) -> bool:
        """Whether the outputs are cheap to give after each call (default: never)."""
        return False

    def quick_publisher(self, reals: list[str], others: list[str]) -> Callable[[], tuple[list, list]] | None:  # noqa: ARG002
        """A function giving the values of ``reals`` and ``others`` (in these orders) for the mirror.

        Default None: they are read as fmi2Get* reads them.  A subclass may
        return a quicker way; it must give exactly what the getters would.
        """
        return None

    def _attach_mirror(self, address: str) -> None:
        """Take the front's mirror: publish inputs and outputs there, take inputs from it."""
        base = int(address)
        header = (ctypes.c_uint64 * _MIRROR_HEADER_WORDS).from_address(base)
        slots = int(header[_SLOTS])
        if not self.vars or max(self.vars) >= slots:
            return  # not this FMU's front: leave it forwarding every call
        self._mirror_values = (ctypes.c_double * slots).from_address(base + _MIRROR_HEADER_BYTES)
        self._mirror_dirty = (ctypes.c_ubyte * slots).from_address(base + _MIRROR_HEADER_BYTES + 8 * slots)
        shown = [(vr, v) for vr, v in sorted(self.vars.items())
                 if v.causality in (Fmi2Causality.input, Fmi2Causality.output) and not isinstance(v, String)]
        self._mirror_reals = [vr for vr, v in shown if isinstance(v, Real)]
        self._mirror_others = [(vr, v.getter) for vr, v in shown if not isinstance(v, Real)]
        self._mirror_inputs = [(vr, v.name) for vr, v in shown
                               if isinstance(v, Real) and v.causality == Fmi2Causality.input]
        self._quick = self.quick_publisher([self.vars[vr].name for vr in self._mirror_reals],
                                           [self.vars[vr].name for vr, _ in self._mirror_others])
        reals = self._mirror_reals
        self._mirror_span = (reals[0], reals[-1] + 1) if reals and reals == list(
            range(reals[0], reals[-1] + 1)) else None
        self._mirror = header
        self._native_seen = int(header[_NATIVE_STEPS])
        header[_CONSUMES] = 1  # the front may keep inputs for fmi2DoStep

    def native_step(self) -> NativeStep | None:
        """The native step the front may make in the slave's present state (default: none)."""
        return None

    def native_steps_taken(self) -> None:
        """The front made native steps since the slave last ran: bring its Python side up to date.

        The inputs in ``values`` are updated already.
        """

    def _offer_native_step(self) -> None:
        """Tell the front which native step it may make now (or that it may make none)."""
        header = self._mirror
        offer = self.native_step() if self.ready_to_publish() else None
        if offer is None:
            header[_STEP_FUNCTION] = 0
            self._offered = None
            return
        if self._offered is None or self._offered[0] != offer:
            refs = {v.name: vr for vr, v in self.vars.items()}
            arrays = ((ctypes.c_uint32 * len(offer.inputs))(*(refs[n] for n in offer.inputs)),
                      (ctypes.c_double * len(offer.inputs))(*(low for low, _ in offer.bounds)),
                      (ctypes.c_double * len(offer.inputs))(*(high for _, high in offer.bounds)),
                      (ctypes.c_uint32 * len(offer.outputs))(*(refs[n] for n in offer.outputs)))
            self._offered = (offer, arrays)
        arrays = self._offered[1]
        header[_STEP_FUNCTION] = 0  # while the offer changes
        header[_STEP_CONTEXT], header[_CONTEXT_BYTES] = offer.context, offer.context_bytes
        header[_N_INPUTS], header[_N_OUTPUTS] = len(offer.inputs), len(offer.outputs)
        header[_INPUT_REFS], header[_INPUT_MIN], header[_INPUT_MAX], header[_OUTPUT_REFS] = (
            ctypes.addressof(a) for a in arrays)
        header[_STEP_FUNCTION] = offer.function

    def _catch_up(self) -> None:
        """After native steps of the front: the inputs they took, then :meth:`native_steps_taken`."""
        header = self._mirror
        if header is None or header[_NATIVE_STEPS] == self._native_seen:
            return
        self._native_seen = int(header[_NATIVE_STEPS])
        mirrored, values = self._mirror_values, self.values
        for vr, name in self._mirror_inputs:
            values[name] = mirrored[vr]
        self.native_steps_taken()

    def _publish(self) -> None:
        """Give the front what fmi2Get* would answer now for the inputs and outputs, and the native step."""
        header = self._mirror
        if header is None:
            return
        try:
            self._offer_native_step()
        except Exception as err:  # noqa: BLE001 - no exception leaves the slave; the steps stay in Python
            header[_STEP_FUNCTION] = 0
            self._offered = None
            self.log(f"the native step is not offered: {type(err).__name__}: {err}", Fmi2Status.ok)
        if not self.ready_to_publish():
            return
        self._publishing, self._publish_refused = True, False
        try:
            if self._quick is not None:
                reals, others = self._quick()
            else:
                reals = self._get_reals(self._mirror_reals)
                others = [getter() for _, getter in self._mirror_others]
        except Exception:  # noqa: BLE001 - not published: the forwarded getter reports it
            return
        finally:
            self._publishing = False
        if self._publish_refused:
            return
        mirrored = self._mirror_values
        if self._mirror_span is not None:
            mirrored[self._mirror_span[0]:self._mirror_span[1]] = reals
        else:
            for vr, value in zip(self._mirror_reals, reals):
                mirrored[vr] = value
        for (vr, _), value in zip(self._mirror_others, others):
            mirrored[vr] = float(value)
        header[_GENERATION] += 1

    def _take_inputs(self) -> None:
        """The inputs the front kept since the last step."""
        header = self._mirror
        if header is None or not header[_PENDING]:
            return
        dirty, mirrored, values = self._mirror_dirty, self._mirror_values, self.values
        for vr, name in self._mirror_inputs:
            if dirty[vr]:
                values[name] = mirrored[vr]
                dirty[vr] = 0
        header[_PENDING] = 0

    def _warning(self, message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        self.log(f"{category.__name__}: {message}", Fmi2Status.warning)

    def _guard(self, function: Callable[..., Any], *args: Any, default: Any = None) -> Any:
        """Run one entry point: no exception escapes, Python warnings go to the FMI log.

        Warnings are filtered as the interpreter's filters say (the default:
        once per place), and those shown are logged instead of printed.
        """
        shown = warnings.showwarning
        warnings.showwarning = self._warning
        try:
            self._catch_up()
            return function(*args)
        except Exception as err:  # noqa: BLE001 - every error must reach the FMI log, never the host
            self.refuse(f"{function.__name__}: internal error: {type(err).__name__}: {err}")
            return default
        finally:
            warnings.showwarning = shown

    def refresh_outputs(self) -> None:
        """Bring ``self.outputs`` up to date before they are read (default: nothing to do)."""

    def _get(self, getter: Callable[[Any, list[int]], list[Any]], vrs: list[int]) -> list[Any]:
        self.refresh_outputs()
        return getter(self, vrs)

    def _reals(self) -> tuple[dict[int, tuple[bool, str]], dict[int, str]]:
        """Value reference -> (is an output, name) of every Real, and -> name of the settable ones."""
        if getattr(self, "_real_table", None) is None:
            reals = {vr: v for vr, v in self.vars.items() if isinstance(v, Real)}
            self._real_table = (
                {vr: (v.causality == Fmi2Causality.output, v.name) for vr, v in reals.items()},
                {vr: v.name for vr, v in reals.items() if v.causality != Fmi2Causality.output})
        return self._real_table

    def _get_reals(self, vrs: list[int]) -> list[float]:
        self.refresh_outputs()
        table, values, outputs = self._reals()[0], self.values, self.outputs
        try:
            return [float(outputs.get(name, 0.0)) if output else float(values[name])
                    for output, name in map(table.__getitem__, vrs)]
        except KeyError as err:
            msg = f"value reference {err.args[0]} is not a Real of this FMU"
            raise TypeError(msg) from None

    def _set_reals(self, vrs: list[int], values: list[float]) -> None:
        names = self._reals()[1]
        try:
            targets = [names[vr] for vr in vrs]
        except KeyError as err:
            msg = f"value reference {err.args[0]} is not a Real parameter or input of this FMU"
            raise TypeError(msg) from None
        for name, value in zip(targets, values):
            self.values[name] = float(value)

    def get_real(self, vrs: list[int]) -> list[float]:  # noqa: D102
        return self._guard(self._get_reals, vrs, default=[0.0] * len(vrs))

    def get_integer(self, vrs: list[int]) -> list[int]:  # noqa: D102
        return self._guard(self._get, Fmi2Slave.get_integer, vrs, default=[0] * len(vrs))

    def get_boolean(self, vrs: list[int]) -> list[bool]:  # noqa: D102
        return self._guard(self._get, Fmi2Slave.get_boolean, vrs, default=[False] * len(vrs))

    def get_string(self, vrs: list[int]) -> list[str]:  # noqa: D102
        return self._guard(self._get, Fmi2Slave.get_string, vrs, default=[""] * len(vrs))

    def set_real(self, vrs: list[int], values: list[float]) -> None:  # noqa: D102
        self._guard(self._set_reals, vrs, values)
        self._publish()

    def set_integer(self, vrs: list[int], values: list[int]) -> None:  # noqa: D102
        self._guard(super().set_integer, vrs, values)
        self._publish()

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:  # noqa: D102
        self._guard(super().set_boolean, vrs, values)
        self._publish()

    def set_string(self, vrs: list[int], values: list[str]) -> None:  # noqa: D102
        if len(vrs) == 1 and vrs[0] == MIRROR_VR:
            self._guard(self._attach_mirror, values[0])
            return
        self._guard(super().set_string, vrs, values)
        self._publish()

    def setup_experiment(self, start_time: float, stop_time: float | None,  # noqa: D102
                         tolerance: float | None) -> None:
        self._guard(self.setup, start_time, stop_time, tolerance)

    def enter_initialization_mode(self) -> None:  # noqa: D102
        self._guard(lambda: None)

    def exit_initialization_mode(self) -> None:
        """Refuse values outside their declared ranges, then :meth:`start`."""
        def check_and_start() -> None:
            problems = self.range_problems()
            if problems:
                self.refuse("fmi2ExitInitializationMode: " + "; ".join(problems))
                return
            self.start()
        self._guard(check_and_start)
        self._publish()

    def terminate(self) -> None:  # noqa: D102
        self._guard(lambda: None)
        self._publish()

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Run :meth:`step`; on a refused step, tell the front the time the outputs hold."""
        self._guard(self._take_inputs)  # after catching up with native steps (every guarded call does)
        done = self._guard(self.step, current_time, step_size, default=False)
        if not done:
            self.log(repr(float(self.current_time())), category=FRONT_CHANNEL)
        self._publish()
        return bool(done)

    def _get_fmu_state(self) -> Any:
        return self._guard(self.get_state)

    def _set_fmu_state(self, state: Any) -> None:
        def restore() -> None:
            if isinstance(state, dict) and "__invalid__" in state:
                self.refuse(f"fmi2SetFMUstate: {state['__invalid__']}")
                return
            self.set_state(state)
        self._guard(restore)
        self._publish()

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        """Decode a serialized state; a malformed one is refused by ``_set_fmu_state``."""
        try:
            return Fmi2Slave._fmu_state_from_bytes(state)  # noqa: SLF001 - the base class's
        except Exception as err:  # noqa: BLE001 - reported where an instance can log it
            return {"__invalid__": f"not a serialized state of this FMU ({err})"}

    def checked_values(self, state: Any, fields: set[str]) -> dict[str, Any]:
        """The ``values`` of a state dict with these ``fields``, checked against this FMU's variables.

        Raises
        ------
        ValueError
            If the fields or the variables are not this FMU's, or a Real is not finite.
        """
        if not isinstance(state, dict) or set(state) != fields:
            msg = "its fields are not this FMU's"
            raise ValueError(msg)
        values = dict(state["values"])
        if set(values) != set(self.values):
            msg = "its variables are not this FMU's"
            raise ValueError(msg)
        for name, value in values.items():
            if not isinstance(value, type(self.values[name])) or (
                    isinstance(value, float) and not math.isfinite(value)):
                msg = f"{name} = {value!r} is not a finite value of its type"
                raise ValueError(msg)
        return values

    def range_problems(self) -> list[str]:
        """The values outside the min/max their variables declare, one message each."""
        problems = []
        for name, attributes in self.xml_attributes.items():
            value = self.values.get(name)
            if value is None:
                continue
            low, high = attributes.get("min"), attributes.get("max")
            if low is not None and not value >= float(low):
                problems.append(f"{name} = {value!r} is below its minimum {low}")
            elif high is not None and not value <= float(high):
                problems.append(f"{name} = {value!r} is above its maximum {high}")
        return problems

    # -- what the slaves implement ----------------------------------------------------------
    def setup(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        """fmi2SetupExperiment (the front has checked that the times are finite)."""
        raise NotImplementedError

    def start(self) -> None:
        """fmi2ExitInitializationMode, once the values lie in their ranges."""
        raise NotImplementedError

    def step(self, current_time: float, step_size: float) -> bool:
        """Advance one communication step (True: done, False: refused, Discard and terminate)."""
        raise NotImplementedError

    def current_time(self) -> float:
        """The time the outputs hold."""
        raise NotImplementedError

    def get_state(self) -> dict[str, Any]:
        """Everything that determines the future (JSON-serializable)."""
        raise NotImplementedError

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`; refuse (and change nothing) an invalid one."""
        raise NotImplementedError
