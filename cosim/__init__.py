"""Co-simulation master for the bicycle and rider FMUs, on fmpy's FMU2Slave.

Layers (each imports only those below it): ``fmu`` (one slave), ``ssp``
(system packages), ``scenario`` (TOML runs), ``master`` (stepping),
``results`` and ``plots`` (files), ``run`` (one scenario end to end), ``cli``.
``import cosim`` imports none of them: :func:`run_scenario` is imported when
it is first asked for (a process that draws the pictures, or a sweep's
worker, imports only what it uses).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

__all__ = ["run_scenario"]


def _without_current_folder() -> None:
    """Take the current folder off ``sys.path`` where ``python -m`` put it first, as ``python -P`` does.

    A folder there named ``bicycle``, ``rider`` or ``fmpy`` (an FMU extracted into ``./bicycle``) would
    otherwise be imported instead of the installed package ("cannot import name 'BenchmarkParameters'
    from 'bicycle' (unknown location)").  Kept where this package itself is imported from there (a
    checkout's top folder).
    """
    if not sys.path or not sys.path[0]:
        return
    try:
        first, here = Path(sys.path[0]).resolve(), Path.cwd().resolve()
    except OSError:
        return
    if first == here and Path(__file__).resolve().parent.parent != here:
        del sys.path[0]


def __getattr__(name: str) -> Any:
    if name == "run_scenario":
        from .run import run_scenario

        return run_scenario
    msg = f"module 'cosim' has no attribute {name!r}"
    raise AttributeError(msg)
