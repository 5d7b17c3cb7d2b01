"""The parameters a run is given: the bundled sets (``cosim/parameters``), ``--set``, ``--parameters``.

:func:`known_sets` is the one table of the parameter sets a run's bicycle is named by (in its
pictures' titles, its summary and its page): the benchmark bicycle of Meijaard et al. (2007),
Table 1, then each bundled set, labelled by its own description.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cosim.errors import CosimError

__all__ = ["BUNDLED_PARAMETERS", "bicycle_parameter_names", "bundled_parameter_sets", "known_sets",
           "parse_parameters", "parse_set", "set_text"]

# the readers (the validating one: lxml and the XSD) and the physics package are imported where the sets are
# read (start-up time: the command line imports this module for the bundled sets' names, and the painter's
# process through the caption)

BUNDLED_PARAMETERS = Path(__file__).parents[1] / "parameters"  # cosim/parameters: the measured bicycles, .ssv


def _value(text: str) -> Any:
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    if not math.isfinite(value):
        msg = f"--set value {text!r} is not finite"
        raise CosimError(msg)
    return value


def parse_set(items: Sequence[str] | None) -> dict[str, dict[str, Any]]:
    """``["rider.maneuver=1", ...]`` -> ``{"rider": {"maneuver": 1}}``."""
    out: dict[str, dict[str, Any]] = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        component, dot, variable = name.strip().partition(".")
        if not sep or not dot or not component or not variable or not value.strip():
            msg = f"--set {item!r}: expected COMPONENT.PARAMETER=VALUE, e.g. bicycle.speed_start=3"
            raise CosimError(msg)
        out.setdefault(component, {})[variable] = _value(value)
    return out


def bundled_parameter_sets() -> list[str]:
    """Names of the bundled parameter files (``cosim/parameters/<name>.ssv``)."""
    return sorted(p.stem for p in BUNDLED_PARAMETERS.glob("*.ssv"))


def parse_parameters(items: Sequence[str] | None) -> list[tuple[str, dict[str, dict[str, Any]]]]:
    """``["browser", "bicycle=my.ssv"]`` -> ``[(label, {component: {name: value}}), ...]``.

    Each item is ``[COMPONENT=]FILE``: an ``.ssv`` file, or the name of a
    bundled one (``browser``).  Without a component the file goes to every
    component that declares all its parameters (a bicycle set: the bicycle and
    the rider's model of it).
    """
    from .ssp import read_ssv

    out = []
    for item in items or ():
        component, sep, source = item.partition("=")
        if not sep:
            component, source = "*", item
        component, source = component.strip(), source.strip()
        if not component or not source:
            msg = (f"--parameters {item!r}: expected [COMPONENT=]FILE, e.g. browser or "
                   "bicycle=browser.ssv")
            raise CosimError(msg)
        path = Path(source)
        if not path.is_file():
            bundled = BUNDLED_PARAMETERS / f"{path.stem.lower()}.ssv"
            if path.parent != Path() or not bundled.is_file():
                msg = (f"--parameters {item!r}: no file {source!r}, and no bundled set of that name "
                       f"(bundled: {', '.join(bundled_parameter_sets())})")
                raise CosimError(msg)
            path = bundled
        out.append((str(source), {component: read_ssv(path)}))
    return out


def set_text(value: Any) -> str:
    """A value as ``--set`` writes it (what :func:`parse_set` reads back as ``value``)."""
    return ("true" if value else "false") if isinstance(value, bool) else repr(value) if isinstance(
        value, float) else str(value)


def bicycle_parameter_names() -> tuple[str, ...]:
    """The FMU's names of the 26 benchmark parameters (``lambda`` for the physics package's ``lam``)."""
    from bicycle import BenchmarkParameters

    return tuple("lambda" if n == "lam" else n for n in BenchmarkParameters.names())


@functools.cache
def known_sets() -> tuple[tuple[str, dict[str, float]], ...]:
    """The parameter sets a bicycle is named by: ``(label, values)``, one label each.

    The first is the benchmark bicycle of Meijaard et al. (2007), Table 1; a bundled set's label is its
    own description's first clause ("Batavus Browser, no rider (Moore 2012)").  The bundled files are
    read with ElementTree, not validated (:func:`cosim.system.ssp.read_ssv` checks them against the XSD,
    a fifth of a second; they are the package's own, valid: tests/test_measured.py).
    """
    import xml.etree.ElementTree as ET

    from bicycle import BenchmarkParameters

    out = [("the benchmark bicycle of Meijaard et al. (2007)",
            dict(zip(bicycle_parameter_names(), BenchmarkParameters.benchmark().as_tuple())))]
    for path in sorted(BUNDLED_PARAMETERS.glob("*.ssv")):
        root = ET.parse(path).getroot()  # noqa: S314 - the package's own files
        found = re.match(r"[^:]*:\s*(.*?)\.\s+Benchmark parameters", root.get("description", ""))
        label = found.group(1) if found else path.stem
        if "Meijaard" not in label:
            label += " (Moore 2012)"
        values = {}
        for parameter in root.iter("{http://ssp-standard.org/SSP1/SystemStructureParameterValues}Parameter"):
            for value in parameter:
                if value.tag.endswith("}Real") and value.get("value") is not None:
                    values[parameter.get("name", "")] = float(value.get("value", "nan"))
        out.append((label, values))
    return tuple(out)
