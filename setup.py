"""The wheel's one build step beyond pyproject.toml: the three native kernels compiled into it.

``build_py`` compiles each kernel of ``native_kernels.KERNELS``
(``bicycle/native/_kernel.so``, ``rider/native/_rider_kernel.so``,
``cosim/engine/native/_loop.so``) with the system C compiler into the build
folder, beside its copied sources, where its package loads it; the wheel is
then tagged for this platform (``py3-none-<platform>``: the libraries are
loaded with ctypes, so one wheel serves every Python 3).  The list, how each
kernel is compiled and the compiling are ``fmu_src/native_kernels``', loaded
by its path (standard library only: the build environment has none of the
packages' dependencies).  Without a C compiler the wheel goes
without them (one line says so): the packages compile them into a per-user
cache on first use, or run their Python paths.  An editable install
compiles nothing: ``make`` builds them beside the sources (or the first use
does).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.bdist_wheel import bdist_wheel
from setuptools.command.build_py import build_py

HELPER = Path(__file__).resolve().parent / "fmu_src" / "native_kernels" / "__init__.py"


def _native_kernels():  # noqa: ANN202 - a module loaded by path
    spec = importlib.util.spec_from_file_location("_bicycle_fmu_native_kernels", HELPER)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # for its dataclass
    spec.loader.exec_module(module)
    return module


class BuildPy(build_py):
    """``build_py``, then the kernels compiled into the build folder (not for an editable install)."""

    def run(self) -> None:
        """Copy the packages, then compile each kernel beside its copied sources."""
        super().run()
        if self.editable_mode:
            return
        kernels = _native_kernels()
        for package, listed in kernels.KERNELS.items():
            kernel = listed.at(Path(self.get_package_dir(package)).resolve())
            try:
                kernel.build(Path(self.build_lib, *package.split("."), kernel.name))
            except kernels.CompileError as err:
                print(f"bicycle-fmu: {kernel.what} is not in this build ({str(err).splitlines()[0]}); "  # noqa: T201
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
