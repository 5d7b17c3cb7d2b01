"""The rider's control law for the bicycle FMUs (numpy and the standard library only).

The package knows nothing of FMI and does not import the physics package
``bicycle``: it receives the linearized bicycle as Meijaard's canonical
matrices (M, C1, K0, K2) and g.  Imports inside the package are relative, so
it works under any module name.  See ``docs/rider.md``.
"""

from typing import Any

from .control import Commands, Measurements, Rider, RiderSettings
from .manoeuvres import make_path

__all__ = ["Commands", "GainSchedule", "Measurements", "Rider", "RiderSettings", "make_path"]


def __getattr__(name: str) -> Any:
    """``GainSchedule`` (numpy) is imported when it is asked for: the native law needs no numpy."""
    if name == "GainSchedule":
        from .lqr import GainSchedule

        return GainSchedule
    msg = f"module {__name__!r} has no attribute {name!r}"
    raise AttributeError(msg)
