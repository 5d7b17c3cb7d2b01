"""The FMU's own memory: per further instance, and over 200 instantiate/free cycles.

``python benchmarks/_memory_probe.py FMU`` (run by benchmarks/speed.py in a
fresh process) loads the FMU's binary once and calls the FMI functions
directly with one set of callbacks, so that no host object is made per
instance; prints the RSS growth over the cycles [MiB] and per instance [MiB].
"""

from __future__ import annotations

import ctypes
import gc
import os
import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)


def rss() -> float:
    """Resident set size [MiB]."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> int:
    """Measure and print."""
    path = sys.argv[1]
    md = read_model_description(path)
    folder = Path(extract(path))
    lib = ctypes.CDLL(str(folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                    ctypes.POINTER(fmi2CallbackFunctions), ctypes.c_int, ctypes.c_int]
    for name in ("fmi2FreeInstance", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode"):
        getattr(lib, name).argtypes = [ctypes.c_void_p]
    lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                        ctypes.c_int, ctypes.c_double]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda *_: None)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    uri = (folder / "resources").as_uri().encode()

    def start() -> int:
        c = lib.fmi2Instantiate(b"m", 1, md.guid.encode(), uri, ctypes.byref(callbacks), 0, 0)
        lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        lib.fmi2EnterInitializationMode(c)
        lib.fmi2ExitInitializationMode(c)
        lib.fmi2DoStep(c, 0.0, 0.01, 1)
        return c

    for _ in range(400):  # warm up the allocator's arenas and the caches (they grow over the first 300)
        lib.fmi2FreeInstance(start())
    gc.collect()
    before = rss()
    for _ in range(200):
        lib.fmi2FreeInstance(start())
    gc.collect()
    cycles = rss() - before
    live = [start() for _ in range(20)]
    gc.collect()
    before = rss()
    live += [start() for _ in range(100)]
    gc.collect()
    print(cycles, (rss() - before) / 100)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
