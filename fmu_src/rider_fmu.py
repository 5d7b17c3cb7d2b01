"""Rider.fmu: the script pythonfmu loads; the slave is in ``rider_fmu_adapter``.

Kept this small for the reasons given in ``bicycle_fmu.py``: pythonfmu's
binary executes this script again at every instantiation, keeps every class
it finds here, and releases one reference to this module's globals too many.
"""

import rider_fmu_adapter as _adapter
from rider_fmu_adapter import Rider

_adapter.SCRIPT_GLOBALS.append(globals())

__all__ = ["Rider"]
