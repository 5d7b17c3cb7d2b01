"""Stand-in Rider.fmu for the SSP tests: the script pythonfmu loads (see standin_rider_adapter)."""

import standin_rider_adapter as _adapter
from standin_rider_adapter import Rider

_adapter.SCRIPT_GLOBALS.append(globals())

__all__ = ["Rider"]
