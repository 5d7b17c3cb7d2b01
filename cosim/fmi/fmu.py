"""One FMI 2.0 co-simulation slave, driven through fmpy's ``FMU2Slave``.

Variables are addressed by name; every FMI call's status is checked (fmpy
raises on any status worse than warning and this module turns that into an
:class:`~cosim.errors.FmuCallError` naming the instance, the function, the
time and the FMU's last log message); the FMU's log messages are collected.
A discarded step is not an exception: :meth:`Slave.do_step` reports it, with
whether the slave terminated, so that a master can end the run cleanly.
"""

from __future__ import annotations

import ctypes
import shutil
import struct
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException, calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Discard,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)
from fmpy.model_description import ModelDescription, ScalarVariable

from cosim.errors import CosimError, FmuCallError

from .archive import check_fmu_binaries, extract

__all__ = ["Exchange", "LogMessage", "Slave", "StepOutcome", "Unpacked", "read_model", "unpack"]

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


@dataclass(frozen=True)
class LogMessage:
    """A message the FMU logged."""

    status: str
    category: str
    text: str


@dataclass(frozen=True)
class StepOutcome:
    """Result of one ``fmi2DoStep``: ``ok`` or ``discard`` (with ``terminated``)."""

    status: str
    terminated: bool = False
    message: str = ""
    time: float | None = None  # after a discard: fmi2LastSuccessfulTime, the time the outputs hold


def read_model(path: Path, instance_name: str) -> ModelDescription:
    """The model description of the FMU file ``path``, checked to be a co-simulation FMU (one-line errors)."""
    if not path.is_file():
        msg = f"{instance_name}: FMU file {path} not found"
        raise CosimError(msg)
    try:
        model = read_model_description(str(path))
    except Exception as err:
        msg = f"{instance_name}: cannot read {path}: {err}"
        raise CosimError(msg) from err
    if model.coSimulation is None:
        msg = f"{instance_name}: {path} is not a co-simulation FMU"
        raise CosimError(msg)
    return model


@dataclass(frozen=True)
class Unpacked:
    """An FMU extracted, its model description read and its binaries checked (see :func:`unpack`)."""

    path: Path  # the .fmu file
    folder: Path  # the extracted copy
    model: ModelDescription
    digest: str = ""  # SHA-256 of its bytes, where the caller hashed it (cosim.fmi.pool)


def unpack(path: Path, folder: Path, instance_name: str, digest: str = "",
           model: ModelDescription | None = None) -> Unpacked:
    """Extract the FMU ``path`` into ``folder`` (within the limits of :func:`.archive.extract`), check it.

    ``model`` is ``path``'s model description where it is read already (:func:`read_model`).  The
    binaries are checked before anything loads them (:func:`.archive.check_fmu_binaries`): a missing
    or truncated binary is a one-line :class:`~cosim.errors.FmuLoadError`, never a signal.

    Raises
    ------
    CosimError
        Naming the instance and the file; ``folder`` is then removed.
    """
    model = model if model is not None else read_model(path, instance_name)
    where = f"{instance_name}: {path.name}"
    try:
        extract(path, folder, where)
        check_fmu_binaries(folder, model.coSimulation.modelIdentifier, where)
    except CosimError:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return Unpacked(path, folder, model, digest)


class Slave:
    """An instantiated co-simulation FMU, made from its extracted folder (:func:`unpack`).

    Parameters
    ----------
    fmu : Unpacked
        The FMU extracted and checked.
    instance_name : str
        Name of the instance (used in messages).
    call_log : callable, optional
        Receives one line for every FMI call (fmpy's call logger, and the
        :class:`Exchange`'s own calls) and every message the FMU logs, whose
        every log category is then switched on (``fmi2SetDebugLogging``).
    own_folder : bool
        Remove the extracted folder when the instance is freed (or cannot be made).

    :meth:`from_fmu` extracts an ``.fmu`` file into a folder of its own and makes the instance.
    """

    @classmethod
    def from_fmu(cls, path: str | Path, instance_name: str, *, work_dir: Path | None = None,
                 model: ModelDescription | None = None, call_log: Callable[[str], None] | None = None,
                 ) -> Self:
        """The FMU ``path`` extracted into a new folder in ``work_dir``, removed by :meth:`free`.

        ``work_dir`` None: the system's temporary folder; ``model``: ``path``'s model description,
        read already (:func:`read_model`).
        """
        path = Path(path)
        model = model if model is not None else read_model(path, instance_name)
        folder = Path(tempfile.mkdtemp(prefix=f"{instance_name}_", dir=work_dir))
        return cls(unpack(path, folder, instance_name, model=model), instance_name, call_log=call_log,
                   own_folder=True)

    def __init__(self, fmu: Unpacked, instance_name: str, *, call_log: Callable[[str], None] | None = None,
                 own_folder: bool = False) -> None:
        self.unpacked = fmu
        self.path = fmu.path
        self.call_log = call_log  # --fmi-logging: every FMI call and every message, one line each
        self.name = instance_name
        self.model: ModelDescription = fmu.model
        self.unzip_dir = fmu.folder
        self._own_dir = own_folder
        self.variables: dict[str, ScalarVariable] = {v.name: v for v in self.model.modelVariables}
        self.messages: list[LogMessage] = []
        self.logged = ctypes.c_int64(0)  # len(messages), where C code can read it (cosim.engine.native)
        self.time: float | None = None
        self._exchanges: dict[tuple[tuple[str, ...], tuple[str, ...]], Exchange] = {}
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        logger = None if call_log is None else (lambda line: call_log(f"{instance_name}: {line}"))
        self._fmu = FMU2Slave(guid=self.model.guid, unzipDirectory=str(self.unzip_dir),
                              modelIdentifier=self.model.coSimulation.modelIdentifier,
                              instanceName=instance_name, fmiCallLogger=logger)
        self._alive = True
        self.fatal = False  # after fmi2Fatal no function of the FMU may be called (FMI 2.0, 2.1.3)
        try:
            self._call("fmi2Instantiate", self._fmu.instantiate, callbacks=self._callbacks, loggingOn=True)
            if call_log is not None:
                categories = [c.name for c in getattr(self.model, "logCategories", None) or ()]
                self._call("fmi2SetDebugLogging", self._fmu.setDebugLogging, True,  # noqa: FBT003
                           categories)
        except BaseException:  # no instance to free: the copy this object made goes now
            if self._own_dir:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)
            raise

    # -- logging and status checks ---------------------------------------------------
    def _log(self, _env: Any, _name: bytes, status: int, category: bytes, message: bytes) -> None:
        # the FMI logger is printf-like: the FMUs write a literal '%' as "%%"
        text = (message or b"").decode("utf-8", "replace").replace("%%", "%")
        self.messages.append(LogMessage(
            _STATUS[status] if 0 <= status < len(_STATUS) else str(status),
            (category or b"").decode("utf-8", "replace"), text))
        self.logged.value = len(self.messages)
        if self.call_log is not None:
            m = self.messages[-1]
            self.call_log(f"{self.name}: [{m.status}] {m.category}: {m.text}")

    def _problems(self, since: int) -> list[str]:
        """Messages above ok logged since index ``since``, worst first (fatal, error, discard, warning)."""
        rank = {"fatal": 0, "error": 1, "discard": 2, "warning": 3}
        new = [m for m in self.messages[since:] if m.status != "ok"]
        return [m.text for m in sorted(new, key=lambda m: rank.get(m.status, 4))]

    def _call(self, function: str, method: Any, *args: Any, **kwargs: Any) -> Any:
        if self.fatal:
            msg = f"{self.name}: {function} not called: the FMU returned fmi2Fatal before"
            raise CosimError(msg)
        since = len(self.messages)
        try:
            return method(*args, **kwargs)
        except FMICallException as err:
            self.fatal = err.status == 4
            raise FmuCallError(self.name, function, _STATUS[err.status] if 0 <= err.status < 6
                               else str(err.status), self.time, self._problems(since)) from err
        except CosimError:
            raise
        except Exception as err:  # fmpy's own failures (fmi2Instantiate returned NULL), ctypes, loading
            # what the FMU logged during the call says why; fmpy's text ("Failed to instantiate model") only
            # that it failed
            raise FmuCallError(self.name, function, "exception", self.time,
                               [*self._problems(since), str(err)]) from err

    # -- variables -----------------------------------------------------------------
    def variable(self, name: str) -> ScalarVariable:
        """The model variable called ``name`` (CosimError naming it if absent)."""
        try:
            return self.variables[name]
        except KeyError:
            msg = f"{self.name}: no variable {name!r}"
            raise CosimError(msg) from None

    def set(self, values: dict[str, Any]) -> None:
        """Set variables by name (Real, Integer, Boolean or String)."""
        groups: dict[str, tuple[list[int], list[Any]]] = {}
        for name, value in values.items():
            var = self.variable(name)
            vrs, vals = groups.setdefault(var.type, ([], []))
            vrs.append(var.valueReference)
            vals.append(value)
        for kind, (vrs, vals) in groups.items():
            if kind == "Real":
                self._call("fmi2SetReal", self._fmu.setReal, vrs, [float(v) for v in vals])
            elif kind in ("Integer", "Enumeration"):
                self._call("fmi2SetInteger", self._fmu.setInteger, vrs, [int(v) for v in vals])
            elif kind == "Boolean":
                self._call("fmi2SetBoolean", self._fmu.setBoolean, vrs, [bool(v) for v in vals])
            else:
                self._call("fmi2SetString", self._fmu.setString, vrs, [str(v) for v in vals])

    def get(self, names: list[str]) -> list[Any]:
        """Values of the named variables, in order."""
        out: list[Any] = [None] * len(names)
        groups: dict[str, list[tuple[int, int]]] = {}
        for i, name in enumerate(names):
            var = self.variable(name)
            groups.setdefault(var.type, []).append((i, var.valueReference))
        getters = {"Real": ("fmi2GetReal", self._fmu.getReal),
                   "Integer": ("fmi2GetInteger", self._fmu.getInteger),
                   "Enumeration": ("fmi2GetInteger", self._fmu.getInteger),
                   "Boolean": ("fmi2GetBoolean", self._fmu.getBoolean),
                   "String": ("fmi2GetString", self._fmu.getString)}
        for kind, pairs in groups.items():
            function, method = getters[kind]
            values = self._call(function, method, [vr for _, vr in pairs])
            for (i, _), value in zip(pairs, values):
                out[i] = bool(value) if kind == "Boolean" else value
        return out

    def get_one(self, name: str) -> Any:
        """Value of one variable."""
        return self.get([name])[0]

    # -- life cycle -------------------------------------------------------------------
    def setup(self, start_time: float = 0.0, tolerance: float | None = None,
              stop_time: float | None = None) -> None:
        """``fmi2SetupExperiment`` then ``fmi2EnterInitializationMode``."""
        self.time = start_time
        self._call("fmi2SetupExperiment", self._fmu.setupExperiment, tolerance=tolerance,
                   startTime=start_time, stopTime=stop_time)
        self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        """``fmi2ExitInitializationMode``."""
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)

    def do_step(self, time: float, step: float) -> StepOutcome:
        """``fmi2DoStep``; a discard is returned, not raised."""
        if self.fatal:
            msg = f"{self.name}: fmi2DoStep not called: the FMU returned fmi2Fatal before"
            raise CosimError(msg)
        self.time = time
        since = len(self.messages)
        try:
            self._fmu.doStep(currentCommunicationPoint=time, communicationStepSize=step)
        except FMICallException as err:
            if err.status != fmi2Discard:
                self.fatal = err.status == 4
                raise FmuCallError(self.name, "fmi2DoStep", _STATUS[err.status], time,
                                   self._problems(since)) from err
            return self.discarded()
        self.time = time + step
        return StepOutcome("ok")

    def discarded(self) -> StepOutcome:
        """The outcome of a step the FMU just answered with fmi2Discard."""
        terminated = bool(self._call("fmi2GetBooleanStatus", self._fmu.getBooleanStatus, fmi2Terminated))
        reached = float(self._call("fmi2GetRealStatus", self._fmu.getRealStatus, fmi2LastSuccessfulTime))
        last = next((m.text for m in reversed(self.messages) if m.status != "ok"), "")
        return StepOutcome("discard", terminated, last, reached)

    def get_state(self) -> Any:
        """``fmi2GetFMUstate``."""
        return self._call("fmi2GetFMUstate", self._fmu.getFMUstate)

    def set_state(self, state: Any) -> None:
        """``fmi2SetFMUstate``."""
        self._call("fmi2SetFMUstate", self._fmu.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        """``fmi2FreeFMUstate``."""
        self._call("fmi2FreeFMUstate", self._fmu.freeFMUstate, state)

    def serialize_state(self, state: Any) -> bytes:
        """``fmi2SerializeFMUstate``."""
        return self._call("fmi2SerializeFMUstate", self._fmu.serializeFMUstate, state)

    def deserialize_state(self, data: bytes) -> Any:
        """``fmi2DeSerializeFMUstate``."""
        return self._call("fmi2DeSerializeFMUstate", self._fmu.deSerializeFMUstate, data)

    def terminate(self) -> None:
        """``fmi2Terminate``."""
        self._call("fmi2Terminate", self._fmu.terminate)

    def reset(self) -> None:
        """``fmi2Reset``: the instance as just instantiated, for another run; its messages forgotten."""
        self._call("fmi2Reset", self._fmu.reset)
        self.messages.clear()
        self.logged.value = 0
        self.time = None

    def exchange(self, outputs: list[str], inputs: list[str]) -> Exchange:
        """The :class:`Exchange` of these outputs and inputs, made once per instance (fmi2Reset keeps it)."""
        key = (tuple(outputs), tuple(inputs))
        found = self._exchanges.get(key)
        if found is None:
            found = self._exchanges[key] = Exchange(self, outputs, inputs)
        return found

    def free(self) -> None:
        """``fmi2FreeInstance``, and remove the extracted copy if this object made it.

        After fmi2Fatal the instance is abandoned instead: FMI 2.0 allows no
        further call, not even fmi2FreeInstance.
        """
        if self._alive:
            self._alive = False
            try:
                if not self.fatal:
                    self._fmu.freeInstance()
            finally:
                if self._own_dir and not self.fatal:
                    shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.free()


class Exchange:
    """The values a master exchanges with one slave at every communication step.

    Value-reference and value arrays are prepared once; each step is one
    ``fmi2SetReal`` of ``inputs``, one ``fmi2DoStep`` and one ``fmi2GetReal``
    (and one ``fmi2GetBoolean`` if there are Boolean outputs), straight
    through the FMU's C functions (prototypes of their own without argument
    conversion: the arguments are ctypes objects already).  A status worse
    than Warning is handled as :class:`Slave` handles it (a Discard from
    ``fmi2DoStep`` is an outcome, the rest raise
    :class:`~cosim.errors.FmuCallError`).

    Parameters
    ----------
    slave : Slave
        The slave.
    outputs : list of str
        Real or Boolean variables read after each step, in this order.
    inputs : list of str
        Real variables written before each step, in this order.

    What the C loop (:mod:`cosim.engine.native`) takes over: ``fmi2SetReal``, ``fmi2DoStep``,
    ``fmi2GetReal``, ``fmi2GetBoolean`` (the FMU's functions), ``component`` (the instance),
    ``in_vr``, ``real_vr``, ``bool_vr`` (the inputs' and the Real and Boolean outputs' value
    references) and ``real_at``, ``bool_at`` (where those outputs are in ``outputs``).
    """

    def __init__(self, slave: Slave, outputs: list[str], inputs: list[str]) -> None:
        self.slave = slave
        fmu = slave._fmu  # noqa: SLF001 - the same module
        # The library fmpy loaded, its functions called with the GIL held (ctypes.PyDLL): releasing and
        # taking it again costs about as much as one of these short calls (the FMUs step natively).
        # A call that reaches a Python slave takes the GIL again in this thread; the front holds no
        # lock of its own across a call into Python, so other threads cannot deadlock with it.
        dll = ctypes.PyDLL(fmu.dll._name, handle=fmu.dll._handle)  # noqa: SLF001
        self.fmi2GetReal, self.fmi2GetBoolean = dll.fmi2GetReal, dll.fmi2GetBoolean
        self.fmi2SetReal, self.fmi2DoStep = dll.fmi2SetReal, dll.fmi2DoStep
        self.component = ctypes.c_void_p(fmu.component)
        kinds = [slave.variable(n).type for n in outputs]
        if any(k not in ("Real", "Boolean") for k in kinds) or any(
                slave.variable(n).type != "Real" for n in inputs):
            msg = f"{slave.name}: the exchanged variables must be Reals (outputs may be Booleans)"
            raise CosimError(msg)
        self.real_at = [i for i, k in enumerate(kinds) if k == "Real"]
        self.bool_at = [i for i, k in enumerate(kinds) if k == "Boolean"]
        # the common case, Reals first: the values are the Reals' list plus the Booleans'
        self._reals_first = self.real_at == list(range(len(self.real_at)))
        self.real_vr = (ctypes.c_uint * len(self.real_at))(*(slave.variable(outputs[i]).valueReference
                                                           for i in self.real_at))
        self._out = (ctypes.c_double * len(self.real_at))()
        self._n_real = ctypes.c_size_t(len(self.real_at))
        self.bool_vr = (ctypes.c_uint * len(self.bool_at))(*(slave.variable(outputs[i]).valueReference
                                                            for i in self.bool_at))
        self._bools = (ctypes.c_int * len(self.bool_at))()
        self._n_bool = ctypes.c_size_t(len(self.bool_at))
        self.in_vr = (ctypes.c_uint * len(inputs))(*(slave.variable(n).valueReference for n in inputs))
        self._in = (ctypes.c_double * len(inputs))()
        self._n_in = ctypes.c_size_t(len(inputs))
        self._n = len(outputs)
        # the quickest ways from and to the C arrays: a memoryview's tolist, struct's pack_into
        self._out_view = memoryview(self._out).cast("B").cast("d")
        self._pack_inputs = struct.Struct(f"={len(inputs)}d").pack_into
        if slave.call_log is not None:  # --fmi-logging: these direct calls are logged too
            self.fmi2GetReal = _logged(slave, "fmi2GetReal", self.fmi2GetReal)
            self.fmi2GetBoolean = _logged(slave, "fmi2GetBoolean", self.fmi2GetBoolean)
            self.fmi2SetReal = _logged(slave, "fmi2SetReal", self.fmi2SetReal)
            self.fmi2DoStep = _logged(slave, "fmi2DoStep", self.fmi2DoStep)

    def check(self, function: str, status: int, since: int) -> None:
        """Raise :class:`~cosim.errors.FmuCallError` for a ``status`` of ``function`` worse than Warning.

        ``since``: how many messages the slave had logged before the call (the error names those after).
        """
        if status > 1:
            slave = self.slave
            slave.fatal = status == 4
            raise FmuCallError(slave.name, function, _STATUS[status] if 0 <= status < 6 else str(status),
                               slave.time, slave._problems(since))  # noqa: SLF001 - the same module

    def write(self, values: list[float]) -> None:
        """``fmi2SetReal`` of the inputs."""
        if values:
            self._pack_inputs(self._in, 0, *values)
            since = len(self.slave.messages)
            status = self.fmi2SetReal(self.component, self.in_vr, self._n_in, self._in)
            if status > 1:
                self.check("fmi2SetReal", status, since)

    def read(self) -> list[float]:
        """``fmi2GetReal`` (and ``fmi2GetBoolean``) of the outputs: a new list, in ``outputs`` order.

        Booleans are given as 1.0 (true) and 0.0 (false), as they are recorded.
        """
        since = len(self.slave.messages)
        status = self.fmi2GetReal(self.component, self.real_vr, self._n_real, self._out)
        if status > 1:
            self.check("fmi2GetReal", status, since)
        return self._out_view.tolist() if not self.bool_at else self._with_booleans(since)

    def _with_booleans(self, since: int) -> list[float]:
        """``fmi2GetBoolean`` of the Boolean outputs, and every output (the Reals read already) in order."""
        status = self.fmi2GetBoolean(self.component, self.bool_vr, self._n_bool, self._bools)
        if status > 1:
            self.check("fmi2GetBoolean", status, since)
        if self._reals_first:
            values = self._out_view.tolist()
            for v in self._bools:  # a loop: for one or two Booleans quicker than a comprehension
                values.append(1.0 if v else 0.0)
            return values
        values = [0.0] * self._n
        for i, v in zip(self.real_at, self._out):
            values[i] = v
        for i, v in zip(self.bool_at, self._bools):
            values[i] = 1.0 if v else 0.0
        return values

    def cycle(self, values: list[float], time: float, step: float) -> tuple[StepOutcome, list[float] | None]:
        """:meth:`write` of ``values``, :meth:`step`, and if the step completed :meth:`read`.

        The master's inner loop in one call (the three inlined: each Python
        call is a measurable part of a step of two native FMUs).  Returns the
        step's outcome and, if it is ``ok``, the outputs (else None: read
        them with :meth:`read`).
        """
        slave = self.slave
        since = len(slave.messages)
        c = self.component
        if values:
            self._pack_inputs(self._in, 0, *values)
            status = self.fmi2SetReal(c, self.in_vr, self._n_in, self._in)
            if status > 1:
                self.check("fmi2SetReal", status, since)
        status = self.fmi2DoStep(c, ctypes.c_double(time), ctypes.c_double(step), 1)
        if status > 1:
            if status != 2:
                slave.time = time
                self.check("fmi2DoStep", status, since)
            return slave.discarded(), None
        slave.time = time + step
        status = self.fmi2GetReal(c, self.real_vr, self._n_real, self._out)
        if status > 1:
            self.check("fmi2GetReal", status, since)
        return _OK, (self._out_view.tolist() if not self.bool_at else self._with_booleans(since))

    def step(self, time: float, step: float) -> StepOutcome:
        """``fmi2DoStep``; a Discard is returned as :meth:`Slave.do_step` returns it."""
        slave = self.slave
        since = len(slave.messages)
        status = self.fmi2DoStep(self.component, ctypes.c_double(time), ctypes.c_double(step), 1)
        if status <= 1:
            slave.time = time + step
            return _OK
        if status != 2:
            slave.time = time
            self.check("fmi2DoStep", status, since)
        return slave.discarded()


_OK = StepOutcome("ok")


_ARGUMENTS = {  # the argument names of the calls an Exchange makes itself, as FMI names them
    "fmi2GetReal": ("c", "vr", "nvr", "value"), "fmi2GetBoolean": ("c", "vr", "nvr", "value"),
    "fmi2SetReal": ("c", "vr", "nvr", "value"),
    "fmi2DoStep": ("c", "currentCommunicationPoint", "communicationStepSize",
                   "noSetFMUStatePriorToCurrentPoint"),
}
_STATUS_SHOWN = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")  # as fmpy's call logger shows them


def _shown_argument(value: Any) -> str:
    if isinstance(value, ctypes.Array):
        return "[" + ", ".join(str(v) for v in value) + "]"
    if isinstance(value, ctypes.c_void_p):
        return hex(value.value or 0)
    return str(getattr(value, "value", value))


def _logged(slave: Slave, function: str, call: Any) -> Any:
    """``call`` (an FMI function) writing a line to ``slave.call_log`` per call, as fmpy's logger does."""
    log = slave.call_log
    if log is None:
        return call
    names = _ARGUMENTS[function]

    def logged(*args: Any) -> int:
        status = call(*args)
        shown = ", ".join(f"{n}={_shown_argument(a)}" for n, a in zip(names, args))
        text = _STATUS_SHOWN[status] if 0 <= status < len(_STATUS_SHOWN) else str(status)
        log(f"{slave.name}: {function}({shown}) -> {text}")
        return status

    return logged
