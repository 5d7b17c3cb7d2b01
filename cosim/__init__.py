"""Co-simulation master for the bicycle and rider FMUs, on fmpy's FMU2Slave.

The groups, each importing only itself and those below it (docs/architecture.md): ``fmi`` (one FMU
in this process), ``system`` (the SSP package, the built FMUs, the parameter sets), ``engine`` (plan,
clock, master, result), ``results`` (files), ``pictures`` (plots, the painter, the run's page),
``sweep`` (many runs on Dask); above them :mod:`cosim.run` (one scenario end to end) and
:mod:`cosim.cli`.  ``import cosim`` imports none of them: :func:`run_scenario` and :func:`run_sweep`
are imported when first asked for (a process that draws the pictures, or a sweep's worker, imports
only what it uses).
"""

from __future__ import annotations

from typing import Any

__all__ = ["run_scenario", "run_sweep"]

# the two are imported when first asked for (start-up time: see above)


def __getattr__(name: str) -> Any:
    if name == "run_scenario":
        from .run import run_scenario

        return run_scenario
    if name == "run_sweep":
        from .sweep.run import run_sweep

        return run_sweep
    msg = f"module 'cosim' has no attribute {name!r}"
    raise AttributeError(msg)
