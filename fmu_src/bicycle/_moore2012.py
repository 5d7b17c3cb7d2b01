"""Reading Moore's (2012) measured bicycles from the BicycleParameters package (a leaf: no project imports).

What :mod:`bicycle.measured` and ``BenchmarkParameters.from_bicycleparameters``
share: the names of the sets and the reading of their nominal values.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from importlib import resources
from typing import Any

__all__ = ["MEASURED", "measured_values"]

# name -> what it is (Moore 2012; the package's bicycles/ folder and its rider set)
MEASURED: dict[str, str] = {
    "Benchmark": "the benchmark bicycle of Meijaard et al. (2007)",
    "Browser": "Batavus Browser, no rider",
    "Browserins": "Batavus Browser with instrumentation, no rider",
    "Crescendo": "Batavus Crescendo Deluxe, no rider",
    "Fisher": "Gary Fisher mountain bicycle, no rider",
    "Pista": "Bianchi Pista, no rider",
    "Rigid": "the 'Rigid' bicycle, no rider",
    "Silver": "the 'Silver' bicycle, no rider",
    "Yellow": "the 'Yellow' bicycle, no rider",
    "Yellowrev": "the 'Yellow' bicycle with its fork reversed, no rider",
    "BrowserJason": "Batavus Browser with its rider Jason, rigid, lumped into the rear frame",
}
_WITH_RIDER = {"BrowserJason": "meijaard2007_browser_jason"}


def _package() -> Any:
    try:
        import bicycleparameters
    except ImportError as err:
        msg = ("the measured bicycles come from the optional package bicycleparameters: "
               "pip install 'bicycle-fmu[measured]' (or use the .ssv files in cosim/parameters)")
        raise ImportError(msg) from err
    return bicycleparameters


def _lookup(name: str) -> str:
    """The set's canonical name (case-insensitive); ValueError naming the choices."""
    for known in MEASURED:
        if known.lower() == name.lower():
            return known
    msg = f"measured bicycle {name!r}: unknown (known: {', '.join(MEASURED)})"
    raise ValueError(msg)


def measured_values(name: str, names: Iterable[str]) -> dict[str, float]:
    """The benchmark values ``names`` of a measured set, as the package gives them (nominal).

    Parameters
    ----------
    name : str
        One of :data:`MEASURED` (case-insensitive).
    names : iterable of str
        The parameters wanted (Meijaard's 26).
    """
    name = _lookup(name)
    package = _package()
    if name in _WITH_RIDER:
        from bicycleparameters import parameter_dicts

        values = dict(getattr(parameter_dicts, _WITH_RIDER[name]))
    else:
        from bicycleparameters import io

        path = resources.files(package) / "app-data" / "bicycles" / name / "Parameters"
        path /= f"{name}Benchmark.txt"
        with warnings.catch_warnings():  # exact values (zero uncertainty) make uncertainties warn
            warnings.filterwarnings("ignore", module="uncertainties")
            values = io.remove_uncertainties(io.load_parameter_text_file(str(path)))
    return {key: float(values[key]) for key in names}
