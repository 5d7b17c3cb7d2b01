"""The front's Python half: create a pythonfmu slave and call it, every failure one line of the log.

The builder compiles this file's text into the FMU's binary (``front_model.c``);
the front (``bridge.c``) runs it once per process in whatever CPython from 3.9
to 3.13 it started or found running, under a private name, and calls
:func:`start`, :func:`call`, :func:`reset`, :func:`free` and :func:`state_time`.  It does
what pythonfmu's own binary did, without its defects: each build's code is
imported once per process, from one place of its own and under names of its
own (:class:`Code`; not the script executed again for every instance, nor
from a folder a copy owns), one lock makes the first instantiations of
concurrent threads wait for each other, every exception becomes one log line
that names what failed and how to fix it (a missing numpy names the
interpreter and the pip command), and pythonfmu's builder is never imported
at run time.

Only the standard library, and what Python 3.9 runs.
"""

from __future__ import annotations

import builtins
import contextlib
import hashlib
import importlib
import importlib.machinery
import importlib.util
import os
import shutil
import sys
import tempfile
import threading
import time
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
    """`` (file, line N)`` of the innermost frame of ``exc``'s traceback outside this module, or ''."""
    import traceback  # only for a failure: it costs 15 ms to import

    here = _where.__code__.co_filename  # this module's frames (a build's import) say nothing
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename != here]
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
        code = code_of(top)
        if code is not None:
            text += f". {exc.name[len(code.prefix):]} is not in the FMU's code ({code.folder})"
        elif top == "numpy":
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


# -- each build's code: one immutable place, imported under names private to the build ----------------------
#
# Every file of an FMU's resources folder is hashed (the build's digest); the files are copied once per user
# into ``<cache>/code/<digest>/`` (made beside it and renamed into place, never changed after), and imported
# from there as ``<slave module>__<digest>`` and the names below it.  So the copies of one build share
# their modules, two builds never share any, nothing is imported from a folder that a copy owns (and
# may remove), and nothing of the FMU becomes the process's ``pythonfmu``, ``bicycle`` or ``rider``.
# Where no place can be made, a copy's code is imported from its own folder under a name of its own
# and forgotten with its last instance.

CODE_FORMAT = "1"  # part of every digest: a change to how code is placed or imported gives new names
_MARK = ".bicycle-fmu-code"  # written last into a complete place: its digest
_UNUSED_DAYS = 30  # a place no process has used for this long goes when another is made
_real_import = builtins.__import__
_digests: dict[str, tuple[tuple, str]] = {}  # resources folder -> (its files' sizes and times, digest)
_KNOWN_FOLDERS = 8  # the digests kept: a run extracts into a new folder each time


def _files(folder: Path) -> list[tuple[str, Path]]:
    """The files of ``folder``, sorted by their names relative to it; bytecode caches left out."""
    found = []
    for top, dirs, names in os.walk(folder):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        here = Path(top)
        found.extend(((here / n).relative_to(folder).as_posix(), here / n) for n in names
                     if (here / n).is_file())
    return sorted(found)


def _hashed(files: list[tuple[str, Path]], copy_to: Path | None = None) -> str:
    """The digest of ``files`` (names and contents), copying each into ``copy_to`` on the way."""
    digest = hashlib.sha256(CODE_FORMAT.encode())
    for name, path in files:
        data = path.read_bytes()
        for part in (name.encode(), data):
            digest.update(len(part).to_bytes(8, "little"))
            digest.update(part)
        if copy_to is not None:
            target = copy_to / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
    return digest.hexdigest()[:32]


def _digest(folder: Path) -> str:
    """The digest of the resources ``folder``, hashed again only where a file's size or time changed."""
    files = _files(folder)
    stats = ((name, path.stat()) for name, path in files)
    signature = tuple((name, st.st_size, st.st_mtime_ns) for name, st in stats)
    known = _digests.pop(str(folder), None)
    digest = known[1] if known is not None and known[0] == signature else _hashed(files)
    _digests[str(folder)] = (signature, digest)
    while len(_digests) > _KNOWN_FOLDERS:
        del _digests[next(iter(_digests))]
    return digest


def _cache_root() -> Path:
    """``$XDG_CACHE_HOME/bicycle-fmu``, or ``~/.cache/bicycle-fmu`` (where native_kernels keeps kernels)."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    return (Path(base) if base and Path(base).is_absolute() else Path.home() / ".cache") / "bicycle-fmu"


def _complete(place: Path, digest: str) -> bool:
    """Whether ``place`` is this user's complete copy of the build ``digest``."""
    mark = place / _MARK
    try:
        if hasattr(os, "getuid") and place.stat().st_uid != os.getuid():
            return False
        return mark.is_file() and mark.read_text(encoding="ascii") == digest
    except (OSError, UnicodeDecodeError):
        return False


def _place(folder: Path, digest: str) -> tuple[Path | None, str]:
    """The build's place (made from ``folder`` where it is missing), or None and why there is none."""
    try:
        place = _cache_root() / "code" / digest
        if _complete(place, digest):
            return place, ""
        place.parent.mkdir(parents=True, exist_ok=True)
        if os.path.lexists(place):  # not a complete place of this user's: out of the way
            place.rename(place.with_name(f".{digest}.bad.{os.getpid()}"))
        made = Path(tempfile.mkdtemp(prefix=f".{digest}.", dir=str(place.parent)))
        try:
            if _hashed(_files(folder), made) != digest:
                return None, f"{folder} changed while it was copied"
            (made / _MARK).write_text(digest, encoding="ascii")
            try:
                made.rename(place)
            except OSError:
                if not _complete(place, digest):  # else another process was first
                    raise
        finally:
            shutil.rmtree(made, ignore_errors=True)
        _prune(place)
    except (OSError, RuntimeError) as err:  # RuntimeError: no home folder
        where = getattr(err, "filename", None)
        return None, f"{getattr(err, 'strerror', None) or err}{f': {where}' if where else ''}"
    return (place, "") if _complete(place, digest) else (None, f"{place} is not complete")


def _prune(made: Path) -> None:
    """Remove this user's places that no process has used for _UNUSED_DAYS (and leftovers of failed ones)."""
    old = time.time() - _UNUSED_DAYS * 86400
    for place in made.parent.iterdir():
        try:
            mark = place if place.name.startswith(".") else place / _MARK  # a leftover: by its own time
            if place != made and place.stat().st_uid == os.getuid() and mark.stat().st_mtime < old:
                shutil.rmtree(place, ignore_errors=True)
        except OSError:
            continue


class _Source(importlib.machinery.SourceFileLoader):
    """A module of a build, run with the build's builtins (its own ``__import__``)."""

    def __init__(self, fullname: str, path: str, code: Code) -> None:
        super().__init__(fullname, path)
        self.code = code

    def exec_module(self, module: ModuleType) -> None:
        module.__builtins__ = self.code.builtins
        super().exec_module(module)


class _LeanPackage(_Source):
    """pythonfmu's package without running its ``__init__`` until a name it defines is asked for (PEP 562).

    That ``__init__`` imports pythonfmu's builder (argparse, zipfile, inspect, ...), which a slave never
    needs; the slave imports pythonfmu's modules (``pythonfmu.fmi2slave``, ...) only.
    """

    def exec_module(self, module: ModuleType) -> None:
        module.__builtins__ = self.code.builtins

        def __getattr__(name: str) -> Any:  # noqa: N807 - PEP 562
            del module.__getattr__
            _Source.exec_module(self, module)
            try:
                return module.__dict__[name]
            except KeyError:
                msg = f"module {module.__name__!r} has no attribute {name!r}"
                raise AttributeError(msg) from None

        module.__getattr__ = __getattr__


class Code:
    """One build's code in this process: imported from ``folder`` under the private name ``root``.

    A finder (``sys.meta_path``) of ``root`` and the names below it.  Each of those modules runs with
    builtins whose ``__import__`` gives, for a top-level name the build carries (``pythonfmu``,
    ``bicycle``, ``bicycle_fmu_fmi``, the script, ...), the build's own module: the code imports as it
    always has, and never the process's modules of those names, nor another build's.
    """

    def __init__(self, root: str, folder: Path, shared: bool) -> None:
        self.root, self.folder, self.shared = root, folder, shared
        self.prefix = root + "."
        self.tops = frozenset(p.name.removesuffix(".py") for p in folder.iterdir()
                              if p.suffix == ".py" or (p / "__init__.py").is_file())
        self.builtins = dict(vars(builtins), __import__=self._import)
        self.alive = 0  # slaves made of this code and not yet freed
        package = ModuleType(root, f"The Python code of one FMU build, imported from {folder}")
        package.__path__ = [str(folder)]
        package.__spec__ = importlib.machinery.ModuleSpec(root, None, is_package=True)
        package.__spec__.submodule_search_locations = package.__path__
        package.__fmu_code__ = self  # the other fronts of this process find the build by it
        sys.modules[root] = package
        sys.meta_path.insert(0, self)

    def _import(self, name: str, globals: Any = None, locals: Any = None, fromlist: Any = (),  # noqa: A002
                level: int = 0) -> ModuleType:
        top = name.partition(".")[0]
        if level or top not in self.tops:
            return _real_import(name, globals, locals, fromlist, level)
        module = _real_import(self.prefix + name, globals, locals, fromlist, 0)
        return module if fromlist else sys.modules[self.prefix + top]

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:  # noqa: ARG002
        """The spec of a module of this build (None for any other name)."""
        if not fullname.startswith(self.prefix):
            return None
        base = self.folder.joinpath(*fullname[len(self.prefix):].split("."))
        if (base / "__init__.py").is_file():
            file, locations = base / "__init__.py", [str(base)]
        elif base.with_name(base.name + ".py").is_file():
            file, locations = base.with_name(base.name + ".py"), None
        else:
            return None
        kind = _LeanPackage if fullname == self.prefix + "pythonfmu" else _Source
        loader = kind(fullname, str(file), self)
        return importlib.util.spec_from_file_location(fullname, str(file), loader=loader,
                                                      submodule_search_locations=locations)

    def keep(self) -> None:
        """Count one more slave of this code."""
        self.alive += 1

    def release(self) -> None:
        """Count one slave less (freed, or replaced at a reset); a copy's own code goes with its last."""
        self.alive -= 1
        if self.alive == 0 and not self.shared:
            self.forget()

    def forget(self) -> None:
        """Drop every module of this code from the process."""
        for name in [n for n in sys.modules if n == self.root or n.startswith(self.prefix)]:
            del sys.modules[name]
        if self in sys.meta_path:
            sys.meta_path.remove(self)


def code_of(module: Any) -> Code | None:
    """The build whose code ``module`` (a module, or a module's name) is, or None."""
    name = module if isinstance(module, str) else getattr(module, "__name__", "")
    return getattr(sys.modules.get(name.partition(".")[0]), "__fmu_code__", None)


def _code(resources: str, module_name: str, log: Log) -> Code:
    """The code of the FMU whose resources folder is ``resources``: its build's, made once per process."""
    folder = Path(resources)
    digest = _digest(folder)
    place, why = _place(folder, digest)
    root = f"{module_name}__{digest[:12]}"
    if place is None:  # this copy's own code, under a name of its own
        root += "_" + hashlib.sha256(str(folder).encode()).hexdigest()[:8]
    known = code_of(root)
    if known is not None:
        return known
    if place is None:
        log.append((WARNING, "logStatusWarning", f"the FMU's Python code is imported from {folder} itself, "
                    f"not from the per-user cache ({why}): another copy of it imports its own"))
    else:
        with contextlib.suppress(OSError):
            os.utime(place / _MARK)  # in use: not pruned
    return Code(root, place or folder, shared=place is not None)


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


def _new_slave(resources: str, name: str, visible: bool, module_name: str, model: str, log: Log) -> Any:
    _checked_resources(resources, module_name)
    code = _code(resources, module_name, log)
    try:
        module = importlib.import_module(f"{code.prefix}{module_name}")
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
    code.keep()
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
            slave = _new_slave(resources, name, visible, module_name, model, log)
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
            _keep_pristine(fresh)  # in the old one's place: its code's count stays
    except Exception as exc:  # noqa: BLE001
        log.append((FATAL, "logStatusFatal",
                    f"fmi2Reset: the slave could not be created again: {describe(exc)}"))
        return None, log
    _drain(fresh, log)
    return fresh, log


def free(slave: Any) -> tuple[None, Log]:
    """fmi2FreeInstance: ``slave`` is no longer one of its code's (the front then drops its reference)."""
    with _lock:
        code = code_of(type(slave).__module__)
        if code is not None:
            code.release()
    return None, []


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
