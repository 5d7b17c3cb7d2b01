"""Build the project's FMUs with pythonfmu, and the system package that connects them.

Usage::

    python build_fmu.py [--out DIR] [--only NAME ...]

writes ``DIR/Bicycle.fmu``, ``DIR/Rider.fmu`` and ``DIR/BicycleRider.ssp``
(default DIR: ``dist``).  The SSP package (SSP 1.0) holds both FMUs as the
components ``bicycle`` and ``rider``, all connections, one parameter set
bound to both (the 26 Meijaard parameters of the benchmark bicycle), a
default experiment and the OSP step-size annotation.  Each FMU bundles the
physics package ``fmu_src/bicycle`` as a project folder; the adapter script
imports it under a private module name (see ``fmu_src/bicycle_fmu.py``).
FMUs are built with ``needsExecutionTool="false"`` and FMU-state support,
never with interpolated inputs.  Their linux64 binary is the project's FMI
front (``fmu_src/front``), compiled here with the system C compiler, in
front of pythonfmu's binary; the bundled physics package carries its native
kernel (``bicycle/native/_kernel.so``), compiled here too.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from pythonfmu import FmuBuilder

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "fmu_src"


def _load_front_builder() -> object:
    spec = importlib.util.spec_from_file_location("_build_front", SRC / "front" / "build_front.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


front = _load_front_builder()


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
    "Rider": FmuSpec("Rider", "rider_fmu", ("bicycle", "rider")),
}


def _copy_package(name: str, dest: Path) -> Path:
    target = dest / name
    shutil.copytree(SRC / name, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "_kernel.so*"))
    if name == "bicycle":  # its native kernel, compiled for this FMU
        from bicycle import native

        native.build(target / "native" / "_kernel.so")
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
    front.add_front(Path(fmu))
    # pythonfmu leaves the script and its modules imported from the staging
    # folder; drop them so that another build in this process starts clean
    for module in (spec.script, *spec.modules.values()):
        sys.modules.pop(Path(module).stem, None)
    return Path(fmu)


# The rider senses these bicycle outputs (same names on both sides) and drives these inputs.
SENSED = ("x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed")
DRIVEN = ("steerTorque", "driveTorque")


def write_system(out: Path, bicycle: Path, rider: Path) -> Path:
    """Write ``out/BicycleRider.ssp`` connecting the two FMUs."""
    from bicycle.parameters import BenchmarkParameters

    from cosim.ssp import write_ssp

    benchmark = {("lambda" if k == "lam" else k): v
                 for k, v in BenchmarkParameters.benchmark().to_dict().items()}
    connections = [("bicycle", n, "rider", n) for n in SENSED]
    connections += [("rider", n, "bicycle", n) for n in DRIVEN]
    return write_ssp(out / "BicycleRider.ssp", {"bicycle": bicycle, "rider": rider}, connections,
                     parameter_set=benchmark, start_time=0.0, stop_time=10.0, step_size=0.01,
                     description="A rider FMU balancing and steering the nonlinear bicycle FMU")


def build_all(out: Path) -> dict[str, Path]:
    """Both FMUs and the system package; returns name -> path."""
    built = {name: build(spec, out) for name, spec in FMUS.items()}
    built["BicycleRider"] = write_system(out, built["Bicycle"], built["Rider"])
    return built


def main(argv: list[str] | None = None) -> int:
    """Build the FMUs (and, when both are built, the SSP package) and print their paths."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "dist", help="output folder (default: dist)")
    parser.add_argument("--only", nargs="+", choices=sorted(FMUS), help="build only these FMUs")
    args = parser.parse_args(argv)
    if args.only:
        for name in args.only:
            print(build(FMUS[name], args.out))
    else:
        for path in build_all(args.out).values():
            print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
