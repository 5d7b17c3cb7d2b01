"""Call an FMU's FMI 2.0 functions directly through ctypes, as a careless or hostile host would.

``python tests/support/fmi_probe.py FMU SCENARIO`` runs one scenario in its own
process (a crash is then the child's, seen by the test as its exit status)
and prints a JSON object of what it observed: the statuses returned and the
messages logged.  The scenarios are the functions named ``scenario_*`` below;
tests/test_fmi_boundary.py runs each and checks the result.
"""

from __future__ import annotations

import ctypes
import json
import math
import struct
import sys
import tempfile
from ctypes import CFUNCTYPE, POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
LAST_SUCCESSFUL_TIME, TERMINATED = 2, 3  # fmi2StatusKind
CO_SIMULATION, MODEL_EXCHANGE = 1, 0


def fnv1a(data: bytes) -> int:
    """64-bit FNV-1a, the checksum of the documented serialized-state format (docs/fmi-boundary.md)."""
    h = 14695981039346656037
    for b in data:
        h = ((h ^ b) * 1099511628211) % 2**64
    return h


class Raw:
    """One FMU's binary, loaded with ctypes; every call returns its raw status."""

    def __init__(self, fmu: str, folder: str | None = None) -> None:
        self.md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.folder = Path(folder or extract(fmu))
        identifier = self.md.coSimulation.modelIdentifier
        self.lib = ctypes.CDLL(str(self.folder / "binaries" / "linux64" / f"{identifier}.so"))
        self.messages: list[tuple[int, str, str]] = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        f = self.lib
        f.fmi2Instantiate.restype = c_void_p
        f.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, POINTER(fmi2CallbackFunctions),
                                      c_int, c_int]
        f.fmi2FreeInstance.argtypes = [c_void_p]
        f.fmi2FreeInstance.restype = None
        for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
                     "fmi2Reset"):
            getattr(f, name).argtypes = [c_void_p]
        f.fmi2SetupExperiment.argtypes = [c_void_p, c_int, c_double, c_double, c_int, c_double]
        f.fmi2DoStep.argtypes = [c_void_p, c_double, c_double, c_int]
        for kind, ctype in (("Real", c_double), ("Integer", c_int), ("Boolean", c_int)):
            getattr(f, f"fmi2Get{kind}").argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(ctype)]
            getattr(f, f"fmi2Set{kind}").argtypes = [c_void_p, POINTER(c_uint), c_size_t, POINTER(ctype)]
        f.fmi2GetFMUstate.argtypes = [c_void_p, POINTER(c_void_p)]
        f.fmi2SetFMUstate.argtypes = [c_void_p, c_void_p]
        f.fmi2FreeFMUstate.argtypes = [c_void_p, POINTER(c_void_p)]
        f.fmi2SerializedFMUstateSize.argtypes = [c_void_p, c_void_p, POINTER(c_size_t)]
        f.fmi2SerializeFMUstate.argtypes = [c_void_p, c_void_p, c_char_p, c_size_t]
        f.fmi2DeSerializeFMUstate.argtypes = [c_void_p, c_char_p, c_size_t, POINTER(c_void_p)]
        f.fmi2GetRealStatus.argtypes = [c_void_p, c_int, POINTER(c_double)]
        f.fmi2GetBooleanStatus.argtypes = [c_void_p, c_int, POINTER(c_int)]
        f.fmi2SetDebugLogging.argtypes = [c_void_p, c_int, c_size_t, POINTER(c_char_p)]

    def _log(self, _env: object, _name: bytes, status: int, category: bytes, message: bytes) -> None:
        self.messages.append((status, (category or b"").decode(), (message or b"").decode()))

    def uri(self) -> bytes:
        return (self.folder / "resources").as_uri().encode()

    def instantiate(self, name: str = "probe", guid: str | None = None, kind: int = CO_SIMULATION,
                    uri: bytes | None = None, logging_on: bool = True) -> int | None:
        return self.lib.fmi2Instantiate(name.encode(), kind, (self.md.guid if guid is None else guid).encode(),
                                        uri or self.uri(), byref(self.callbacks), 0, int(logging_on))

    def initialize(self, c: int, start: float = 0.0, **values: float) -> list[int]:
        statuses = [self.lib.fmi2SetupExperiment(c, 0, 0.0, start, 0, 0.0),
                    self.lib.fmi2EnterInitializationMode(c)]
        for name, value in values.items():
            statuses.append(self.set(c, name, value))
        statuses.append(self.lib.fmi2ExitInitializationMode(c))
        return statuses

    def _kind(self, name: str) -> str:
        return next(v.type for v in self.md.modelVariables if v.name == name)

    def set(self, c: int, name: str, value: float) -> int:
        kind = self._kind(name)
        ctype = c_double if kind == "Real" else c_int
        return getattr(self.lib, f"fmi2Set{kind}")(c, (c_uint * 1)(self.vr[name]), 1, (ctype * 1)(value))

    def get(self, c: int, name: str, kind: str | None = None) -> tuple[int, float]:
        kind = kind or self._kind(name)
        ctype = c_double if kind == "Real" else c_int
        out = (ctype * 1)()
        vr = self.vr[name] if isinstance(name, str) and name in self.vr else int(name)
        status = getattr(self.lib, f"fmi2Get{kind}")(c, (c_uint * 1)(vr), 1, out)
        return status, out[0]

    def step(self, c: int, t: float, h: float) -> int:
        return self.lib.fmi2DoStep(c, t, h, 1)

    def get_state(self, c: int) -> tuple[int, int]:
        s = c_void_p()
        return self.lib.fmi2GetFMUstate(c, byref(s)), s.value

    def serialize(self, c: int, s: int) -> tuple[int, bytes]:
        n = c_size_t()
        status = self.lib.fmi2SerializedFMUstateSize(c, s, byref(n))
        if status != OK:
            return status, b""
        buffer = ctypes.create_string_buffer(n.value)
        status = self.lib.fmi2SerializeFMUstate(c, s, buffer, n.value)
        return status, buffer.raw

    def deserialize(self, c: int, data: bytes) -> tuple[int, int | None]:
        s = c_void_p()
        return self.lib.fmi2DeSerializeFMUstate(c, data, len(data), byref(s)), s.value

    def errors(self, since: int = 0) -> list[str]:
        return [m for status, _, m in self.messages[since:] if status >= ERROR]


def _started(fmu: Raw, **values: float) -> int:
    c = fmu.instantiate()
    assert c, fmu.messages
    statuses = fmu.initialize(c, **values)
    assert statuses == [OK] * len(statuses), (statuses, fmu.messages)
    return c


def _state_value(fmu: Raw) -> str:
    return "roll" if "roll" in fmu.vr and fmu._kind("roll") == "Real" else next(iter(fmu.vr))


# -- 3. calling sequence ---------------------------------------------------------------------
def scenario_exit_without_enter(fmu: Raw) -> dict:
    c = fmu.instantiate()
    return {"status": fmu.lib.fmi2ExitInitializationMode(c), "errors": fmu.errors(),
            "then": fmu.initialize(c)}


def scenario_enter_twice(fmu: Raw) -> dict:
    c = fmu.instantiate()
    fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    first = fmu.lib.fmi2EnterInitializationMode(c)
    return {"first": first, "status": fmu.lib.fmi2EnterInitializationMode(c), "errors": fmu.errors(),
            "then": fmu.lib.fmi2ExitInitializationMode(c)}


def scenario_exit_twice(fmu: Raw) -> dict:
    c = _started(fmu)
    return {"status": fmu.lib.fmi2ExitInitializationMode(c), "errors": fmu.errors(),
            "then": fmu.step(c, 0.0, 0.01)}


def scenario_setup_after_initialization(fmu: Raw) -> dict:
    c = _started(fmu)
    return {"status": fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 5.0, 0, 0.0), "errors": fmu.errors(),
            "then": fmu.step(c, 0.0, 0.01)}


def scenario_step_after_terminate(fmu: Raw) -> dict:
    c = _started(fmu)
    fmu.step(c, 0.0, 0.01)
    terminated = fmu.lib.fmi2Terminate(c)
    return {"terminate": terminated, "status": fmu.step(c, 0.01, 0.01), "errors": fmu.errors()}


def scenario_exit_after_stepping(fmu: Raw) -> dict:
    c = _started(fmu)
    for k in range(10):
        fmu.step(c, k * 0.01, 0.01)
    return {"status": fmu.lib.fmi2ExitInitializationMode(c), "errors": fmu.errors(),
            "then": fmu.step(c, 0.1, 0.01), "from_zero": fmu.step(c, 0.0, 0.01)}


def scenario_set_after_initialization(fmu: Raw) -> dict:
    name = "mB" if "mB" in fmu.vr else "targetSpeed"
    c = _started(fmu)
    before = fmu.get(c, name)[1]
    status = fmu.set(c, name, 2.5 * before)
    start = "roll_start" if "roll_start" in fmu.vr else "maneuver"
    status_start = fmu.set(c, start, 1)
    return {"status": status, "status_start": status_start, "errors": fmu.errors(),
            "read_back": fmu.get(c, name)[1], "before": before}


def scenario_parameter_not_applied_by_state_restore(fmu: Raw) -> dict:
    """The old defect: a refused parameter must not come back through get/set FMU state."""
    c = _started(fmu, roll_start=0.05)
    for k in range(10):
        fmu.step(c, k * 0.01, 0.01)
    energy = fmu.get(c, "kineticEnergy")[1]
    refused = fmu.set(c, "mB", 8.5)
    status, s = fmu.get_state(c)
    restored = fmu.lib.fmi2SetFMUstate(c, s)
    return {"refused": refused, "restored": restored, "energy_before": energy,
            "energy_after": fmu.get(c, "kineticEnergy")[1], "mB": fmu.get(c, "mB")[1]}


def scenario_set_output(fmu: Raw) -> dict:
    name = "roll" if "kineticEnergy" in fmu.vr else "steerTorque"
    c = _started(fmu)
    return {"status": fmu.set(c, name, 0.3), "errors": fmu.errors(), "then": fmu.step(c, 0.0, 0.01)}


def scenario_step_after_discard(fmu: Raw) -> dict:
    c = _started(fmu, roll_start=1.1, speed_start=1.0)
    statuses = []
    for k in range(500):
        statuses.append(fmu.step(c, k * 0.01, 0.01))
        if statuses[-1] != OK:
            break
    t = c_double()
    fmu.lib.fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, byref(t))
    done = c_int()
    fmu.lib.fmi2GetBooleanStatus(c, TERMINATED, byref(done))
    since = len(fmu.messages)
    after = fmu.step(c, t.value, 0.01)
    fall = [m for status, _, m in fmu.messages if status == DISCARD]
    return {"last": statuses[-1], "steps": len(statuses), "last_successful_time": t.value,
            "terminated": done.value, "after": after, "errors": fmu.errors(since), "fall": fall,
            "terminate": fmu.lib.fmi2Terminate(c)}


def scenario_maneuver_out_of_range(fmu: Raw) -> dict:
    c = fmu.instantiate()
    fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    fmu.lib.fmi2EnterInitializationMode(c)
    fmu.set(c, "maneuver", 99)
    status = fmu.lib.fmi2ExitInitializationMode(c)
    errors = fmu.errors()
    fmu.set(c, "maneuver", 1)
    return {"status": status, "errors": errors, "then": fmu.lib.fmi2ExitInitializationMode(c),
            "after_init": fmu.set(c, "maneuver", 3)}


# -- 4. fmi2Error is reachable, the instance stays usable ----------------------------------------
def scenario_unknown_reference_and_wrong_type(fmu: Raw) -> dict:
    c = _started(fmu)
    unknown = fmu.get(c, "9999", kind="Real")[0]
    real_as_integer = fmu.lib.fmi2GetInteger(c, (c_uint * 1)(fmu.vr[_state_value(fmu)]), 1, (c_int * 1)())
    integer_name = next(v.name for v in fmu.md.modelVariables if v.type in ("Integer", "Boolean"))
    integer_as_real = fmu.lib.fmi2GetReal(c, (c_uint * 1)(fmu.vr[integer_name]), 1, (c_double * 1)())
    return {"unknown": unknown, "real_as_integer": real_as_integer, "integer_as_real": integer_as_real,
            "errors": fmu.errors(), "then": fmu.step(c, 0.0, 0.01),
            "read": fmu.get(c, _state_value(fmu))[0]}


# -- 5. pointers ---------------------------------------------------------------------------------
def scenario_bad_instance_pointers(fmu: Raw) -> dict:
    c = _started(fmu)
    fmu.lib.fmi2FreeInstance(c)
    fmu.lib.fmi2FreeInstance(c)  # twice: nothing happens
    fmu.lib.fmi2FreeInstance(None)
    never = ctypes.addressof(ctypes.create_string_buffer(64))
    fmu.lib.fmi2FreeInstance(never)
    result = {"freed": fmu.step(c, 0.0, 0.01), "never": fmu.step(never, 0.0, 0.01),
              "null": fmu.lib.fmi2Terminate(None)}
    again = _started(fmu)  # the host goes on
    result["again"] = fmu.step(again, 0.0, 0.01)
    fmu.lib.fmi2FreeInstance(again)
    return result


def scenario_bad_state_pointers(fmu: Raw) -> dict:
    c = _started(fmu)
    _, s = fmu.get_state(c)
    first = fmu.lib.fmi2FreeFMUstate(c, byref(c_void_p(s)))
    result = {"first_free": first, "second_free": fmu.lib.fmi2FreeFMUstate(c, byref(c_void_p(s))),
              "set_freed": fmu.lib.fmi2SetFMUstate(c, s), "set_null": fmu.lib.fmi2SetFMUstate(c, None),
              "set_arbitrary": fmu.lib.fmi2SetFMUstate(c, 0xDEADBEEF),
              "free_null": fmu.lib.fmi2FreeFMUstate(c, byref(c_void_p(None)))}
    n = c_size_t()
    result["size_null"] = fmu.lib.fmi2SerializedFMUstateSize(c, None, byref(n))
    result["serialize_null"] = fmu.lib.fmi2SerializeFMUstate(c, None, ctypes.create_string_buffer(8), 8)
    other = _started(fmu)
    _, theirs = fmu.get_state(other)
    result["other_instance"] = fmu.lib.fmi2SetFMUstate(c, theirs)
    result["then"] = fmu.step(c, 0.0, 0.01)
    fmu.lib.fmi2FreeInstance(c)
    fmu.lib.fmi2FreeInstance(other)
    return result


# -- 6. instantiate ----------------------------------------------------------------------------
def scenario_instantiate_checks(fmu: Raw) -> dict:
    result = {}
    for case, kwargs in {"wrong_guid": {"guid": "{00000000-0000-0000-0000-000000000000}"},
                         "empty_guid": {"guid": ""},
                         "model_exchange": {"kind": MODEL_EXCHANGE},
                         "bad_uri": {"uri": b"http://example.invalid/resources"},
                         "missing_folder": {"uri": b"file:///nonexistent/resources"}}.items():
        since = len(fmu.messages)
        c = fmu.instantiate(**kwargs)
        result[case] = {"null": c is None, "messages": [m for _, _, m in fmu.messages[since:]]}
    c = fmu.instantiate()
    result["valid"] = c is not None
    return result


def scenario_folder_with_equals_sign(fmu: Raw) -> dict:
    folder = Path(tempfile.mkdtemp(prefix="a=b c%d_"))
    other = Raw(sys.argv[1], extract(sys.argv[1], str(folder)))
    c = _started(other)
    return {"uri": other.uri().decode(), "step": other.step(c, 0.0, 0.01), "errors": other.errors()}


# -- 7. logging ----------------------------------------------------------------------------------
def scenario_logging_off_still_reports_errors(fmu: Raw) -> dict:
    c = fmu.instantiate(logging_on=False)
    status = fmu.lib.fmi2ExitInitializationMode(c)
    categories = (c_char_p * 2)(b"logStatusError", b"logNoSuchCategory")
    since = len(fmu.messages)
    unknown = fmu.lib.fmi2SetDebugLogging(c, 1, 2, categories)
    unknown_errors = fmu.errors(since)
    since = len(fmu.messages)
    later = fmu.lib.fmi2ExitInitializationMode(c)
    return {"status": status, "errors": fmu.errors(), "unknown": unknown, "unknown_errors": unknown_errors,
            "later": later, "later_errors": fmu.errors(since),
            "known": fmu.lib.fmi2SetDebugLogging(c, 1, 1, (c_char_p * 1)(b"logStatusError"))}


# -- 8. time -------------------------------------------------------------------------------------
def scenario_time_resolution(fmu: Raw) -> dict:
    c = fmu.instantiate()
    nan_start = fmu.lib.fmi2SetupExperiment(c, 0, 0.0, math.nan, 0, 0.0)
    inf_start = fmu.lib.fmi2SetupExperiment(c, 0, 0.0, math.inf, 0, 0.0)
    statuses = [fmu.lib.fmi2SetupExperiment(c, 0, 0.0, 1e15, 0, 0.0), fmu.lib.fmi2EnterInitializationMode(c),
                fmu.lib.fmi2ExitInitializationMode(c)]
    since = len(fmu.messages)
    tiny = fmu.step(c, 1e15, 0.01)
    return {"nan_start": nan_start, "inf_start": inf_start, "init": statuses, "tiny": tiny,
            "errors": fmu.errors(), "tiny_errors": fmu.errors(since), "then": fmu.step(c, 1e15, 1.0)}


# -- 9. FMU state integrity ------------------------------------------------------------------------
HEADER = struct.Struct("=8sII64sddIIQ")  # the front's header (docs/fmi-boundary.md)


def _split(data: bytes) -> tuple[tuple, bytes]:
    return HEADER.unpack_from(data), data[HEADER.size:-8]


def _join(header: tuple, payload: bytes) -> bytes:
    head = list(header)
    head[-1] = len(payload)
    body = HEADER.pack(*head) + payload
    return body + struct.pack("=Q", fnv1a(body))


def scenario_state_integrity(fmu: Raw) -> dict:
    c = _started(fmu, **({"roll_start": 0.05} if "roll_start" in fmu.vr else {}))
    for k in range(10):
        fmu.step(c, k * 0.01, 0.01)
    _, s = fmu.get_state(c)
    _, data = fmu.serialize(c, s)
    header, payload = _split(data)
    flipped = bytearray(data)
    flipped[HEADER.size + len(payload) // 2] ^= 0x01
    other_guid = list(header)
    other_guid[3] = b"{11111111-2222-3333-4444-555555555555}"
    nan_time = list(header)
    nan_time[4] = math.nan
    cases = {"valid": data, "flipped": bytes(flipped), "truncated": data[:-20], "empty": b"",
             "other_guid": _join(tuple(other_guid), payload), "nan_time": _join(tuple(nan_time), payload),
             "garbage": bytes(range(256)) * 4}
    result = {"header": [header[0].decode(), header[1], header[3].rstrip(b"\0").decode()],
              "guid": fmu.md.guid}
    for case, blob in cases.items():
        since = len(fmu.messages)
        status, restored = fmu.deserialize(c, blob)
        result[case] = {"status": status, "errors": fmu.errors(since)}
        if status == OK:
            result[case]["set"] = fmu.lib.fmi2SetFMUstate(c, restored)
    return result


def scenario_invalid_state_content(fmu: Raw) -> dict:
    """Well-formed, correctly summed states whose content is not a state of this bicycle."""
    c = _started(fmu, roll_start=0.05)
    for k in range(10):
        fmu.step(c, k * 0.01, 0.01)
    _, s = fmu.get_state(c)
    _, data = fmu.serialize(c, s)
    header, payload = _split(data)
    state = json.loads(payload)
    roll = state["simulator"]["y"][3]

    def forged(change: callable) -> bytes:
        copy = json.loads(payload)
        change(copy)
        return _join(header, json.dumps(copy).encode())

    def set_roll(st: dict, value: float) -> None:
        st["simulator"]["y"][3] = value

    def set_derivative(st: dict) -> None:
        st["simulator"]["f"][0] *= 1.5

    def set_time(st: dict) -> None:
        st["simulator"]["t"] = math.nan

    cases = {"roll_beyond_limit": forged(lambda st: set_roll(st, 3.0)),
             "roll_nan": forged(lambda st: set_roll(st, math.nan)),
             "time_nan": forged(set_time),
             "derivative_mismatch": forged(set_derivative),
             "moved_x": forged(lambda st: st["simulator"]["y"].__setitem__(0, st["simulator"]["y"][0] + 0.1))}
    result = {"roll": roll}
    reference_state = fmu.get_state(c)[1]
    for case, blob in cases.items():
        since = len(fmu.messages)
        status, restored = fmu.deserialize(c, blob)
        set_status = fmu.lib.fmi2SetFMUstate(c, restored) if status == OK else None
        result[case] = {"deserialize": status, "set": set_status, "errors": fmu.errors(since),
                        "roll_after": fmu.get(c, "roll")[1]}
        fmu.lib.fmi2SetFMUstate(c, reference_state)
    result["then"] = fmu.step(c, 0.1, 0.01)
    return result


def scenario_state_of_another_fmu(fmu: Raw) -> dict:
    other_path = sys.argv[3]
    other = Raw(other_path)
    oc = _started(other)
    _, s = other.get_state(oc)
    _, data = other.serialize(oc, s)
    c = _started(fmu)
    since = len(fmu.messages)
    status, _ = fmu.deserialize(c, data)
    return {"status": status, "errors": fmu.errors(since), "then": fmu.step(c, 0.0, 0.01)}


# -- 10 and 11. values ---------------------------------------------------------------------------
def scenario_non_finite_input(fmu: Raw) -> dict:
    name = "steerTorque" if "kineticEnergy" in fmu.vr else "roll"
    c = _started(fmu)
    fmu.set(c, name, 0.125)
    result = {case: fmu.set(c, name, value) for case, value in
              {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}.items()}
    result["errors"] = fmu.errors()
    result["value"] = fmu.get(c, name)[1]
    result["then"] = fmu.step(c, 0.0, 0.01)
    return result


def scenario_refused_values_name_the_variable(fmu: Raw) -> dict:
    cases = ({"tolerance": 5e-324}, {"tolerance": 1e-300}, {"tolerance": 0.5}, {"roll_start": 2.0}) \
        if "kineticEnergy" in fmu.vr else \
        ({"lqrRollScale": 1e-300}, {"lqrTorqueScale": 1e300}, {"maxRollReference": 5.0})
    result = {}
    for values in cases:
        c = fmu.instantiate()
        since = len(fmu.messages)
        statuses = fmu.initialize(c, **values)
        result[next(iter(values))+"="+repr(next(iter(values.values())))] = {
            "exit": statuses[-1], "errors": fmu.errors(since)}
        fmu.lib.fmi2FreeInstance(c)
    if "kineticEnergy" in fmu.vr:
        c = fmu.instantiate()
        since = len(fmu.messages)
        result["setup_tolerance"] = {"status": fmu.lib.fmi2SetupExperiment(c, 1, 1e-300, 0.0, 0, 0.0),
                                     "errors": fmu.errors(since)}
    return result


# -- the second hostile round (issue 23) -----------------------------------------------------------
def scenario_resources_of_another_fmu(fmu: Raw) -> dict:
    """This FMU's binary, instantiated with the other FMU's resources folder (its right GUID)."""
    other = Raw(sys.argv[3])
    since = len(fmu.messages)
    c = fmu.instantiate(uri=other.uri())
    return {"null": c is None, "errors": fmu.errors(since)}


def scenario_header_time_edited(fmu: Raw) -> dict:
    """A serialized state whose header time, or whose content's time, is edited; its checksum made right."""
    c = _started(fmu, **({"roll_start": 0.05} if "roll_start" in fmu.vr else {}))
    for k in range(3):
        fmu.step(c, k * 0.01, 0.01)
    _, s = fmu.get_state(c)
    _, data = fmu.serialize(c, s)
    header, payload = _split(data)
    result = {"time": header[4]}
    for case, value in (("header_100", 100.0), ("header_minus_zero", -0.0)):
        edited = list(header)
        edited[4] = value
        since = len(fmu.messages)
        status, _ = fmu.deserialize(c, _join(tuple(edited), payload))
        result[case] = {"status": status, "errors": fmu.errors(since)}
    state = json.loads(payload)
    if "simulator" in state:
        state["simulator"]["t"] = 100.0
    else:
        state["time"] = 100.0
    since = len(fmu.messages)
    status, _ = fmu.deserialize(c, _join(header, json.dumps(state).encode()))
    result["content_100"] = {"status": status, "errors": fmu.errors(since)}
    result["then"] = fmu.step(c, 0.03, 0.01)
    return result


def scenario_huge_steps(fmu: Raw) -> dict:
    """fmi2DoStep with communication steps of 1e50 s and the largest double."""
    result = {}
    for case, h in (("1e50", 1e50), ("1e300", 1e300), ("max", sys.float_info.max)):
        c = _started(fmu)
        since = len(fmu.messages)
        status = fmu.step(c, 0.0, h)
        out = c_double()
        fmu.lib.fmi2GetRealStatus(c, LAST_SUCCESSFUL_TIME, byref(out))
        result[case] = {"status": status, "messages": [m for _, _, m in fmu.messages[since:]],
                        "last_successful_time": out.value}
        fmu.lib.fmi2FreeInstance(c)
    return result


def main() -> int:
    """Run the scenario named on the command line; print what it observed as JSON."""
    fmu = Raw(sys.argv[1])
    result = globals()[f"scenario_{sys.argv[2]}"](fmu)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
