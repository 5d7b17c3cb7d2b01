"""Rider.fmu: the script pythonfmu loads; the slave is in ``models/rider.py``.

Inside the FMU the model is ``rider_fmu_fmi.models.rider``.  Kept this small
for the reasons given in ``bicycle_fmu.py``: pythonfmu's binary executes this
script again at every instantiation, keeps every class it finds here, and
releases one reference to this module's globals too many.
"""

import rider_fmu_fmi.models.rider as _model
from rider_fmu_fmi.models.rider import Rider

_model.SCRIPT_GLOBALS.append(globals())

__all__ = ["Rider"]
