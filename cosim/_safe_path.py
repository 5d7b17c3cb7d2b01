"""``python -m`` without the current folder first on ``sys.path`` (:func:`without_current_folder`)."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["without_current_folder"]


def without_current_folder() -> None:
    """Take the current folder off ``sys.path`` where ``python -m`` put it first, as ``python -P`` does.

    A folder there named ``bicycle``, ``rider`` or ``fmpy`` (an FMU extracted into ``./bicycle``) would
    otherwise be imported instead of the installed package ("cannot import name 'BenchmarkParameters'
    from 'bicycle' (unknown location)").  Kept where this package itself is imported from there (a
    checkout's top folder).
    """
    if not sys.path or not sys.path[0]:
        return
    try:
        first, here = Path(sys.path[0]).resolve(), Path.cwd().resolve()
    except OSError:
        return
    if first == here and Path(__file__).resolve().parent.parent != here:
        del sys.path[0]
