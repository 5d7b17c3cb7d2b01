"""The benchmarks' way of making an FMU instance ready to step (fmpy's FMU2Slave, initialized at t = 0)."""

from __future__ import annotations

from fmpy import fmi2
from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import ModelDescription


def initialized(md: ModelDescription, folder: str, starts: dict[str, float] | None = None,
                instance_name: str = "bench", *, quiet: bool = False) -> FMU2Slave:
    """Instantiate the extracted FMU in ``folder``, set the ``starts`` values, leave Initialization Mode.

    ``quiet``: the FMU's log messages are dropped (fmpy's default prints them).
    """
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance_name)
    if quiet:
        callbacks = fmi2.fmi2CallbackFunctions()
        callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(_drop)
        callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
        fmu.instantiate(callbacks=callbacks)
    else:
        fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if starts:
        fmu.setReal([vr[k] for k in starts], list(starts.values()))
    fmu.exitInitializationMode()
    return fmu


def _drop(*_args: object) -> None:
    """A logger that drops every message."""
