"""Build the project's FMUs with pythonfmu, and the system package that connects them.

Usage::

    python build_fmu.py [--out DIR] [--only NAME ...] [--cross-check DIR [--fmucheck PATH]]

writes ``DIR/Bicycle.fmu``, ``DIR/Rider.fmu`` and ``DIR/BicycleRider.ssp``
(default DIR: ``dist``).  The checkout's entry point to the builder,
``fmu_src/fmi/builder`` (installed as the package ``bicycle_fmi.builder``,
behind ``bicycle-cosim build``), which is loaded from this checkout and says
what the FMUs and the system package hold.

``--cross-check DIR`` also writes the FMUs as an FMI cross-check submission
under ``DIR`` (``fmus/2.0/cs/linux64/bicycle-fmu/<version>/<Model>/``, see
``fmu_src/fmi/builder/cross_check.py``), running the FMU Compliance
Checker given by ``--fmucheck`` or ``$FMUCHECK`` (else ``fmuCheck`` or
``fmuCheck.linux64`` on PATH; without one the ``_cc`` log and results are
left out and the ReadMe says so).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import shutil
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent
FMI = ROOT / "fmu_src" / "fmi"


def _load_builder() -> ModuleType:
    """The builder of this checkout (``bicycle_fmi.builder``), also where another copy of it is installed."""
    init = FMI / "__init__.py"
    loaded = sys.modules.get("bicycle_fmi")
    if loaded is None or Path(loaded.__file__).resolve() != init:
        for name in [m for m in sys.modules if m == "bicycle_fmi" or m.startswith("bicycle_fmi.")]:
            del sys.modules[name]
        spec = importlib.util.spec_from_file_location("bicycle_fmi", init,
                                                      submodule_search_locations=[str(FMI)])
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    return importlib.import_module("bicycle_fmi.builder")


_builder = _load_builder()
front = _builder.front
FmuSpec = _builder.FmuSpec
FMUS = _builder.FMUS
SENSED = _builder.SENSED
DRIVEN = _builder.DRIVEN
SYSTEMS = _builder.SYSTEMS
build = _builder.build
write_system = _builder.write_system
build_all = _builder.build_all


def main(argv: list[str] | None = None) -> int:
    """Build the FMUs (and, when both are built, the SSP package) and print their paths."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "dist", help="output folder (default: dist)")
    parser.add_argument("--only", nargs="+", choices=sorted(FMUS), help="build only these FMUs")
    parser.add_argument("--cross-check", type=Path, metavar="DIR",
                        help="also write the FMUs as an FMI cross-check submission under DIR")
    parser.add_argument("--fmucheck", metavar="PATH", help="the FMU Compliance Checker (default: $FMUCHECK, "
                        "else fmuCheck or fmuCheck.linux64 on PATH)")
    args = parser.parse_args(argv)
    built = {name: build(FMUS[name], args.out) for name in args.only} if args.only else build_all(args.out)
    for path in built.values():
        print(path)
    if args.cross_check:
        from bicycle_fmi.builder import cross_check, reproducible

        checker = (args.fmucheck or os.environ.get("FMUCHECK") or shutil.which("fmuCheck")
                   or shutil.which("fmuCheck.linux64"))
        fmus = {name: path for name, path in built.items() if name in FMUS}
        version = reproducible.package_version(ROOT)
        for folder in cross_check.write_cross_check(args.cross_check, fmus, version, checker).values():
            print(folder)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
