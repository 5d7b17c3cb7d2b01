"""Stand-in for Rider.fmu in the SSP tests: the rider's variable names, a trivial control law.

Not the project's rider controller.  It has the connectors the real one will
have (inputs x, y, yaw, roll, rollRate, steer, steerRate, speed; outputs
steerTorque, driveTorque, rollReference, headingReference, lateralError; the
26 Meijaard parameters) and a sample-and-hold law whose outputs at t + h
depend only on its inputs at t, so that Jacobi coupling is easy to
reproduce by hand:

    steerTorque = kRoll * (roll - rollTarget) + kRollRate * rollRate
    driveTorque = kSpeed * (speedTarget - speed)
    rollReference = rollTarget, headingReference = headingTarget, lateralError = y

plus ``meijaardSum``, the sum of the 26 parameters, to read back what was
bound to them.  Outputs are zero (references: their targets) before the
first step.
"""

from __future__ import annotations

from typing import Any

from pythonfmu import DefaultExperiment

# inside the FMU the tests bundle the slave base class (fmu_src/fmi/slave) under this name
from standin_rider_support import FmiSlave

# References to the globals of every execution of standin_rider.py (see fmu_src/fmi/models/bicycle_fmu.py).
SCRIPT_GLOBALS: list[dict[str, Any]] = []

MEIJAARD = (("w", "m", 1.02), ("c", "m", 0.08), ("lambda", "rad", 0.3141592653589793),
            ("g", "m/s2", 9.81), ("rR", "m", 0.3), ("mR", "kg", 2.0), ("IRxx", "kg.m2", 0.0603),
            ("IRyy", "kg.m2", 0.12), ("xB", "m", 0.3), ("zB", "m", -0.9), ("mB", "kg", 85.0),
            ("IBxx", "kg.m2", 9.2), ("IByy", "kg.m2", 11.0), ("IBzz", "kg.m2", 2.8),
            ("IBxz", "kg.m2", 2.4), ("xH", "m", 0.9), ("zH", "m", -0.7), ("mH", "kg", 4.0),
            ("IHxx", "kg.m2", 0.05892), ("IHyy", "kg.m2", 0.06), ("IHzz", "kg.m2", 0.00708),
            ("IHxz", "kg.m2", -0.00756), ("rF", "m", 0.35), ("mF", "kg", 3.0),
            ("IFxx", "kg.m2", 0.1405), ("IFyy", "kg.m2", 0.28))
GAINS = (("kRoll", "N.m/rad", 20.0), ("kRollRate", "N.m.s/rad", 2.0), ("kSpeed", "N.m.s/m", 5.0),
         ("speedTarget", "m/s", 5.0), ("rollTarget", "rad", 0.0), ("headingTarget", "rad", 0.0))
INPUTS = (("x", "m"), ("y", "m"), ("yaw", "rad"), ("roll", "rad"), ("rollRate", "rad/s"),
          ("steer", "rad"), ("steerRate", "rad/s"), ("speed", "m/s"))
OUTPUTS = (("steerTorque", "N.m"), ("driveTorque", "N.m"), ("rollReference", "rad"),
           ("headingReference", "rad"), ("lateralError", "m"), ("meijaardSum", "1"))


class Rider(FmiSlave):
    """Stand-in rider: PD lean and P speed control (test fixture)."""

    author = "bicycle-fmu developers"
    description = "Stand-in rider for the SSP tests (not the project's controller)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        for name, unit, start in MEIJAARD:
            self.parameter(name, unit, f"Meijaard parameter {name}", start)
        for name, unit, start in GAINS:
            self.parameter(name, unit, f"Control parameter {name}", start)
        for name, unit in INPUTS:
            self.input(name, unit, f"Measured {name}")
        for name, unit in OUTPUTS:
            self.output(name, unit, f"Output {name}")

    def initial_dependencies(self) -> dict[str, set[str]]:
        return {"steerTorque": set(), "driveTorque": set(), "rollReference": {"rollTarget"},
                "headingReference": {"headingTarget"}, "lateralError": set(),
                "meijaardSum": {name for name, _, _ in MEIJAARD}}

    def exit_initialization_mode(self) -> None:
        v = self.values
        self.outputs = {"steerTorque": 0.0, "driveTorque": 0.0, "rollReference": v["rollTarget"],
                        "headingReference": v["headingTarget"], "lateralError": 0.0,
                        "meijaardSum": sum(v[name] for name, _, _ in MEIJAARD)}

    def step(self, current_time: float, step_size: float) -> bool:  # noqa: ARG002 - a held law
        v = self.values
        self.outputs.update(
            steerTorque=v["kRoll"] * (v["roll"] - v["rollTarget"]) + v["kRollRate"] * v["rollRate"],
            driveTorque=v["kSpeed"] * (v["speedTarget"] - v["speed"]),
            lateralError=v["y"])
        return True
