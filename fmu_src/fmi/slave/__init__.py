"""The base class of the project's pythonfmu slaves: FMI only, no physics.

* :class:`FmiSlave` extends pythonfmu's ``Fmi2Slave`` with what its model
  description lacks: units (``UnitDefinitions``) and ranges on the variables,
  ``dependencies`` of the outputs, and ``InitialUnknowns`` (:mod:`.variables`);
* it registers variables from (name, unit, description) tables and keeps
  their values in one dict;
* no Python exception leaves it (pythonfmu 0.7.0's binary would answer
  fmi2Fatal and then release its references twice): every entry point
  reports how it went by logging at the status the call is to return, which
  the project's FMI front (``fmu_src/fmi/front``) turns into the call's
  status; Python warnings raised inside go to the FMI log as warnings
  (:mod:`.calls`);
* it shares the front's mirror and offers the front its native step and,
  for Model Exchange, its native equations (:mod:`.mirror`), and saves and
  restores FMU states (:mod:`.states`);
* :func:`load_package` imports a bundled package under a private name, so
  that several FMUs and the host never share modules (:mod:`.names`).

The builder bundles this package into each FMU under that FMU's own name
(``bicycle_fmu_fmi.slave``, ``rider_fmu_fmi.slave``); it imports only
relatively, and pythonfmu only from its modules (``pythonfmu.fmi2slave``,
...), never the package's ``__init__``, which imports pythonfmu's builder.
"""

from __future__ import annotations

from typing import Any

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.fmi2slave import Fmi2Slave

from .calls import Calls
from .mirror import FRONT_CHANNEL, Mirror, NativeEquations, NativeStep
from .names import (
    BELOW_HALF_PI,
    HALF_PI,
    SMALLEST_POSITIVE,
    benchmark_parameters,
    camel,
    dedupe_sys_path,
    fmi_message,
    load_package,
    parameter_name,
)
from .states import States
from .variables import UNITS, Variables

__all__ = ["BELOW_HALF_PI", "FRONT_CHANNEL", "HALF_PI", "SMALLEST_POSITIVE", "UNITS", "FmiSlave",
           "NativeEquations", "NativeStep", "benchmark_parameters", "camel", "fmi_message", "load_package",
           "parameter_name"]

VERSION = "0.1.0"


def _copied(attributes: dict[str, Any]) -> dict[str, Any]:
    """The attributes, each dict and list one level deep a new one (the values a run sets or appends to)."""
    return {k: v.copy() if isinstance(v, (dict, list)) else v for k, v in attributes.items()
            if k != "_pristine"}


class FmiSlave(Calls, States, Mirror, Variables, Fmi2Slave):
    """pythonfmu slave with units, ranges and a complete model structure.

    Subclasses register variables with :meth:`parameter`, :meth:`input`,
    :meth:`output`, give a ``description`` and :meth:`initial_dependencies`
    (and, for direct feedthrough, :meth:`output_dependencies`).
    """

    author = "bicycle-fmu developers"
    license = "BSD-3-Clause"
    version = VERSION
    copyright = "Copyright (c) 2026 bicycle-fmu developers"
    # the tolerance is the one the FMU uses when the host sets none (a host that passes this one, as
    # fmpy and PyFMI do, changes nothing)
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01, tolerance=1e-8)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        dedupe_sys_path(self.resources)
        self.values: dict[str, Any] = {}
        self.xml_attributes: dict[str, dict[str, str]] = {}
        self.outputs: dict[str, Any] = {}
        self._mirror: Any = None  # the front's mirror header, once attached
        self._native_seen = 0  # the front's count of native steps when this slave last ran
        self._offered: tuple[NativeStep, tuple] | None = None  # the native step offered, its C arrays
        self._equations: tuple[NativeEquations, Any, tuple] | None = None  # equations offered, their C table
        self.states: dict[str, str] = {}  # Model Exchange: each continuous state's derivative
        self._publishing = False
        self._publish_refused = False

    # -- fmi2Reset: back to the slave as it was made ---------------------------------------------------
    def keep_pristine(self) -> None:
        """Note this slave as just made (the bridge calls it once the constructor is done).

        :meth:`restart` goes back to it: what fmi2Reset asks, without making
        the slave again (its variables, their closures and the model's tables
        are the same for every instance of a class; making them anew was
        most of the cost of a reset, a millisecond for each FMU).
        """
        self._reals()  # the tables made from the variables, made once for every restart
        self._bounds()
        self._pristine = _copied(self.__dict__)

    def restart(self) -> None:
        """Every attribute as :meth:`keep_pristine` found it (mutable containers copied, not shared)."""
        pristine = self.__dict__["_pristine"]
        self.__dict__.clear()
        self.__dict__.update(_copied(pristine))
        self._pristine = pristine
