"""Co-simulation master for the bicycle and rider FMUs, on fmpy's FMU2Slave.

Layers (each imports only those below it): ``fmu`` (one slave), ``ssp``
(system packages), ``scenario`` (TOML runs), ``master`` (stepping),
``results`` and ``plots`` (files), ``run`` (one scenario end to end), ``cli``.
``import cosim`` imports none of them: :func:`run_scenario` is imported when
it is first asked for (a process that draws the pictures, or a sweep's
worker, imports only what it uses).
"""

from __future__ import annotations

from typing import Any

__all__ = ["run_scenario"]


def __getattr__(name: str) -> Any:
    if name == "run_scenario":
        from .run import run_scenario

        return run_scenario
    msg = f"module 'cosim' has no attribute {name!r}"
    raise AttributeError(msg)
