"""Moore's measured bicycles, by name, from the BicycleParameters package.

Moore (2012) measured the geometry, masses and inertias of real bicycles
(the pendulum and scale measurements of his dissertation); the
``bicycleparameters`` package on PyPI installs them in Meijaard's benchmark
form, one file per bicycle
(``bicycleparameters/app-data/bicycles/<Name>/Parameters/<Name>Benchmark.txt``,
nominal values with their measurement uncertainties).  :func:`measured`
reads such a file through the package's own reader and returns a validated
:class:`~bicycle.parameters.BenchmarkParameters` with the nominal values.

``bicycleparameters`` is an optional dependency
(``pip install bicycle-fmu[measured]``); the same sets ship without it as SSP
parameter value files in ``cosim/parameters/`` (written by
``derivation/measured_ssv.py``), for FMU users who have no Python.

The package can add a rider to a bicycle only from rider measurement files
it does not install (``Bicycle.add_rider`` reads ``<pathToData>/riders/``);
the one bicycle-with-rider set it installs in benchmark form is Jason on the
Browser (``bicycleparameters.parameter_dicts.meijaard2007_browser_jason``),
available here as ``BrowserJason``.

References
----------
J. K. Moore, "Human Control of a Bicycle", PhD dissertation, University of
California, Davis, 2012.  BicycleParameters: https://github.com/moorepants/BicycleParameters
"""

from __future__ import annotations

import warnings
from importlib import resources
from typing import Any

from .parameters import BenchmarkParameters

__all__ = ["MEASURED", "measured", "measured_values"]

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


def measured_values(name: str) -> dict[str, float]:
    """The 26 benchmark values of a measured set, as the package gives them (nominal).

    Parameters
    ----------
    name : str
        One of :data:`MEASURED` (case-insensitive).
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
    return {key: float(values[key]) for key in BenchmarkParameters.names()}


def measured(name: str) -> BenchmarkParameters:
    """A measured bicycle as validated benchmark parameters.

    Sets whose inertias miss the triangle inequality by measurement error
    (Browser, Yellow, Yellowrev) give an ``InertiaWarning`` with the size of
    the violation, as any such set does.

    Parameters
    ----------
    name : str
        One of :data:`MEASURED` (case-insensitive), e.g. ``"Browser"``.

    Raises
    ------
    ValueError
        For an unknown name.
    ImportError
        If ``bicycleparameters`` is not installed.
    """
    return BenchmarkParameters(**measured_values(name))
