"""The front's Python half: create a pythonfmu slave and call it, every failure one line of the log.

The builder compiles this file's text into the FMU's binary (``front_model.c``);
the front (``bridge.c``) runs it once per process in whatever CPython from 3.9
to 3.13 it started or found running, under a private name, and calls
:func:`start`, :func:`call`, :func:`reset` and :func:`state_time`.  It does
what pythonfmu's own binary did, without its defects: the slave module is
imported once (not the script executed again for every instance), one lock
makes the first instantiations of concurrent threads wait for each other,
every exception becomes one log line that names what failed and how to fix
it (a missing numpy names the interpreter and the pip command), and
pythonfmu's builder is never imported at run time.

Only the standard library, and what Python 3.9 runs.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import threading
from pathlib import Path
from types import ModuleType
from typing import Any

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
NONE = None  # what the front passes for an undefined stop time or tolerance

# The first instantiations of threads that start at once wait here: imports run once, one at a time.
# One lock for the whole process, shared by every FMU's front (each runs its own copy of this module; two
# copies of one FMU import the same modules): kept on the sys module, where setdefault is atomic.
_lock = sys.__dict__.setdefault("_bicycle_fmu_front_lock", threading.RLock())

Log = list  # of (status, category or None, message)


class RefusalError(Exception):
    """A reason to create no slave, already worded for the log."""


def _where(exc: BaseException) -> str:
    """`` (file, line N)`` of the innermost frame of ``exc``'s traceback, or ''."""
    import traceback  # only for a failure: it costs 15 ms to import

    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    return f" ({Path(frames[-1].filename).name}, line {frames[-1].lineno})"


def describe(exc: BaseException) -> str:
    """One line for an exception raised by a slave or its import, with the fix where one is known."""
    if isinstance(exc, RefusalError):
        return str(exc)
    text = f"{type(exc).__name__}: {' '.join(str(exc).split()) or '(no message)'}"
    if isinstance(exc, SyntaxError):
        text += f" ({Path(exc.filename or '?').name}, line {exc.lineno})"
    else:
        text += _where(exc)
    if isinstance(exc, ImportError) and exc.name:
        top = exc.name.split(".")[0]
        python = sys.executable or "python"
        if top == "numpy":
            text += f". numpy is missing in the running interpreter ({python}): {python} -m pip install numpy"
        elif top != "pythonfmu":
            text += f". The FMU needs only numpy besides what it carries; {top!r} is not there"
    return text


def _drain(slave: Any, log: Log) -> None:
    """Move the messages the slave logged (pythonfmu's log_queue) into ``log``."""
    queue = getattr(slave, "log_queue", None)
    if not queue:
        return
    for message in queue:
        category = getattr(message, "category", None)
        log.append((int(getattr(message, "status", OK)), None if category is None else str(category),
                    str(getattr(message, "msg", ""))))
    del queue[:]


def _lean_pythonfmu(resources: str) -> None:
    """Make ``import pythonfmu.<module>`` work without running pythonfmu's ``__init__``.

    That ``__init__`` imports pythonfmu's builder (argparse, zipfile, inspect, ...), which a slave
    never needs.  The package is made from the copy the FMU carries, with its ``__init__`` run only
    when something asks for a name it defines (PEP 562).
    """
    folder = Path(resources) / "pythonfmu"
    init = folder / "__init__.py"
    loaded = sys.modules.get("pythonfmu")
    if loaded is not None:
        path = getattr(loaded, "__path__", None)
        if getattr(loaded, "__bicycle_fmu_lean__", False) and path is not None and str(folder) not in path:
            path.insert(0, str(folder))  # this FMU's copy first: an earlier FMU's folder may be gone
        return
    if not init.is_file():
        return  # the interpreter's own pythonfmu, imported as usual
    spec = importlib.util.spec_from_file_location("pythonfmu", init, submodule_search_locations=[str(folder)])
    package = importlib.util.module_from_spec(spec)
    done: list[bool] = []

    def __getattr__(name: str) -> Any:  # noqa: N807 - PEP 562
        if not done:
            done.append(True)
            del package.__getattr__
            spec.loader.exec_module(package)
        try:
            return package.__dict__[name]
        except KeyError:
            msg = f"module 'pythonfmu' has no attribute {name!r}"
            raise AttributeError(msg) from None

    package.__getattr__ = __getattr__
    package.__bicycle_fmu_lean__ = True  # the other FMUs' fronts know it by this
    sys.modules["pythonfmu"] = package


def _slave_class(module: ModuleType, model: str) -> type:
    """The slave class of ``module``: pythonfmu's rule (the deepest Fmi2Slave subclass), named ``model``."""
    best, depth = None, 0
    for value in list(vars(module).values()):
        if isinstance(value, type):
            names = [c.__name__ for c in value.__mro__]
            if "Fmi2Slave" in names[1:] and len(names) > depth:
                best, depth = value, len(names)
    if best is None:
        msg = f"{module.__name__} defines no pythonfmu slave class (a subclass of Fmi2Slave)"
        raise RefusalError(msg)
    if best.__name__ != model:
        msg = (f"{module.__name__}'s slave is {best.__name__}, not this FMU's {model}: the resources are "
               "another FMU's")
        raise RefusalError(msg)
    return best


def _numpy_problem() -> str:
    try:
        found = importlib.util.find_spec("numpy") is not None
    except (ImportError, ValueError):
        found = False
    if found:
        return ""
    python = sys.executable or "python"
    return (f"numpy is missing in the running interpreter ({python}, Python {sys.version.split()[0]}): "
            f"{python} -m pip install numpy")


def _checked_resources(resources: str, module_name: str) -> None:
    """Refuse a folder that is not this FMU's resources, and an interpreter without numpy."""
    marker = Path(resources) / "slavemodule.txt"
    try:
        named = marker.read_text(encoding="utf-8").split("\n")[0].strip()
    except (OSError, UnicodeDecodeError) as err:
        msg = f"cannot read {marker}: {getattr(err, 'strerror', None) or err}"
        raise RefusalError(msg) from None
    if named != module_name:
        msg = (f"{marker} names the slave module {named!r}, this FMU's is {module_name!r}: the resources are "
               "another FMU's")
        raise RefusalError(msg)
    if not (Path(resources) / f"{module_name}.py").is_file():
        msg = f"the slave module {module_name}.py is missing from {resources}"
        raise RefusalError(msg)
    problem = _numpy_problem()
    if problem:
        raise RefusalError(problem)


def _forget_orphans(module_name: str) -> None:
    """Forget this FMU's modules where the folder they were imported from is gone.

    A host may extract an FMU, run it, remove the folder and extract it again elsewhere (a run per
    folder): modules kept from the first folder would then look for their files (a native kernel, a
    module imported lazily) where nothing is.  Instances made before keep the modules they have.
    """
    loaded = sys.modules.get(module_name)
    origin = getattr(loaded, "__file__", None)
    if loaded is None or (origin and Path(origin).is_file()):
        return
    prefixes = (module_name + "_", module_name + ".")
    for name in [n for n in sys.modules if n == module_name or n.startswith(prefixes)]:
        del sys.modules[name]


def _new_slave(resources: str, name: str, visible: bool, module_name: str, model: str) -> Any:
    _checked_resources(resources, module_name)
    _forget_orphans(module_name)
    if resources not in sys.path:
        sys.path.insert(0, resources)
    _lean_pythonfmu(resources)
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - every failure is one line
        msg = f"cannot import the slave module {module_name!r}: {describe(exc)}"
        raise RefusalError(msg) from None
    cls = _slave_class(module, model)
    try:
        slave = cls(instance_name=name, resources=resources, visible=bool(visible))
        _keep_pristine(slave)
    except Exception as exc:  # noqa: BLE001
        msg = f"the slave {model} could not be created: {describe(exc)}"
        raise RefusalError(msg) from None
    return slave


def _keep_pristine(slave: Any) -> None:
    """Let a slave that can (``keep_pristine``, ``restart``) be reset without being made again."""
    keep = getattr(slave, "keep_pristine", None)
    if keep is not None:
        keep()


def start(resources: str, name: str, visible: bool, module_name: str, model: str) -> tuple[Any, Log]:
    """(slave or None, log): a new slave of the FMU whose resources folder is ``resources``."""
    log: Log = []
    try:
        with _lock:
            slave = _new_slave(resources, name, visible, module_name, model)
    except RefusalError as exc:
        log.append((ERROR, "logStatusError", str(exc)))
        return None, log
    except BaseException as exc:  # noqa: BLE001 - KeyboardInterrupt and the like: the host's to see
        log.append((ERROR, "logStatusError", f"fmi2Instantiate interrupted: {describe(exc)}"))
        _interrupt_again(exc)
        return None, log
    _drain(slave, log)
    return slave, log


def reset(slave: Any) -> tuple[Any, Log]:
    """(the slave as it was made, log), as fmi2Reset asks; (None, log) if that fails.

    A slave that kept itself as it was made (``keep_pristine``) goes back to that (``restart``);
    another is made again, of the same class and arguments.
    """
    log: Log = []
    try:
        if "_pristine" in getattr(slave, "__dict__", {}) and hasattr(slave, "restart"):
            slave.restart()
            fresh = slave
        else:
            fresh = type(slave)(instance_name=slave.instance_name, resources=slave.resources,
                                visible=slave.visible)
            _keep_pristine(fresh)
    except Exception as exc:  # noqa: BLE001
        log.append((FATAL, "logStatusFatal",
                    f"fmi2Reset: the slave could not be created again: {describe(exc)}"))
        return None, log
    _drain(fresh, log)
    return fresh, log


def _interrupt_again(exc: BaseException) -> None:
    """A KeyboardInterrupt met inside the FMU is raised again in the host's main thread."""
    if isinstance(exc, KeyboardInterrupt):
        import _thread

        _thread.interrupt_main()


def call(slave: Any, method: str, args: tuple) -> tuple[Any, Log]:
    """(what ``slave.<method>(*args)`` returned, log); an exception is a fatal message of the log."""
    log: Log = []
    try:
        result = getattr(slave, method)(*args)
    except BaseException as exc:  # noqa: BLE001 - nothing may cross into the host
        _drain(slave, log)
        log.append((FATAL, "logStatusFatal", f"{method}: internal error: {describe(exc)}"))
        _interrupt_again(exc)
        return None, log
    _drain(slave, log)
    return result, log


def state_time(slave: Any, state: Any) -> tuple[float | None, Log]:
    """(the time the outputs of ``state`` hold, or None where the slave cannot say, log)."""
    log: Log = []
    try:
        method = getattr(slave, "state_time", None)
        time = None if method is None else method(state)
        time = None if time is None else float(time)
    except Exception:  # noqa: BLE001 - a state the slave cannot read: its set_state refuses it
        time = None
    _drain(slave, log)
    return time, log
