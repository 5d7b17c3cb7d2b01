"""A system as the master reads it from an SSP package: components, connectors, connections, experiment."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from bicycle_fmi.system.ssp import Connection, Value
from fmpy.model_description import ModelDescription

__all__ = ["Component", "Connection", "Connector", "System"]


@dataclass(frozen=True)
class Connector:
    """A connector of a component as ``SystemStructure.ssd`` declares it.

    ``type`` is ``Real``, ``Integer``, ``Boolean``, ``String``, ``Enumeration``
    or ``Binary`` (None: not given); ``unit`` is None where not given.
    """

    name: str
    kind: str
    type: str | None
    unit: str | None = None


@dataclass
class Component:
    """An FMU component of the system.

    ``source`` is the URI the SSD gives, ``fmu`` the extracted file,
    ``parameters`` the values of its parameter bindings (in binding order,
    a later binding overriding an earlier one), ``model`` its model
    description.
    """

    name: str
    source: str
    fmu: Path
    parameters: dict[str, Value] = field(default_factory=dict)
    connectors: dict[str, Connector] = field(default_factory=dict)
    model: ModelDescription | None = field(default=None, repr=False)


@dataclass
class System:
    """An SSP system read by :func:`read_ssp`.

    ``stop_time`` is None where the ``DefaultExperiment`` gives none;
    ``step_size`` comes from the OSP ``FixedStepAlgorithm`` annotation (None
    without one); ``unzip_dir`` is the folder the package was extracted to.
    """

    name: str
    components: dict[str, Component]
    connections: list[Connection]
    start_time: float
    stop_time: float | None
    step_size: float | None
    description: str | None
    path: Path
    unzip_dir: Path

    @property
    def fmus(self) -> dict[str, Path]:
        """Component name -> extracted FMU file."""
        return {name: c.fmu for name, c in self.components.items()}

    @property
    def parameters(self) -> dict[str, dict[str, Value]]:
        """Component name -> its parameter values from the bindings."""
        return {name: dict(c.parameters) for name, c in self.components.items()}
