"""A mixin for the frozen dataclasses of named floats (states, inputs)."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:  # imported where an array is made: an FMU's steps need no numpy
    import numpy as np

__all__ = ["NamedFields"]


class NamedFields:
    """Mapping-style access and tolerant construction for a dataclass of floats.

    ``KIND`` names the fields in messages ("state", "input").
    """

    KIND: ClassVar[str] = "field"

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Field names in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]

    @classmethod
    def from_any(cls, value: Any) -> Any:
        """Build from an instance, None, a mapping, a sequence or an object with the fields.

        None gives all defaults; a mapping goes by name, a sequence in field
        order; any other object contributes its attributes of the field names.
        """
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        names = cls.names()
        if isinstance(value, Mapping):
            unknown = sorted(set(value) - set(names))
            if unknown:
                msg = f"unknown {cls.KIND}(s): {', '.join(unknown)}"
                raise ValueError(msg)
            return cls(**{k: float(v) for k, v in value.items()})
        numpy = sys.modules.get("numpy")  # a value can be an array only where numpy is imported
        if (isinstance(value, Sequence) or (numpy is not None and isinstance(value, numpy.ndarray))) \
                and not isinstance(value, str):
            if len(value) != len(names):
                msg = f"expected {len(names)} {cls.KIND} values, got {len(value)}"
                raise ValueError(msg)
            return cls(*(float(v) for v in value))
        return cls(**{n: float(getattr(value, n)) for n in names})

    def __getitem__(self, name: str) -> float:
        if name not in self.names():
            raise KeyError(name)
        return getattr(self, name)

    def keys(self) -> tuple[str, ...]:
        """Field names in declaration order."""
        return self.names()

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def as_tuple(self) -> tuple[float, ...]:
        """Values in declaration order."""
        return tuple(getattr(self, n) for n in self.names())

    def as_array(self) -> np.ndarray:
        """Values as a float array in declaration order."""
        import numpy as np

        return np.array(self.as_tuple(), dtype=float)

    def to_dict(self) -> dict[str, float]:
        """Values by name."""
        return dict(zip(self.names(), self.as_tuple()))
