"""What each recorded column is: its FMI type, unit, display unit and description.

Read from the components' model descriptions (the FMUs declare every unit and
display unit), so that every results file can carry them: the JSON summary's
``columns``, the Parquet file's field metadata, the MAT file's descriptions
(``description [unit|displayUnit]``, as Dymola writes them).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["ColumnInfo", "column_info", "unit_of", "units_of"]


@dataclass(frozen=True)
class ColumnInfo:
    """One recorded column.

    Attributes
    ----------
    name : str
        ``time`` or ``component.variable``.
    type : str
        The FMI type: ``Real``, ``Integer`` or ``Boolean`` (Booleans are written 0 or 1).
    unit : str
        The unit the values are in (``""``: none declared).
    display_unit : str
        The unit a tool shows them in by default (the unit itself where none other is declared).
    display_factor, display_offset : float
        ``display = factor * value + offset``.
    description : str
        The variable's description.
    """

    name: str
    type: str = "Real"
    unit: str = ""
    display_unit: str = ""
    display_factor: float = 1.0
    display_offset: float = 0.0
    description: str = ""

    def as_dict(self) -> dict[str, Any]:
        """The JSON form (``displayUnit`` etc. named as in FMI)."""
        data = asdict(self)
        return {"name": data["name"], "type": data["type"], "unit": data["unit"],
                "displayUnit": data["display_unit"], "displayFactor": data["display_factor"],
                "displayOffset": data["display_offset"], "description": data["description"]}


TIME = ColumnInfo("time", "Real", "s", "s", description="Simulation time")


def _display(model: Any, unit: str, display: str | None) -> tuple[str, float, float]:
    """The display unit of a variable (its own, else its unit), with its factor and offset."""
    if not display or display == unit:
        return unit, 1.0, 0.0
    for definition in getattr(model, "unitDefinitions", None) or ():
        if definition.name == unit:
            for d in definition.displayUnits:
                if d.name == display:
                    return display, float(d.factor), float(d.offset)
    return unit, 1.0, 0.0  # a display unit the model does not define: shown in the unit itself


def unit_of(variable: Any) -> str:
    """A model variable's unit: its own, else its declared type's (``""``: none)."""
    declared = variable.declaredType
    return variable.unit or (getattr(declared, "unit", None) if declared is not None else None) or ""


def units_of(models: dict[str, Any]) -> dict[str, str]:
    """``component.variable`` -> unit of every variable of the components (where one is declared)."""
    return {f"{component}.{v.name}": unit for component, model in models.items() for v in model.modelVariables
            if (unit := unit_of(v))}


def _variable_info(name: str, model: Any, variable: Any) -> ColumnInfo:
    declared = variable.declaredType
    unit = unit_of(variable)
    display = variable.displayUnit or (getattr(declared, "displayUnit", None) if declared is not None
                                       else None)
    if not display and unit:  # FMI 2.0: the unit's first display unit is not a default; the unit is
        display = unit
    shown, factor, offset = _display(model, unit, display)
    return ColumnInfo(name, variable.type, unit, shown, factor, offset, variable.description or "")


def column_info(models: dict[str, Any], columns: Iterable[str]) -> list[ColumnInfo]:
    """The :class:`ColumnInfo` of ``time`` and of each ``component.variable`` column, in order.

    Parameters
    ----------
    models : dict
        Component -> its model description (fmpy's ``ModelDescription``).
    columns : iterable of str
        The recorded columns, ``component.variable``.
    """
    columns = tuple(columns)
    key = (tuple((name, id(model)) for name, model in models.items()), columns)
    kept = _KNOWN.get(key)
    if kept is not None and all(a is b for a, b in zip(kept[0], models.values())):
        return list(kept[1])  # a sweep's cases: the same models and columns each time
    out = [TIME]
    found: dict[str, dict[str, Any]] = {}
    for column in columns:
        component, _, variable = column.partition(".")
        model = models.get(component)
        if model is None:
            out.append(ColumnInfo(column))
            continue
        table = found.setdefault(component, {v.name: v for v in model.modelVariables})
        var = table.get(variable)
        out.append(ColumnInfo(column) if var is None else _variable_info(column, model, var))
    while len(_KNOWN) >= _KEPT:
        del _KNOWN[next(iter(_KNOWN))]
    _KNOWN[key] = (list(models.values()), tuple(out))  # the models kept alive: their ids stay theirs
    return out


# the last sets of models and columns: a sweep's cases ask again and again; a process that runs scenario
# after scenario keeps no more than these
_KEPT = 2
_KNOWN: dict[tuple[Any, ...], tuple[list[Any], tuple[ColumnInfo, ...]]] = {}
