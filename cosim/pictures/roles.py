"""Which recorded columns play which part in a run, by what drives the bicycle, not by component names.

The controller of a system need not be called ``rider`` (``examples/own_controller/``): its torques
are the outputs connected to the bicycle's ``steerTorque`` and ``driveTorque`` inputs.  Where no
connection drives one, a recorded column of that name stands for it (a disturbance on the bicycle's
input, or a controller's output of that name).  The rider's other outputs (its roll reference, lateral
error and reference path) are found by their variable names on any component.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ["DRIVEN", "NAMED", "roles"]

# role -> the bicycle's input whose driver plays it
DRIVEN = {"steer_torque": "steerTorque", "drive_torque": "driveTorque"}
# role -> the output name that plays it, on whichever component has it
NAMED = {"roll_reference": "rollReference", "lateral_error": "lateralError", "path_x": "pathX",
         "path_y": "pathY"}


def roles(columns: Sequence[str], connections: Iterable[Any] = ()) -> dict[str, str]:
    """``role -> column`` for the roles of :data:`DRIVEN` and :data:`NAMED` found among ``columns``.

    Parameters
    ----------
    columns : sequence of str
        The recorded ``component.variable`` columns.
    connections : iterable of cosim.engine.plan.Connection
        The run's connections (``source``, ``output``, ``target``, ``input``).
    """
    recorded = set(columns)
    by_name: dict[str, str] = {}
    for column in columns:
        by_name.setdefault(column.partition(".")[2], column)
    out: dict[str, str] = {}
    connections = list(connections)
    for role, name in DRIVEN.items():
        driving = [f"{c.source}.{c.output}" for c in connections if c.input == name]
        found = [column for column in driving if column in recorded]
        if found:
            out[role] = found[0]
        elif name in by_name:
            out[role] = by_name[name]
    for role, name in NAMED.items():
        if name in by_name:
            out[role] = by_name[name]
    return out
