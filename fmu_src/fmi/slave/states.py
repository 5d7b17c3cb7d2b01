"""FMU states of a slave: get, set and decode, every field checked before anything changes."""

from __future__ import annotations

import math
from typing import Any

from pythonfmu.fmi2slave import Fmi2Slave

__all__ = ["States"]


class States:
    """fmi2GetFMUstate / fmi2SetFMUstate / deserialization through :meth:`get_state` and :meth:`set_state`."""

    def _get_fmu_state(self) -> Any:
        return self._guard(self.get_state)

    def _set_fmu_state(self, state: Any) -> None:
        def restore() -> None:
            if isinstance(state, dict) and "__invalid__" in state:
                self.refuse(f"fmi2SetFMUstate: {state['__invalid__']}")
                return
            self.set_state(state)
        self._guard(restore)
        self._publish()

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        """Decode a serialized state; a malformed one is refused by ``_set_fmu_state``."""
        try:
            return Fmi2Slave._fmu_state_from_bytes(state)  # noqa: SLF001 - the base class's
        except Exception as err:  # noqa: BLE001 - reported where an instance can log it
            return {"__invalid__": f"not a serialized state of this FMU ({err})"}

    def checked_values(self, state: Any, fields: set[str]) -> dict[str, Any]:
        """The ``values`` of a state dict with these ``fields``, checked against this FMU's variables.

        Raises
        ------
        ValueError
            If the fields or the variables are not this FMU's, or a Real is not finite.
        """
        if not isinstance(state, dict) or set(state) != fields:
            msg = "its fields are not this FMU's"
            raise ValueError(msg)
        values = dict(state["values"])
        if set(values) != set(self.values):
            msg = "its variables are not this FMU's"
            raise ValueError(msg)
        for name, value in values.items():
            if not isinstance(value, type(self.values[name])) or (
                    isinstance(value, float) and not math.isfinite(value)):
                msg = f"{name} = {value!r} is not a finite value of its type"
                raise ValueError(msg)
        return values

    def state_time(self, state: Any) -> float | None:  # noqa: ARG002 - for the subclasses
        """The time the outputs of ``state`` (of :meth:`get_state`) hold; None where it cannot be told.

        The front checks the header of a serialized state against it.
        """
        return None

    def get_state(self) -> dict[str, Any]:
        """Everything that determines the future (JSON-serializable)."""
        raise NotImplementedError

    def set_state(self, state: Any) -> None:
        """Restore a state of :meth:`get_state`; refuse (and change nothing) an invalid one."""
        raise NotImplementedError
