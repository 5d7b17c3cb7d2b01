"""A controller of your own as an FMU: pythonfmu's Fmi2Slave, "steer into the fall".

Build it with pythonfmu (``pythonfmu build -f steer_into_the_fall.py``; the
script next to this one, ``make_system.py``, does that and puts it into a
system package with Bicycle.fmu).  The law: steer torque
``T = kRoll*roll + kRollRate*rollRate - kSteer*steer - kSteerRate*steerRate``
(roll and steer positive to the left: leaning left, the front wheel is
turned left, under the fall).  No speed control: the bicycle coasts.
"""

from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class SteerIntoTheFall(Fmi2Slave):
    """Steer torque from roll and steer, the gains as parameters."""

    author = "you"
    description = "Steer-into-the-fall balance law for Bicycle.fmu (steerTorque from roll and steer)"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.roll = self.rollRate = self.steer = self.steerRate = 0.0
        self.kRoll, self.kRollRate, self.kSteer, self.kSteerRate = 60.0, 20.0, 10.0, 1.0
        self.steerTorque = 0.0
        for name in ("roll", "rollRate", "steer", "steerRate"):
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        description=f"The bicycle's {name}"))
        for name in ("kRoll", "kRollRate", "kSteer", "kSteerRate"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable, description=f"Gain {name}"))
        self.register_variable(Real("steerTorque", causality=Fmi2Causality.output,
                                    description="Steer torque on the bicycle, positive turning left [N m]"))

    def do_step(self, current_time: float, step_size: float) -> bool:  # noqa: ARG002
        """The torque for the inputs the master set before this step (its output after it)."""
        self.steerTorque = (self.kRoll * self.roll + self.kRollRate * self.rollRate
                            - self.kSteer * self.steer - self.kSteerRate * self.steerRate)
        return True
