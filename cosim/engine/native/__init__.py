"""The master's stepping loop in C (``loop.c``), loaded with ctypes; the Python loop is the reference.

:class:`Stepper` hands ``cl_steps`` the FMUs' own fmi2 functions, the
value-reference arrays of each component's :class:`~cosim.fmi.fmu.Exchange`,
the connections and the disturbances, and takes back the rows recorded.  The
C loop makes the calls the Python loop of :func:`cosim.engine.master.simulate`
makes, in the same order with the same arguments: the rows are the same bit
for bit (``tests/test_engine_native_loop.py``, both algorithms, falls, refused
inputs, disturbances, interrupts).  It returns to Python after a chunk of
steps (before a disturbance switches), after a slice of wall time (so that
a stop request and the progress are answered), at a Discard (a fall) and at
a failed call, which Python then handles as its own loop does.

The shared library ``_loop.so`` is built next to the sources with the
system C compiler (:func:`build`, ``python -m cosim.engine.native``; ``make``
does it, a wheel carries it), else compiled once into the per-user cache on
first use (:mod:`native_kernels`, one line on stderr).  Where it
cannot be had or loaded, or the environment says ``COSIM_STEPPING=python``,
the master steps in Python (saying so once in the log, ``cosim.engine.native``).
"""

from __future__ import annotations

import ctypes
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
from native_kernels import KERNELS, Library

__all__ = ["LIBRARY", "Stepper", "build", "library", "main", "unavailable_reason"]

HERE = Path(__file__).resolve().parent
KERNEL = KERNELS["cosim.engine.native"].at(HERE)  # its library's name, sources and flags
LIBRARY = KERNEL.library
VERSION = 1
DONE, SLICE, DISCARD, FAILED = range(4)
FUNCTIONS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal", "fmi2GetBoolean")
SLICE_SECONDS = 0.05  # wall time between two returns to Python (a stop request is answered within it)
CHUNK_ROWS = 4096  # rows of one call, at most
EXACT = 2**53  # integers up to this convert to doubles exactly

_log = logging.getLogger("cosim.engine.native")

_I64, _I32, _U, _D = ctypes.c_int64, ctypes.c_int32, ctypes.c_uint, ctypes.c_double
_P = ctypes.c_void_p


class Component(ctypes.Structure):
    """``cl_component`` of loop.c."""

    _fields_ = (("set_real", _P), ("do_step", _P), ("get_real", _P), ("get_boolean", _P), ("instance", _P),
                ("logged", _P),
                ("n_in", _I64), ("in_vr", _P), ("in_source", _P), ("in_index", _P), ("in_values", _P),
                ("n_out", _I64), ("n_real", _I64), ("real_vr", _P), ("real_at", _P), ("real_values", _P),
                ("n_bool", _I64), ("bool_vr", _P), ("bool_at", _P), ("bool_values", _P),
                ("values", _P), ("stepped", _P))


class Run(ctypes.Structure):
    """``cl_run`` of loop.c."""

    _fields_ = (("n", _I64), ("components", _P), ("order", _P), ("jacobi", _I32), ("reserved", _I32),
                ("s", _I64), ("q", _I64), ("scale", _I64), ("h", _D),
                ("n_dist", _I64), ("dist_now", _P), ("dist_next", _P), ("switch_at", _I64),
                ("width", _I64), ("rows", _P), ("times", _P),
                ("done", _I64), ("which", _I32), ("function", _I32), ("status", _I32), ("reserved2", _I32),
                ("since", _I64))


# build(out=None): compile the kernel into out, by default LIBRARY (make, python -m cosim.engine.native)
build = KERNEL.build


def _bind(lib: Any) -> Any:
    lib.cl_version.restype = ctypes.c_int
    lib.cl_sizeof_component.restype = lib.cl_sizeof_run.restype = ctypes.c_size_t
    lib.cl_steps.argtypes = [ctypes.POINTER(Run), _I64, _I64, _D]
    lib.cl_steps.restype = ctypes.c_int
    return lib


# the loop in this process: LIBRARY, else the per-user cache's copy, compiled there on first use
_library = Library(KERNEL, _bind, {"cl_version": VERSION, "cl_sizeof_component": ctypes.sizeof(Component),
                                    "cl_sizeof_run": ctypes.sizeof(Run)},
                   ctypes.PyDLL)  # the GIL held: the FMUs' loggers call Python


def library() -> Any:
    """The loaded loop, or None (:func:`unavailable_reason` says why, and the log said it once).

    ``LIBRARY``, else the per-user cache's copy, compiled there on first use.
    """
    if not _library.tried:
        if os.environ.get("COSIM_STEPPING", "").lower() == "python":
            _library.refuse("COSIM_STEPPING=python")
        elif _library.load() is None:
            _log.warning("the master steps in Python: %s", _library.reason)
    return _library.load()


def unavailable_reason() -> str:
    """Why the C loop is not used ('' if it is)."""
    library()
    return _library.reason


def _address(function: Any) -> int:
    return ctypes.cast(function, ctypes.c_void_p).value or 0


def _array(kind: Any, values: list[Any]) -> Any:
    return (kind * max(1, len(values)))(*values)


class Stepper:
    """The C loop set up for one run: its structures and buffers, kept alive as long as it is.

    Parameters
    ----------
    run : cosim.engine.master._Run
        The opened and initialized run (slaves, exchanges, sources, driven disturbances).
    order : list of str
        The stepping order.
    disturbances : sequence
        The plan's disturbances (recorded after the outputs).
    jacobi : bool
        Jacobi rather than Gauss-Seidel.
    s, q, scale : int
        The times: ``t_k = (s + k q) / scale``.
    h : float
        The communication step.
    steps : int
        The run's steps (the buffers hold at most ``CHUNK_ROWS`` rows).
    """

    def __init__(self, run: Any, order: list[str], disturbances: Any, jacobi: bool, s: int, q: int,
                 scale: int, h: float, steps: int = CHUNK_ROWS) -> None:
        self.lib = library()
        self.run = run
        self.names = list(run.slaves)
        self.order = order
        self.disturbances = list(disturbances)
        self._keep: list[Any] = []  # every ctypes object the structures point to
        components = (Component * len(self.names))()
        self.values = []
        for m, name in enumerate(self.names):
            self._component(components[m], name)
        self._keep.append(components)
        self.width = sum(len(run.outputs[n]) for n in self.names) + len(self.disturbances)
        self.capacity = max(1, min(CHUNK_ROWS, steps))
        self.rows = (_D * (self.capacity * self.width))()
        self.times = (_D * self.capacity)()
        self.dist_now = (_D * max(1, len(self.disturbances)))()
        self.dist_next = (_D * max(1, len(self.disturbances)))()
        order_array = _array(_I32, [self.names.index(n) for n in order])
        self._keep.append(order_array)
        self.state = Run(n=len(self.names), components=ctypes.addressof(components),
                         order=ctypes.addressof(order_array), jacobi=int(jacobi), s=s, q=q, scale=scale, h=h,
                         n_dist=len(self.disturbances), dist_now=ctypes.addressof(self.dist_now),
                         dist_next=ctypes.addressof(self.dist_next), switch_at=-1, width=self.width,
                         rows=ctypes.addressof(self.rows), times=ctypes.addressof(self.times))
        self._rows_array = np.frombuffer(self.rows, dtype=float).reshape(self.capacity, self.width)
        self._times_view = memoryview(self.times).cast("B").cast("d")

    def _component(self, c: Component, name: str) -> None:
        run, exchange = self.run, self.run.exchanges[name]
        slave = exchange.slave
        dll = exchange.fmi2SetReal  # the exchange's own C functions
        c.set_real, c.do_step = _address(dll), _address(exchange.fmi2DoStep)
        c.get_real, c.get_boolean = _address(exchange.fmi2GetReal), _address(exchange.fmi2GetBoolean)
        c.instance = exchange.component.value
        c.logged = ctypes.addressof(slave.logged)
        sources = [(self.names.index(s), i) for s, i in run.sources[name]]
        sources += [(-1, self.disturbances.index(d)) for d in run.driven[name]]
        in_source, in_index = _array(_I32, [s for s, _ in sources]), _array(_I32, [i for _, i in sources])
        in_values = (_D * max(1, len(sources)))()
        c.n_in, c.in_vr = len(sources), ctypes.addressof(exchange.in_vr)
        c.in_source, c.in_index = ctypes.addressof(in_source), ctypes.addressof(in_index)
        c.in_values = ctypes.addressof(in_values)
        n_out = len(run.outputs[name])
        real_at, bool_at = _array(_I32, exchange.real_at), _array(_I32, exchange.bool_at)
        real_values = (_D * max(1, len(exchange.real_at)))()
        bool_values = (ctypes.c_int * max(1, len(exchange.bool_at)))()
        values, stepped = (_D * max(1, n_out))(), (_D * max(1, n_out))()
        c.n_out, c.n_real, c.n_bool = n_out, len(exchange.real_at), len(exchange.bool_at)
        c.real_vr, c.bool_vr = ctypes.addressof(exchange.real_vr), ctypes.addressof(exchange.bool_vr)
        c.real_at, c.bool_at = ctypes.addressof(real_at), ctypes.addressof(bool_at)
        c.real_values, c.bool_values = ctypes.addressof(real_values), ctypes.addressof(bool_values)
        c.values, c.stepped = ctypes.addressof(values), ctypes.addressof(stepped)
        self.values.append(values)
        self._keep += [in_source, in_index, in_values, real_at, bool_at, real_values, bool_values, stepped]

    def steps(self, k0: int, count: int, now: list[float], switch_at: int, after: list[float],
              as_array: bool = False) -> tuple[int, list[float], Any]:
        """Steps ``k0, k0 + 1, ...`` (at most ``count`` and the buffers' rows) from the run's latest outputs.

        ``now`` are the disturbances' values from step ``k0`` on, ``after`` their values in the row
        recorded at step ``switch_at`` (-1: none).  Returns the outcome (DONE, SLICE, DISCARD, FAILED;
        the component, call and status of the last two in :attr:`state`), the recorded times and rows
        (lists of floats, or with ``as_array`` an array of them); the run's latest outputs are brought
        up to date.
        """
        run, state = self.run, self.state
        for values, name in zip(self.values, self.names):
            latest = run.values[name]
            values[:len(latest)] = latest
        for i, (a, b) in enumerate(zip(now, after)):
            self.dist_now[i], self.dist_next[i] = a, b
        state.switch_at = switch_at
        outcome = self.lib.cl_steps(ctypes.byref(state), k0, min(count, self.capacity), SLICE_SECONDS)
        done = state.done
        rows = self._rows_array[:done].copy() if as_array else self._rows_array[:done].tolist()
        for values, name in zip(self.values, self.names):
            run.values[name] = values[:len(run.values[name])]
        return outcome, self._times_view[:done].tolist(), rows


def main() -> int:
    """``python -m cosim.engine.native``: build the loop next to its sources."""
    print(build())  # noqa: T201 - a command
    return 0
