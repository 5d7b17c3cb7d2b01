"""Write Moore's measured bicycles as SSP parameter value files, ``cosim/parameters/<name>.ssv``.

Each file binds the 26 parameters of Bicycle.fmu (its variable names:
``lambda`` for the steer-axis tilt) to the nominal values that the
``bicycleparameters`` package installs (Moore 2012).  Run at development time
(``bicycleparameters`` is the ``measured`` extra); ``tests/test_measured.py``
checks that the committed files equal what this script writes.

Usage: ``python derivation/measured_ssv.py [--out cosim/parameters]``
"""

from __future__ import annotations

import argparse
from importlib.metadata import version
from pathlib import Path

from bicycle.measured import MEASURED, measured, measured_values
from bicycle_fmi.system.write import write_ssv

FMU_NAME = {"lam": "lambda"}  # Bicycle.fmu's name where it differs from Meijaard's symbol
ROOT = Path(__file__).resolve().parents[1]


def ssv_values(name: str) -> dict[str, float]:
    """The set's values under Bicycle.fmu's parameter names (validated first)."""
    measured(name)  # refuses a set the model refuses
    return {FMU_NAME.get(k, k): v for k, v in measured_values(name).items()}


def write_all(out: Path) -> list[Path]:
    """Write every set of ``MEASURED``; the files written."""
    out.mkdir(parents=True, exist_ok=True)
    source = f"bicycleparameters {version('bicycleparameters')}"
    written = []
    for name, what in MEASURED.items():
        description = (f"{name}: {what}. Benchmark parameters (Meijaard et al. 2007) measured by "
                       f"J. K. Moore, Human Control of a Bicycle, PhD dissertation, UC Davis, 2012; "
                       f"nominal values from {source}. Bind to the Bicycle.fmu component.")
        written.append(write_ssv(out / f"{name.lower()}.ssv", name, ssv_values(name), description=description,
                                 author="J. K. Moore (measurements)"))
    return written


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "cosim" / "parameters")
    for path in write_all(parser.parse_args().out):
        print(path)


if __name__ == "__main__":
    main()
