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

from ._moore2012 import MEASURED
from ._moore2012 import measured_values as _values
from .parameters import BenchmarkParameters

__all__ = ["MEASURED", "measured", "measured_values"]


def measured_values(name: str) -> dict[str, float]:
    """The 26 benchmark values of a measured set, as the package gives them (nominal).

    Parameters
    ----------
    name : str
        One of :data:`MEASURED` (case-insensitive).
    """
    return _values(name, BenchmarkParameters.names())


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
    return BenchmarkParameters.from_bicycleparameters(name)
