"""Bicycle.fmu: the script pythonfmu loads; the slave is in ``models/bicycle.py``.

Inside the FMU the model is ``bicycle_fmu_fmi.models.bicycle`` (the builder
bundles ``models/`` and ``slave/`` as the package ``bicycle_fmu_fmi``), so
this script runs only there and in the build's staging folder.

Why this file is so small: at every instantiation pythonfmu's binary (0.7.0)
executes this script once more into a scratch namespace to find the slave
class, keeps every class it finds there alive for good, and releases one
reference to this module's globals too many.  So the class is imported from
the model module (imported once and cached: no new class per instance),
and each execution hands the model one reference to the globals, which
balances the extra release.
"""

import bicycle_fmu_fmi.models.bicycle as _model
from bicycle_fmu_fmi.models.bicycle import Bicycle

_model.SCRIPT_GLOBALS.append(globals())

__all__ = ["Bicycle"]
