"""The wheel's one build step beyond pyproject.toml: the three native kernels compiled into it.

``build_py`` compiles ``bicycle/native/_kernel.so``, ``rider/native/_rider_kernel.so``
and ``cosim/engine/native/_loop.so`` with the system C compiler into the build
folder, beside their sources, where the packages load them; the wheel is
then tagged for this platform (``py3-none-<platform>``: the libraries are
loaded with ctypes, so one wheel serves every Python 3).  Each kernel's
sources, flags and library name are read from its package's ``__init__.py``
(literals, read without importing the package, whose dependencies the build
environment does not have); the compiling is ``bicycle/native/shared_library.py``'s,
loaded by its path.  Without a C compiler the wheel goes without them (one
line says so): the packages compile them into a per-user cache on first use,
or run their Python paths.  An editable install compiles nothing: ``make``
builds them beside the sources (or the first use does).
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.bdist_wheel import bdist_wheel
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
# the package each kernel is in, and its folder in the source tree
KERNELS = {"bicycle.native": ROOT / "fmu_src" / "bicycle" / "native",
           "rider.native": ROOT / "fmu_src" / "rider" / "native",
           "cosim.engine.native": ROOT / "cosim" / "engine" / "native"}
_CONSTANTS = ("LIBRARY_NAME", "SOURCES", "CFLAGS", "LIBS", "WHAT")


def _constants(init: Path) -> dict[str, object]:
    """The module-level literals of a kernel's ``__init__.py`` that say how it is compiled."""
    found = {}
    for node in ast.parse(init.read_text()).body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)
                and node.targets[0].id in _CONSTANTS):
            found[node.targets[0].id] = ast.literal_eval(node.value)
    missing = sorted(set(_CONSTANTS) - set(found))
    if missing:
        msg = f"{init}: no literal {', '.join(missing)}"
        raise RuntimeError(msg)
    return found


def _shared_library():  # noqa: ANN202 - a module loaded by path
    path = KERNELS["bicycle.native"] / "shared_library.py"
    spec = importlib.util.spec_from_file_location("_bicycle_fmu_shared_library", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class BuildPy(build_py):
    """``build_py``, then the kernels compiled into the build folder (not for an editable install)."""

    def run(self) -> None:
        """Copy the packages, then compile each kernel beside its copied sources."""
        super().run()
        if self.editable_mode:
            return
        shared = _shared_library()
        for package, folder in KERNELS.items():
            c = _constants(folder / "__init__.py")
            out = Path(self.build_lib, *package.split("."), c["LIBRARY_NAME"])
            try:
                shared.compile_library([folder / s for s in c["SOURCES"]], out, c["CFLAGS"], c["LIBS"],
                                       c["WHAT"])
            except shared.CompileError as err:
                print(f"bicycle-fmu: {c['WHAT']} is not in this build ({str(err).splitlines()[0]}); "  # noqa: T201
                      "it is compiled on first use where a compiler is then, else the Python path runs")


class Binary(Distribution):
    """A distribution with binaries: installed into platlib, its wheel not pure."""

    def has_ext_modules(self) -> bool:
        """The kernels (not extension modules: setuptools only asks whether there are binaries)."""
        return True


class BdistWheel(bdist_wheel):
    """A wheel for this platform (it carries shared libraries), for any Python 3 (ctypes, no C API)."""

    def get_tag(self) -> tuple[str, str, str]:
        """``py3-none-<platform>``."""
        _, _, platform = super().get_tag()
        return "py3", "none", platform


setup(distclass=Binary, cmdclass={"build_py": BuildPy, "bdist_wheel": BdistWheel})
