"""Errors of the co-simulation master: one line each, naming what is wrong."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["ArchiveError", "CosimError", "FmuCallError", "FmuLoadError", "ResultsError", "ScenarioError",
           "SspError", "shown"]


def shown(value: Any, limit: int = 60) -> str:
    """A value from a user's file as a message shows it, in at most about ``limit`` characters.

    A table is named as one and an array that holds tables or arrays by its
    length, so that no value, however deep or long, costs more than a glance
    (a repr of a table nested 5000 deep would exceed the recursion limit).
    """
    if isinstance(value, dict):
        return f"a table of {len(value)} key{'s' if len(value) != 1 else ''}"
    if isinstance(value, (list, tuple)) and any(isinstance(v, (dict, list, tuple)) for v in value):
        return f"an array of {len(value)} values"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


class CosimError(Exception):
    """Base class: a problem the master reports in one line and exits non-zero for.

    ``exit_status`` is the command line's exit status for it: 2 for bad input
    (this class and most below), 1 where the simulation itself failed.  ``result``: where a run
    failed, what it recorded so far (a :class:`cosim.engine.result.RunResult`; None otherwise).
    """

    exit_status = 2
    result: Any = None

    def also(self, note: str) -> None:
        """Add ``note`` to the message (still one line): e.g. what became of the results."""
        self.args = (f"{self}; {note}",)


class FmuCallError(CosimError):
    """An FMI call returned error or fatal (or discard where that means failure).

    The message names the instance, the function, the status, the time and
    the worst of what the FMU logged during the call (``messages``, worst
    first; for a call fmpy refuses, e.g. fmi2Instantiate returning NULL,
    fmpy's own text comes last), on one line.

    Its exit status is 2 (bad input) where an FMU refused, with fmi2Error,
    the values it was given before the run (setting them, or leaving
    initialization with them), else 1 (the simulation failed).
    """

    _INPUT_CALLS = frozenset({"fmi2SetupExperiment", "fmi2EnterInitializationMode",
                              "fmi2ExitInitializationMode", "fmi2SetReal", "fmi2SetInteger",
                              "fmi2SetBoolean", "fmi2SetString"})

    @property
    def exit_status(self) -> int:  # type: ignore[override]
        """2 for values refused before the run, 1 otherwise."""
        refused = self.status == "error" and self.function in self._INPUT_CALLS
        return 2 if refused and not self.stepping else 1

    def __init__(self, instance: str, function: str, status: str, time: float | None,
                 messages: list[str]) -> None:
        where = f" at t = {time:g} s" if time is not None else ""
        detail = f": {' '.join(messages[0].split())}" if messages else ""  # one line, also for a traceback
        super().__init__(f"{instance}: {function} failed with status {status}{where}{detail}")
        self.instance = instance
        self.function = function
        self.status = status
        self.time = time
        self.messages = messages
        self.stepping = False  # set by the master once the run steps


class ScenarioError(CosimError):
    """A scenario file is malformed or names something that does not exist."""


class SspError(CosimError):
    """An SSP package is malformed or inconsistent with its FMUs: ``problems``, one line each."""

    def __init__(self, message: str, problems: Sequence[str] = ()) -> None:
        super().__init__(message)
        self.problems = list(problems) or message.splitlines()


class ArchiveError(CosimError):
    """An SSP package or FMU archive is unreadable, corrupt or beyond the extraction limits."""


class FmuLoadError(CosimError):
    """An FMU cannot be loaded: its binary for this platform is missing or not loadable."""

    exit_status = 1


class ResultsError(CosimError):
    """A results file could not be written (a full disk, a file name too long): the run failed there."""

    exit_status = 1
