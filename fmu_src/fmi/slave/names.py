"""Names and packages: how the physics' names become FMI names, and bundled packages under private names."""

from __future__ import annotations

import importlib.util
import math
import re
import sys
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["BELOW_HALF_PI", "HALF_PI", "SMALLEST_POSITIVE", "benchmark_parameters", "camel",
           "dedupe_sys_path", "fmi_message", "load_package", "parameter_name"]

# FMI's min and max are inclusive: the text of pi/2 itself (for a range that contains it), of the largest
# double below it (for one that does not), and of the smallest positive normal double (for a quantity
# that must be positive)
HALF_PI = repr(math.pi / 2)
BELOW_HALF_PI = repr(math.nextafter(math.pi / 2, 0.0))
SMALLEST_POSITIVE = repr(sys.float_info.min)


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
    """A physics error message with every variable it names given its FMI name.

    ``names`` are the snake_case settings that have camelCase FMI names (each
    word of the message that is one is renamed); the Meijaard parameters are
    mapped by :func:`parameter_name` where the message names one first.
    """
    head, sep, rest = message.partition(" =")
    if sep and head in _FMI_PARAMETER:
        message = _FMI_PARAMETER[head] + sep + rest
    known = set(names)
    if not known:
        return message
    return re.sub(r"\b[a-z][a-z0-9_]*\b", lambda m: camel(m[0]) if m[0] in known else m[0], message)


def load_package(resources: str | None, package: str, alias: str, fallback: Path,
                 submodules: Iterable[str] = ()) -> ModuleType:
    """Import the bundled ``package`` (and ``submodules``) under a private name.

    Inside an FMU the front imports this module below the private name of
    the FMU's build (``fmu_src/fmi/front/bridge.py``): the package is the
    build's own copy, below that name too.  Elsewhere (pythonfmu's builder
    makes a slave to write the model description) it is imported as
    ``alias`` from the resources folder, else from ``fallback`` (the staging
    folder); the package must use relative imports only.
    """
    root = __name__.partition(".")[0]
    if getattr(sys.modules.get(root), "__fmu_code__", None) is not None:
        module = importlib.import_module(f"{root}.{package}")
        for sub in submodules:
            importlib.import_module(f"{root}.{package}.{sub}")
        return module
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


def dedupe_sys_path(resources: str | None) -> None:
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

