"""The builder's command line: ``python -m bicycle_fmi.builder`` (``build_fmu.py``, ``bicycle-cosim build``).

In PythonFMU's manner: :func:`create_command_parser` gives a parser the
options, their ``dest`` names the keywords of
:func:`bicycle_fmi.builder.build_all`, and sets that function as its
``execute``; :func:`main` maps the command line onto it and prints the
paths it wrote.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import native_kernels

from . import FMUS, SOURCES, build_all, package_folder

__all__ = ["create_command_parser", "foreign_sources", "main"]


def create_command_parser(parser: argparse.ArgumentParser) -> None:
    """Add the builder's options to ``parser``; its ``execute``: :func:`~bicycle_fmi.builder.build_all`."""
    parser.add_argument("--dist", dest="dist", type=Path, default=Path("dist"),
                        help="output folder (default: dist)")
    parser.add_argument("--only", dest="only", nargs="+", choices=sorted(FMUS), metavar="NAME",
                        help=f"build only these FMUs, no system package ({', '.join(sorted(FMUS))})")
    parser.add_argument("--cross-check", dest="cross_check", type=Path, metavar="DIR",
                        help="also write the FMUs as an FMI cross-check submission under DIR")
    parser.add_argument("--fmucheck", dest="fmucheck", metavar="PATH",
                        help="the FMU Compliance Checker for --cross-check (default: $FMUCHECK, else "
                             "fmuCheck or fmuCheck.linux64 on PATH)")
    parser.set_defaults(execute=build_all)


def foreign_sources(checkout: Path) -> list[str]:
    """The packages a build takes (the builder's own, those the FMUs bundle) from outside ``checkout``."""
    folders = {"bicycle_fmi": SOURCES, "native_kernels": Path(native_kernels.__file__).resolve().parent}
    folders.update({name: package_folder(name) for spec in FMUS.values() for name in spec.packages})
    return [f"{name} from {folder}" for name, folder in folders.items()
            if not folder.is_relative_to(checkout)]


def main(argv: list[str] | None = None, checkout: Path | None = None) -> int:
    """Build what the command line asks for and print the paths written, one a line.

    ``checkout``: the checkout whose sources the build must take (``build_fmu.py``'s); where Python
    imports any of them from elsewhere (another installed copy), nothing is built, and status 2.
    """
    parser = argparse.ArgumentParser(prog="python -m bicycle_fmi.builder",
                                     description="Build the project's FMUs (Bicycle.fmu, Rider.fmu) and the "
                                                 "system packages that connect them.")
    create_command_parser(parser)
    options = vars(parser.parse_args(argv))
    foreign = foreign_sources(checkout.resolve()) if checkout is not None else []
    if foreign:
        print(f"error: this checkout ({checkout}) is not what Python imports: {'; '.join(foreign)}; "  # noqa: T201
              "install it (make, or pip install -e .)", file=sys.stderr)
        return 2
    execute = options.pop("execute")
    for path in execute(**options).values():
        print(path)  # noqa: T201 - the command's report
    return 0
