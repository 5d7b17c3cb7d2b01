"""Build the project's FMUs with pythonfmu, and the system package that connects them.

The code behind ``python build_fmu.py`` (a checkout) and ``bicycle-cosim
build`` (an installed package): :func:`build_all` writes ``Bicycle.fmu``,
``Rider.fmu`` and ``BicycleRider.ssp`` into a folder.  The SSP package
(SSP 1.0) holds both FMUs as the components ``bicycle`` and ``rider``, all
connections, one parameter set bound to both (the 26 Meijaard parameters of
the benchmark bicycle), a default experiment and the OSP step-size
annotation.  Each FMU bundles its model (``models/<model>.py``) and the
slave base class (``slave/``) as the package ``<prefix>_fmi`` (e.g.
``bicycle_fmu_fmi``), and the physics package ``bicycle`` as a project
folder, which the model imports under a private module name (see
``models/bicycle_fmu.py``).  FMUs are built with
``needsExecutionTool="false"`` and FMU-state support, never with
interpolated inputs.  Their linux64 binary is the project's FMI front
(``front/``), compiled here with the system C compiler (:mod:`.front`), in
front of pythonfmu's binary; the bundled physics package carries its native
kernel (``bicycle/native/_kernel.so``), compiled here too.

Where the sources come from (:data:`SOURCES`, :func:`package_folder`): the
FMUs' scripts, models, slave base class and the front from this package's
own folder (``fmu_src/fmi`` in a checkout, ``bicycle_fmi`` when installed);
the packages an FMU bundles (``bicycle``, ``rider``) from wherever Python
imports them (in a checkout's editable install: ``fmu_src/bicycle``,
``fmu_src/rider``).  The FMUs are the same either way.
"""

from __future__ import annotations

import fnmatch
import hashlib
import importlib
import os
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from pythonfmu import FmuBuilder

from . import documentation, front, reproducible

__all__ = ["DRIVEN", "FMUS", "SENSED", "SOURCES", "FmuSpec", "build", "build_all", "copy_slave_package",
           "finish", "package_folder", "source_digest", "write_system"]

HERE = Path(__file__).resolve().parent
# the FMI layer's folder: fmu_src/fmi in a checkout, the installed package bicycle_fmi
SOURCES = HERE.parent
# the checkout the sources are in (None when installed): its pyproject and last commit
CHECKOUT = SOURCES.parent.parent if (SOURCES.parent.parent / "pyproject.toml").is_file() else None
# never bundled: caches and the host's own kernels
_IGNORED = ("__pycache__", "*.pyc", "_kernel.so*", "_rider_kernel.so*")


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: the script pythonfmu loads, its model and the packages it bundles.

    The model (``models/<model>.py``) and the slave base class (``slave/``)
    go in as the package ``<prefix>_fmi``, so that no two FMUs share a
    module name.
    """

    name: str
    prefix: str
    model: str
    packages: tuple[str, ...]

    @property
    def script(self) -> str:
        """The script pythonfmu loads (in ``models/``)."""
        return f"{self.prefix}.py"

    @property
    def fmi_package(self) -> str:
        """The name of the FMI package inside the FMU."""
        return f"{self.prefix}_fmi"

    @property
    def fmi_files(self) -> tuple[str, ...]:
        """The files of this package's folder that the FMU's FMI package holds."""
        slave = sorted(p.relative_to(SOURCES).as_posix() for p in (SOURCES / "slave").glob("*.py"))
        return ("__init__.py", *slave, "models/__init__.py", f"models/{self.model}.py")


FMUS = {
    "Bicycle": FmuSpec("Bicycle", "bicycle_fmu", "bicycle", ("bicycle",)),
    "Rider": FmuSpec("Rider", "rider_fmu", "rider", ("bicycle", "rider")),
}


def copy_slave_package(dest: Path, name: str) -> Path:
    """Copy the slave base class (``slave/``) into ``dest`` as the package ``name``, for an FMU of one's own.

    A pythonfmu slave built on :class:`FmiSlave` imports it there by that
    name (``from <name> import FmiSlave``); the package imports only
    relatively, so any name that no other FMU uses will do.
    """
    target = dest / name
    target.mkdir(parents=True, exist_ok=True)
    for source in sorted((SOURCES / "slave").glob("*.py")):
        shutil.copy2(source, target / source.name)
    return target


def package_folder(name: str) -> Path:
    """The folder of the package ``name`` as Python imports it (the one an FMU bundles)."""
    return Path(importlib.import_module(name).__file__).resolve().parent


def _package_files(folder: Path) -> list[Path]:
    """The files of a package that an FMU bundles (what :func:`_copy_package` copies)."""
    return sorted(p for p in folder.rglob("*") if p.is_file() and not any(
        fnmatch.fnmatch(part, pattern) for part in p.relative_to(folder).parts for pattern in _IGNORED))


def _copy_package(name: str, dest: Path) -> Path:
    target = dest / name
    shutil.copytree(package_folder(name), target, ignore=shutil.ignore_patterns(*_IGNORED))
    if name == "bicycle":  # its native kernel, compiled for this FMU
        from bicycle import native

        native.build(target / "native" / "_kernel.so")
    if name == "rider":  # the control law's native step, compiled for this FMU
        from rider import native as rider_native

        rider_native.build(target / "native" / "_rider_kernel.so")
    return target


def build(spec: FmuSpec, out: Path) -> Path:
    """Build one FMU into ``out`` and return its path."""
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"build_{spec.name}_") as tmp:
        staging = Path(tmp)
        script = staging / spec.script
        shutil.copy2(SOURCES / "models" / spec.script, script)
        files = [_copy_package(p, staging) for p in spec.packages]
        package = staging / spec.fmi_package
        for name in spec.fmi_files:
            (package / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(SOURCES / name, package / name)
        files.append(package)
        fmu = FmuBuilder.build_FMU(
            script, dest=out / f"{spec.name}.fmu", project_files=files,
            needsExecutionTool=False, canGetAndSetFMUstate=True, canSerializeFMUstate=True,
            canInterpolateInputs=False)
    finish(Path(fmu), spec)
    # pythonfmu leaves the script and its modules imported from the staging
    # folder; drop them so that another build in this process starts clean
    for module in list(sys.modules):
        if module == Path(spec.script).stem or module.split(".")[0] == spec.fmi_package:
            del sys.modules[module]
    return Path(fmu)


def finish(fmu: Path, spec: FmuSpec) -> Path:
    """Complete what pythonfmu wrote: metadata, the front, documentation and icon, a reproducible zip.

    The model description gets the project's version, generation tool and
    build time and a GUID derived from its content (:mod:`.reproducible`);
    the front is compiled with that GUID; ``documentation/index.html`` is
    generated from the result's model description and ``model.png`` drawn
    (:mod:`.documentation`); the zip is rewritten with sorted entries and
    fixed time stamps, so the same sources give the same bytes.
    """
    epoch = reproducible.build_time(CHECKOUT)
    version = reproducible.package_version(CHECKOUT)
    entries = reproducible.read_zip(fmu)
    import pythonfmu

    entries["modelDescription.xml"] = reproducible.stamp_model_description(
        entries["modelDescription.xml"], version=version, epoch=epoch,
        tool=f"bicycle-fmu {version} (bicycle_fmi.builder, PythonFMU {pythonfmu.__version__})")
    reproducible.write_zip(fmu, entries, epoch)
    front.add_front(fmu)
    entries = reproducible.read_zip(fmu)
    entries["documentation/index.html"] = documentation.index_html(spec.name, fmu).encode()
    entries["model.png"] = documentation.icon_png(spec.name)
    return reproducible.write_zip(fmu, entries, epoch)


# The rider senses these bicycle outputs (same names on both sides) and drives these inputs.
SENSED = ("x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed")
DRIVEN = ("steerTorque", "driveTorque")


def write_system(out: Path, bicycle: Path, rider: Path) -> Path:
    """Write ``out/BicycleRider.ssp`` connecting the two FMUs."""
    from bicycle.parameters import BenchmarkParameters
    from bicycle_fmi.system.write import write_ssp

    benchmark = {("lambda" if k == "lam" else k): v
                 for k, v in BenchmarkParameters.benchmark().to_dict().items()}
    connections = [("bicycle", n, "rider", n) for n in SENSED]
    connections += [("rider", n, "bicycle", n) for n in DRIVEN]
    ssp = write_ssp(out / "BicycleRider.ssp", {"bicycle": bicycle, "rider": rider}, connections,
                    parameter_set=benchmark, start_time=0.0, stop_time=10.0, step_size=0.01,
                    description="A rider FMU balancing and steering the nonlinear bicycle FMU")
    # the same entries with the build's time stamp, sorted; the FMUs stay stored, as written
    with zipfile.ZipFile(ssp) as archive:
        stored = tuple(i.filename for i in archive.infolist() if i.compress_type == zipfile.ZIP_STORED)
    return reproducible.write_zip(ssp, reproducible.read_zip(ssp), reproducible.build_time(CHECKOUT), stored)


def build_all(out: Path) -> dict[str, Path]:
    """Both FMUs and the system package; returns name -> path."""
    built = {name: build(spec, out) for name, spec in FMUS.items()}
    built["BicycleRider"] = write_system(out, built["Bicycle"], built["Rider"])
    return built


def _source_files() -> dict[str, Path]:
    """Every file the FMUs and the system package are built from, by a name that does not depend on where."""
    files = {f"fmi/builder/{p.name}": p for p in sorted(HERE.glob("*.py"))}
    files.update({f"fmi/front/{p.name}": p for p in sorted((SOURCES / "front").iterdir()) if p.is_file()})
    for spec in FMUS.values():
        files[f"fmi/models/{spec.script}"] = SOURCES / "models" / spec.script
        files.update({f"fmi/{name}": SOURCES / name for name in spec.fmi_files})
        for name in spec.packages:
            folder = package_folder(name)
            files.update({f"{name}/{p.relative_to(folder).as_posix()}": p for p in _package_files(folder)})
    return files


def source_digest(length: int = 12) -> str:
    """A short hash of the FMUs' sources and of the Python that builds them (it is written into the FMUs).

    Equal digests mean equal FMUs (up to the GUIDs and time stamps pythonfmu
    writes), so a folder of built FMUs can be named by it.
    """
    digest = hashlib.sha256()

    def field(data: bytes) -> None:
        digest.update(len(data).to_bytes(8, "little"))
        digest.update(data)

    for name, path in sorted(_source_files().items()):
        field(name.encode())
        field(path.read_bytes())
    field(os.path.abspath(sys.executable).encode())  # noqa: PTH100 - normalizes .. but keeps the venv link
    field(sys.version.encode())
    return digest.hexdigest()[:length]
