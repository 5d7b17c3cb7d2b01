"""Errors of the co-simulation master: one line each, naming what is wrong."""

from __future__ import annotations

__all__ = ["CosimError", "FmuCallError", "ScenarioError", "SspError"]


class CosimError(Exception):
    """Base class: a problem the master reports in one line and exits non-zero for."""


class FmuCallError(CosimError):
    """An FMI call returned error or fatal (or discard where that means failure)."""

    def __init__(self, instance: str, function: str, status: str, time: float | None,
                 messages: list[str]) -> None:
        where = f" at t = {time:g} s" if time is not None else ""
        detail = f": {messages[0]}" if messages else ""
        super().__init__(f"{instance}: {function} failed with status {status}{where}{detail}")
        self.instance = instance
        self.function = function
        self.status = status
        self.time = time
        self.messages = messages


class ScenarioError(CosimError):
    """A scenario file is malformed or names something that does not exist."""


class SspError(CosimError):
    """An SSP package is malformed or inconsistent with its FMUs."""
