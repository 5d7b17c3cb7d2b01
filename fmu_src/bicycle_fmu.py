"""Bicycle.fmu: the script pythonfmu loads; the slave is in ``bicycle_fmu_adapter``.

Why this file is so small: at every instantiation pythonfmu's binary (0.7.0)
executes this script once more into a scratch namespace to find the slave
class, keeps every class it finds there alive for good, and releases one
reference to this module's globals too many.  So the class is imported from
the adapter module (imported once and cached: no new class per instance),
and each execution hands the adapter one reference to the globals, which
balances the extra release.
"""

import bicycle_fmu_adapter as _adapter
from bicycle_fmu_adapter import Bicycle

_adapter.SCRIPT_GLOBALS.append(globals())

__all__ = ["Bicycle"]
