"""The native kernel: the equations, the constraint elimination and the integrator in C.

``kernel.c`` mirrors ``eom``, ``model.reduced_rhs``, ``integrator`` and the
fall events of ``simulator`` operation for operation; ``whipple_generated.c``
holds the same expressions as ``_whipple_generated.py`` (both written by
``derivation/build_eom.py``).  The shared library ``_kernel.so`` is built
next to the sources with the system C compiler (:func:`build`; ``make``
calls it, the FMU builder compiles it into each FMU, and a wheel carries it
there) and loaded with ctypes, so that nothing is needed at run time beyond
the standard library.  Where it is not beside the sources (an install from
an sdist without a compiler at the time), it is compiled once into the
per-user cache on first use (:mod:`native_kernels`, one line on stderr
saying so).

Which path runs (the ``backend`` of ``model.whipple``, ``eom.Whipple``,
``model.reduced_rhs``, ``model.simulate`` and ``simulator.Simulator``):
``"native"``, ``"python"``, or None for the default, which is the
``BICYCLE_BACKEND`` environment variable if set, else native where the
library loads and Python otherwise (with one logged line saying why).
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

from ._kernels import KERNELS, KernelError, Library

__all__ = ["BACKENDS", "KernelError", "build", "canonical_matrices", "library", "raw_library",
           "resolve_backend", "unavailable_reason"]

HERE = Path(__file__).resolve().parent
KERNEL = KERNELS["bicycle.native"].at(HERE)  # its library's name, sources and flags
LIBRARY = KERNEL.library
BACKENDS = ("native", "python")
N = 10
N_PARAMETERS = 26
N_INPUTS = 4
N_OUTPUTS = 18
N_CONSTANTS = 240
VERSION = 5


OK, PITCH, SINGULAR, STEP, TOO_MANY, NONFINITE, EVENT = range(7)


class Model(ctypes.Structure):
    """``bk_model`` of kernel.h."""

    _fields_ = (("k", ctypes.c_double * N_CONSTANTS), ("rR", ctypes.c_double),
                ("inputs", ctypes.c_double * N_INPUTS), ("n_rhs", ctypes.c_long),
                ("det_upright", ctypes.c_double),
                ("pitch_at", ctypes.c_double * 2), ("pitch", ctypes.c_double), ("pitch_known", ctypes.c_int),
                ("constraint_at", ctypes.c_double * 3), ("constraint", ctypes.c_double * 18),
                ("constraint_known", ctypes.c_int))


class Solver(ctypes.Structure):
    """``bk_solver`` of kernel.h."""

    _fields_ = (("model", Model), ("t", ctypes.c_double), ("h", ctypes.c_double),
                ("rtol", ctypes.c_double), ("atol", ctypes.c_double), ("roll_limit", ctypes.c_double),
                ("y", ctypes.c_double * N), ("f", ctypes.c_double * N), ("n_steps", ctypes.c_long),
                ("n_rejected", ctypes.c_long), ("fail_t", ctypes.c_double))


# build(out=None): compile the kernel into out, by default LIBRARY (make, python -m bicycle.native)
build = KERNEL.build


def _bind(lib: ctypes.CDLL) -> ctypes.CDLL:
    d, p = ctypes.c_double, ctypes.POINTER(ctypes.c_double)
    lib.bk_version.restype = ctypes.c_int
    lib.bk_sizeof_solver.restype = ctypes.c_size_t
    lib.bk_model_init.argtypes = [ctypes.POINTER(Model), p]
    lib.bk_model_init.restype = None
    lib.bk_pitch.argtypes = [ctypes.POINTER(Model), d, d, d, p]
    lib.bk_accelerations.argtypes = [ctypes.POINTER(Model), d, d, d, d, d, d, p, p, p]
    lib.bk_rhs.argtypes = [ctypes.POINTER(Model), p, p]
    lib.bk_solver_init.argtypes = [ctypes.POINTER(Solver), p, d, p, d, d, d, p]
    lib.bk_set_inputs.argtypes = [ctypes.POINTER(Solver), p]
    lib.bk_advance.argtypes = [ctypes.POINTER(Solver), d]
    lib.bk_outputs.argtypes = [ctypes.POINTER(Model), p, p]
    lib.bk_step.argtypes = [ctypes.POINTER(Solver), d, p, p]
    lib.bk_singularity_measure.argtypes = [ctypes.POINTER(Model), d, d, p]
    lib.bk_step_budget.argtypes = [d]
    lib.bk_step_budget.restype = d
    lib.bk_canonical.argtypes = [p, p]
    lib.bk_canonical.restype = None
    for name in ("bk_pitch", "bk_accelerations", "bk_rhs", "bk_solver_init", "bk_set_inputs", "bk_advance",
                 "bk_outputs", "bk_step", "bk_singularity_measure"):
        getattr(lib, name).restype = ctypes.c_int
    return lib


# the kernel in this process: LIBRARY, else the per-user cache's copy, compiled there on first use;
# library() is the loaded kernel or None, unavailable_reason() why it is None ('' if it is not)
_library = Library(KERNEL, _bind, {"bk_version": VERSION, "bk_sizeof_solver": ctypes.sizeof(Solver)})
library = _library.load
unavailable_reason = _library.why_not
_raw: ctypes.CDLL | None = None


def raw_library() -> ctypes.CDLL | None:
    """The kernel's functions without argument conversion (hot paths pass ctypes objects only)."""
    global _raw  # noqa: PLW0603 - loaded once per process
    if _raw is None and library() is not None:
        _raw = ctypes.CDLL(str(_library.path))
    return _raw


_announced = False


def resolve_backend(backend: str | None) -> str:
    """``"native"`` or ``"python"`` for a requested backend (None: the default, see the module)."""
    global _announced  # noqa: PLW0603 - say it once per process
    requested = backend if backend is not None else os.environ.get("BICYCLE_BACKEND") or None
    if requested is not None:
        if requested not in BACKENDS:
            msg = f"backend = {requested!r}: must be one of {BACKENDS} (or None)"
            raise ValueError(msg)
        if requested == "native" and library() is None:
            raise KernelError(unavailable_reason())
        return requested
    if library() is not None:
        return "native"
    if not _announced:
        _announced = True
        import logging

        logging.getLogger(__name__).warning("bicycle: the native kernel is not available, using the Python "
                                            "path: %s", unavailable_reason())
    return "python"


def canonical_matrices(params: object) -> tuple[tuple[tuple[float, float], tuple[float, float]], ...]:
    """Meijaard's canonical matrices (M, C1, K0, K2) in closed form, by the kernel; no numpy.

    ``params`` is a ``BenchmarkParameters`` (or anything with ``as_tuple()`` in
    its order).  Each matrix is a 2 x 2 tuple of rows.  The same matrices as
    ``bicycle.linear.canonical_matrices`` (which linearizes the nonlinear
    model) to about 1e-14 relative.

    Raises
    ------
    KernelError
        The kernel is not available.
    """
    lib = library()
    if lib is None:
        raise KernelError(unavailable_reason())
    out = (ctypes.c_double * 16)()
    lib.bk_canonical(doubles(params.as_tuple(), 26), out)
    v = out[:]
    return tuple(((v[4 * k], v[4 * k + 1]), (v[4 * k + 2], v[4 * k + 3])) for k in range(4))


def doubles(values: object, n: int) -> ctypes.Array:
    """A C array of ``n`` doubles from an iterable of floats."""
    return (ctypes.c_double * n)(*values)


def main() -> int:
    """``python -m bicycle.native``: build the kernel next to its sources."""
    print(build())  # noqa: T201 - a command
    return 0
