"""Co-simulation master for the bicycle and rider FMUs, on fmpy's FMU2Slave.

Layers (each imports only those below it): ``fmu`` (one slave), ``ssp``
(system packages), ``scenario`` (TOML runs), ``master`` (stepping),
``results`` and ``plots`` (files), ``run`` (one scenario end to end), ``cli``.
"""

from .run import run_scenario

__all__ = ["run_scenario"]
