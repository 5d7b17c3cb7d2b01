"""The unit a picture shows a column in: an angle in its display unit (deg), everything else as in the files.

The files keep the FMUs' units (rad, rad/s); a reader of a picture reads angles in degrees, the
display unit the FMUs declare for them (``<Unit name="rad"><DisplayUnit name="deg" factor="57.29..."/>``).
:func:`shown_units` reads it from the model descriptions: a variable's own ``displayUnit`` where it
declares one, else, for an angle (a unit of the ``rad`` family), its unit's display unit; the others
are shown in their unit (``N.m`` written ``N m``).  The run's PNGs and its page take the same table.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Shown", "shown_units"]

_ANGLES = ("rad", "rad/s")  # units shown in their display unit even where a variable names none


@dataclass(frozen=True)
class Shown:
    """A unit as a picture shows it: ``shown = factor * value + offset``, labelled ``unit``."""

    unit: str
    factor: float = 1.0
    offset: float = 0.0

    def __call__(self, values: Any) -> Any:
        """``values`` (a number or an array) in this unit."""
        if self.factor == 1.0 and self.offset == 0.0:
            return values
        return self.factor * np.asarray(values, dtype=float) + self.offset


def _shown(model: Any, variable: Any) -> Shown | None:
    declared = variable.declaredType
    unit = variable.unit or (getattr(declared, "unit", None) if declared is not None else None) or ""
    if not unit:
        return None
    display = variable.displayUnit or (getattr(declared, "displayUnit", None) if declared is not None
                                       else None)
    for definition in getattr(model, "unitDefinitions", None) or ():
        if definition.name != unit:
            continue
        for d in definition.displayUnits:
            if d.name == display or (not display and unit in _ANGLES):
                return Shown(d.name, float(d.factor), float(d.offset))
    return Shown(unit.replace(".", " "))


def shown_units(models: Mapping[str, Any]) -> dict[str, Shown]:
    """``component.variable`` -> how the pictures show it, for every variable with a unit."""
    out = {}
    for component, model in models.items():
        for variable in model.modelVariables:
            shown = _shown(model, variable)
            if shown is not None:
                out[f"{component}.{variable.name}"] = shown
    return out
