"""The lane change through Bicycle.fmu and Rider.fmu on fmpy's FMU2Slave alone (no cosim, no pythonfmu).

    python tests/support/lane_change_by_hand.py DIST

runs 10 s at 10 ms (Gauss-Seidel: the bicycle steps with the rider's torques,
then the rider with the bicycle's new outputs) and prints one CSV row per
communication point: time, then the bicycle's and the rider's outputs
(repr, so that another run can be compared bit for bit).  Runs on any
CPython 3.9 to 3.13 with fmpy: tests/test_pythons.py runs it on each.
"""

import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

SENSED = ["x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed"]
DRIVEN = ["steerTorque", "driveTorque"]


def load(path, name):
    md = read_model_description(path)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    refs = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return slave, refs, outputs


def main(dist):
    bicycle, b, b_out = load(f"{dist}/Bicycle.fmu", "bicycle")
    rider, r, r_out = load(f"{dist}/Rider.fmu", "rider")
    for s in (bicycle, rider):
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
    rider.setInteger([r["maneuver"]], [1])
    rider.setReal([r[n] for n in SENSED], bicycle.getReal([b[n] for n in SENSED]))
    for s in (bicycle, rider):
        s.exitInitializationMode()

    def row(t):
        values = bicycle.getReal([b[n] for n in b_out]) + rider.getReal([r[n] for n in r_out])
        print(",".join(repr(float(v)) for v in [t, *values]))

    row(0.0)
    for k in range(1000):
        t = k * 0.01
        bicycle.setReal([b[n] for n in DRIVEN], rider.getReal([r[n] for n in DRIVEN]))
        bicycle.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
        rider.setReal([r[n] for n in SENSED], bicycle.getReal([b[n] for n in SENSED]))
        rider.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
        row((k + 1) * 0.01)
    for s in (bicycle, rider):
        s.terminate()
        s.freeInstance()


if __name__ == "__main__":
    main(sys.argv[1])
