"""The benchmarks' way of making an FMU instance ready to step (fmpy's FMU2Slave, initialized at t = 0)."""

from __future__ import annotations

from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import ModelDescription


def initialized(md: ModelDescription, folder: str, starts: dict[str, float] | None = None,
                instance_name: str = "bench") -> FMU2Slave:
    """Instantiate the extracted FMU in ``folder``, set the ``starts`` values, leave Initialization Mode."""
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=instance_name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if starts:
        fmu.setReal([vr[k] for k in starts], list(starts.values()))
    fmu.exitInitializationMode()
    return fmu
