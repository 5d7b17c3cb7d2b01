"""Build the project's FMUs with pythonfmu.

Usage::

    python build_fmu.py [--out DIR] [--only NAME ...]

writes ``DIR/Bicycle.fmu`` (default DIR: ``dist``).  Each FMU bundles the
physics package ``fmu_src/bicycle`` as a project folder; the adapter script
imports it under a private module name (see ``fmu_src/bicycle_fmu.py``).
FMUs are built with ``needsExecutionTool="false"`` and FMU-state support,
never with interpolated inputs.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from pythonfmu import FmuBuilder

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: the script pythonfmu loads, its modules and the packages it bundles.

    ``fmi_support.py`` goes in as ``<prefix>_support.py``, so that no two
    FMUs share a module name.
    """

    name: str
    prefix: str
    packages: tuple[str, ...]

    @property
    def script(self) -> str:
        """The script pythonfmu loads."""
        return f"{self.prefix}.py"

    @property
    def modules(self) -> dict[str, str]:
        """Bundled module file names: source name -> name inside the FMU."""
        return {f"{self.prefix}_adapter.py": f"{self.prefix}_adapter.py",
                "fmi_support.py": f"{self.prefix}_support.py"}


FMUS = {
    "Bicycle": FmuSpec("Bicycle", "bicycle_fmu", ("bicycle",)),
}


def _copy_package(name: str, dest: Path) -> Path:
    target = dest / name
    shutil.copytree(SRC / name, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return target


def build(spec: FmuSpec, out: Path) -> Path:
    """Build one FMU into ``out`` and return its path."""
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"build_{spec.name}_") as tmp:
        staging = Path(tmp)
        script = staging / spec.script
        shutil.copy2(SRC / spec.script, script)
        files = [_copy_package(p, staging) for p in spec.packages]
        for source, target in spec.modules.items():
            shutil.copy2(SRC / source, staging / target)
            files.append(staging / target)
        docs = SRC / "documentation" / spec.name
        fmu = FmuBuilder.build_FMU(
            script, dest=out / f"{spec.name}.fmu", project_files=files,
            documentation_folder=docs if docs.is_dir() else None,
            needsExecutionTool=False, canGetAndSetFMUstate=True, canSerializeFMUstate=True,
            canInterpolateInputs=False)
    # pythonfmu leaves the script and its modules imported from the staging
    # folder; drop them so that another build in this process starts clean
    for module in (spec.script, *spec.modules.values()):
        sys.modules.pop(Path(module).stem, None)
    return Path(fmu)


def main(argv: list[str] | None = None) -> int:
    """Build the FMUs and print their paths."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "dist", help="output folder (default: dist)")
    parser.add_argument("--only", nargs="+", choices=sorted(FMUS), help="build only these FMUs")
    args = parser.parse_args(argv)
    for name in args.only or sorted(FMUS):
        print(build(FMUS[name], args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
