"""The FMU's own memory per instance and over instantiate/free cycles (run by benchmarks/speed.py)."""
# the FMU's own memory: one library, one set of callbacks, raw FMI calls (no host objects per instance)
import ctypes
import gc
import os
import sys

from fmpy import extract, read_model_description
from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

path = sys.argv[1]
md = read_model_description(path)
folder = extract(path)
lib = ctypes.CDLL(os.path.join(folder, "binaries", "linux64", md.coSimulation.modelIdentifier + ".so"))
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(fmi2CallbackFunctions), ctypes.c_int, ctypes.c_int]
for name in ("fmi2FreeInstance", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode"):
    getattr(lib, name).argtypes = [ctypes.c_void_p]
lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                    ctypes.c_int, ctypes.c_double]
lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
logger = fmi2CallbackLoggerTYPE(lambda *args: None)
callbacks = fmi2CallbackFunctions()
callbacks.logger = logger
callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
uri = ("file://" + os.path.join(folder, "resources")).encode()
def start():
    c = lib.fmi2Instantiate(b"m", 1, md.guid.encode(), uri, ctypes.byref(callbacks), 0, 0)
    lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    lib.fmi2EnterInitializationMode(c)
    lib.fmi2ExitInitializationMode(c)
    lib.fmi2DoStep(c, 0.0, 0.01, 1)
    return c
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
for _ in range(100):
    lib.fmi2FreeInstance(start())
gc.collect(); r0 = rss()
for _ in range(200):
    lib.fmi2FreeInstance(start())
gc.collect(); cycles = rss() - r0
live = [start() for _ in range(20)]
gc.collect(); r1 = rss()
live += [start() for _ in range(100)]
gc.collect(); per = (rss() - r1) / 100
print(cycles, per)
