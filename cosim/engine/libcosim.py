"""Run an ``.ssp`` package in OSP libcosim (through libcosimpy), for comparison runs.

libcosim's fixed-step algorithm steps every simulator from the same time
point and hands outputs to inputs between steps, i.e. Jacobi coupling; this
module runs a package that way and records the chosen variables at every
communication point, so that tests can compare it with the project's own
master in Jacobi mode.

libcosimpy reports failure as booleans (and with ``assert``, which ``-O``
removes); every status is checked here and turned into a
:class:`~cosim.errors.CosimError` with libcosim's last error message.
libcosim 0.11 (libcosimpy 0.0.6) initializes the FMUs in threads of its own
that catch nothing: an FMU that refuses a value in its initialization
(fmi2Error, say a ``targetSpeed`` of -1) ends the process (``terminate called
after throwing an instance of 'cosim::error'``).  So the initial values and
the package's bindings are checked against the FMUs' declared types and
ranges first (:func:`cosim.engine.plan.value_problem`), every problem at once;
the execution is destroyed on every way out, not when the collector finds it.
libcosimpy is a development dependency: nothing else in ``cosim`` imports
this module.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from libcosimpy._internal import get_last_error_message
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

from cosim.errors import CosimError
from cosim.fmi.fmu import read_model
from cosim.system.ssp import read_ssp

from .plan import value_problem

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

__all__ = ["run_with_libcosim"]

_NS = 1e-9  # libcosim's time unit [s]


def _last_error() -> str:
    """Libcosim's last error message."""
    try:
        return get_last_error_message() or "no message"
    except Exception:  # noqa: BLE001 - only the text of an error already being raised
        return "no message"


def _check(ok: Any, what: str) -> None:
    """Raise CosimError if a libcosimpy call reported failure."""
    if ok is not True:
        msg = f"libcosim: {what} failed: {_last_error()}"
        raise CosimError(msg)


def _steps(start: float, stop: float, step: float) -> tuple[int, int]:
    """Return (number of steps, step in ns); CosimError unless both are whole."""
    step_ns = round(step / _NS)
    if step_ns <= 0 or not math.isclose(step_ns * _NS, step, rel_tol=1e-9, abs_tol=0.0):
        msg = f"libcosim: step size {step!r} s is not a whole number of nanoseconds"
        raise CosimError(msg)
    n = round((stop - start) / step)
    if n < 1 or not math.isclose(n * step, stop - start, rel_tol=1e-9, abs_tol=1e-12):
        msg = (f"libcosim: stop time {stop!r} s is not a whole number of steps of {step!r} s "
               f"after the start time {start!r} s")
        raise CosimError(msg)
    return n, step_ns


def _execution(ssp: Path, step_ns: int | None) -> Any:
    """Create libcosim's execution of the package (``step_ns`` None: its own OSP step size)."""
    try:
        execution = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
    except AssertionError:
        execution = None
    # under python -O libcosimpy's assert is gone and a NULL execution comes back
    if execution is None or not getattr(execution, "_CosimExecution__ptr", None):
        msg = f"libcosim: cannot load {ssp.name}: {_last_error()}"
        raise CosimError(msg)
    return execution


def _release(*objects: Any) -> None:
    """Destroy libcosimpy's C objects now (libcosimpy does it in ``__del__``, when the object is collected).

    A traceback that holds a frame of :func:`run_with_libcosim` (``pytest.raises``, a notebook's last
    error) would keep the execution and its FMU instances alive until an arbitrary later collection.
    """
    for obj in objects:
        pointer = f"_{type(obj).__name__}__ptr"
        if obj is not None and getattr(obj, pointer, None) is not None:
            obj.__del__()  # cosim_execution_destroy, cosim_observer_destroy
            setattr(obj, pointer, None)  # its __del__ at collection then does nothing


def _value_problems(ssp: str, models: Mapping[str, Any], values: Mapping[str, Mapping[str, Any]],
                    what: str) -> list[str]:
    """Every value of ``values`` that an FMU would refuse in its initialization (type, declared range)."""
    problems = []
    for component, table in values.items():
        variables = {v.name: v for v in models[component].modelVariables} if component in models else {}
        for name, value in table.items():
            checked = value_problem(variables[name], value) if name in variables else (value,)
            if isinstance(checked, str):
                problems.append(f"libcosim: {what} {component}.{name} = {value!r}: {checked} (libcosim would "
                                f"end the process: an FMU error in its initialization aborts it; {ssp})")
    return problems


def _samples(observer: Any, index: int, reference: int, kind: Any, n: int,
             label: str) -> tuple[list[int], list[Any]]:
    """Time points [ns] and values of one variable at steps 0..n.

    libcosimpy (0.0.6) trims a sample array by counting zero step numbers,
    which also drops a real sample where step 0 is among them; so step 0 is
    read on its own (two samples asked, the first kept) and steps 1..n,
    which have no zero step number, in one call.
    """
    read = (observer.time_series_real_samples if kind == CosimVariableType.REAL
            else observer.time_series_integer_samples)
    try:
        t0, s0, v0 = read(index, reference, 0, 2)
        times, steps, values = read(index, reference, 1, n)
    except AssertionError as err:
        msg = f"libcosim: cannot read the samples of {label}: {err}"
        raise CosimError(msg) from None
    first = [(t, v) for t, s, v in zip(t0, s0, v0, strict=True) if s == 0]
    if len(first) != 1 or list(steps) != list(range(1, n + 1)):
        msg = (f"libcosim: the samples of {label} are incomplete "
               f"({len(first) + len(steps)} of {n + 1} communication points)")
        raise CosimError(msg)
    return [first[0][0], *times], [first[0][1], *values]


def _set_initial(execution: Any, index: int, variable: Any, value: Any, label: str) -> None:
    """Set one initial value, by the variable's type."""
    kind = CosimVariableType(variable.type)
    setters = {CosimVariableType.REAL: (execution.real_initial_value, float),
               CosimVariableType.INTEGER: (execution.integer_initial_value, int),
               CosimVariableType.BOOLEAN: (execution.boolean_initial_value, bool),
               CosimVariableType.STRING: (execution.string_initial_value, str)}
    setter, convert = setters[kind]
    _check(setter(index, variable.reference, convert(value)), f"setting the initial value of {label}")


def run_with_libcosim(ssp_path: str | Path, stop_time: float, step_size: float | None,
                      variables: Mapping[str, Sequence[str]],
                      initial_values: Mapping[str, Mapping[str, Any]] | None = None,
                      log_level: str = "warning") -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Run an SSP package in libcosim's fixed-step (Jacobi) algorithm.

    Parameters
    ----------
        ssp_path        the ``.ssp`` package (validated by :func:`cosim.system.ssp.read_ssp` first)
        stop_time       end of the run [s]; it starts at the package's start time
        step_size       communication step [s] (None: the package's OSP step size)
        variables       component -> names of the Real or Integer variables to record
        initial_values  component -> {variable: value}, set before initialization
                        (after the package's parameter bindings, so they take precedence)
        log_level       libcosim's console log level: trace, debug, info, warning,
                        error or fatal

    Returns the times of the communication points, start to stop, and
    ``{"component.variable": values}`` at those times.  An output's value at
    t_k is the one after the step that ends at t_k; an input's, the value it
    held during that step (libcosim sets inputs at the start of the next
    step), so a connected input lags its output by one step, and its value
    at the start time is its start value.
    """
    ssp = Path(ssp_path)
    scratch = Path(tempfile.mkdtemp(prefix="libcosim_ssp_"))
    try:
        system = read_ssp(ssp, scratch)
        models = {name: read_model(path, name) for name, path in system.fmus.items()}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    problems = _value_problems(ssp.name, models, system.parameters, "the binding of")
    problems += _value_problems(ssp.name, models, initial_values or {}, "the initial value")
    if problems:
        raise CosimError("\n".join(problems))
    step = system.step_size if step_size is None else step_size
    if step is None:
        msg = f"libcosim: {ssp.name} gives no step size, and none was given"
        raise CosimError(msg)
    n, step_ns = _steps(system.start_time, stop_time, step)

    try:
        log_output_level(CosimLogLevel[log_level.upper()])
    except KeyError:
        msg = f"libcosim: unknown log level {log_level!r}"
        raise CosimError(msg) from None
    # without a step size libcosim takes the package's osp:FixedStepAlgorithm itself; the
    # check of the end time below then confirms that it read the step read_ssp read
    execution = _execution(ssp, None if step_size is None else step_ns)
    observer = CosimObserver.create_time_series()
    try:
        return _run(execution, observer, ssp, system, n, step, step_ns, variables, initial_values or {})
    finally:
        _release(execution, observer)


def _run(execution: Any, observer: Any, ssp: Path, system: Any, n: int, step: float, step_ns: int,
         variables: Mapping[str, Sequence[str]],
         initial_values: Mapping[str, Mapping[str, Any]]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """:func:`run_with_libcosim` once the execution is made: names checked, values set, stepped, read."""
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    described = {name: {v.name.decode(): v for v in execution.slave_variables(i)}
                 for name, i in index.items()}

    # every unknown name at once
    problems: list[str] = []
    wanted: list[tuple[str, int, Any]] = []
    for component, names in variables.items():
        for name in names:
            label = f"{component}.{name}"
            var = described.get(component, {}).get(name)
            if component not in described:
                problems.append(f"libcosim: no component {component!r} in {ssp.name}")
                break
            if var is None:
                problems.append(f"libcosim: no variable {name!r} on {component!r}")
            elif CosimVariableType(var.type) not in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                problems.append(f"libcosim: {label} is {CosimVariableType(var.type).name.lower()}; "
                                "only real and integer variables can be recorded")
            else:
                wanted.append((label, index[component], var))
    for component, values in initial_values.items():
        if component not in described:
            problems.append(f"libcosim: initial values for {component!r}: no such component")
            continue
        problems += [f"libcosim: initial value for {component}.{name}: no variable {name!r} on "
                     f"{component!r}" for name in values if name not in described[component]]
    if problems:
        raise CosimError("\n".join(problems))

    for component, values in initial_values.items():
        for name, value in values.items():
            _set_initial(execution, index[component], described[component][name], value,
                         f"{component}.{name}")
    _check(execution.add_observer(observer), "adding the time-series observer")
    for label, i, var in wanted:
        _check(observer.start_time_series(i, var.reference, CosimVariableType(var.type)),
               f"observing {label}")

    _check(execution.step(n), f"stepping {n} steps of {step!r} s")
    status = execution.status()
    if status.error_code != 0 or status.current_time != round(system.start_time / _NS) + n * step_ns:
        msg = (f"libcosim: the run stopped at t = {status.current_time * _NS:g} s "
               f"(error code {status.error_code}): {_last_error()}")
        raise CosimError(msg)

    times: np.ndarray | None = None
    results: dict[str, np.ndarray] = {}
    for label, i, var in wanted:
        t_ns, values = _samples(observer, i, var.reference, CosimVariableType(var.type), n, label)
        t = np.asarray(t_ns, dtype=np.int64) * _NS
        if times is None:
            times = t
        elif not np.array_equal(t, times):
            msg = f"libcosim: {label} was sampled at other times than the other variables"
            raise CosimError(msg)
        results[label] = np.asarray(values)
    if times is None:
        times = system.start_time + np.arange(n + 1) * step
    return times, results
