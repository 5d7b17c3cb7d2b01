"""Build the project's FMUs with pythonfmu, and the system package that connects them.

The code behind ``python -m bicycle_fmi.builder`` (:mod:`.command`; in a
checkout also ``python build_fmu.py``) and ``bicycle-cosim build``:
:func:`build_all` writes ``Bicycle.fmu``,
``Rider.fmu``, ``BicycleRider.ssp`` and the other systems of
:data:`SYSTEMS` into a folder.  Each SSP package (SSP 1.0) holds both FMUs
as the components ``bicycle`` and ``rider``, all connections, one parameter
set bound to both (the 26 Meijaard parameters of the benchmark bicycle),
each component's values of the scenario it rides (``BicycleRider.ssp``: the
lane change), a default experiment and the OSP step-size annotation.  Each
FMU bundles its model (``models/<model>.py``) and the slave base class
(``slave/``) as the package ``<prefix>_fmi`` (e.g. ``bicycle_fmu_fmi``),
and the physics package ``bicycle`` as a project
folder, which the model imports under a private module name (see
``models/bicycle_fmu.py``).  FMUs are built with
``needsExecutionTool="false"`` and FMU-state support, never with
interpolated inputs.  Their linux64 binary is the project's FMI front
(``front/``), compiled here with the system C compiler (:mod:`.front`), in
front of pythonfmu's binary; each bundled package carries its native
kernels (``native_kernels.KERNELS``: ``bicycle/native/_kernel.so``,
``rider/native/_rider_kernel.so``), compiled here too, with the kernels'
helper beside them as ``_kernels.py`` (``native_kernels``' own file).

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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import native_kernels
from pythonfmu import FmuBuilder

from . import documentation, front, reproducible

__all__ = ["DRIVEN", "FMUS", "SENSED", "SOURCES", "SYSTEMS", "FmuSpec", "build", "build_all",
           "copy_slave_package", "finish", "package_folder", "source_digest", "write_system"]

HERE = Path(__file__).resolve().parent
# the FMI layer's folder: fmu_src/fmi in a checkout, the installed package bicycle_fmi
SOURCES = HERE.parent
# the checkout the sources are in (None when installed): its pyproject and last commit
CHECKOUT = SOURCES.parent.parent if (SOURCES.parent.parent / "pyproject.toml").is_file() else None
# never bundled: caches (and the host's own kernels, :func:`_ignored`)
_CACHES = ("__pycache__", "*.pyc")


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


def _kernels(name: str) -> dict[Path, native_kernels.Kernel]:
    """The native kernels of the package ``name``, by their folder relative to it."""
    return {Path(*package.split(".")[1:]): importlib.import_module(package).KERNEL
            for package in native_kernels.KERNELS if package.split(".")[0] == name}


def _ignored(name: str) -> tuple[str, ...]:
    """What an FMU never takes of the package ``name``: caches, the host's kernels (and temporaries)."""
    return (*_CACHES, *(f"{kernel.name}*" for kernel in _kernels(name).values()))


def _package_files(name: str) -> list[Path]:
    """The files of the package ``name`` that an FMU bundles (what :func:`_copy_package` copies)."""
    folder, ignored = package_folder(name), _ignored(name)
    return sorted(p for p in folder.rglob("*") if p.is_file() and not any(
        fnmatch.fnmatch(part, pattern) for part in p.relative_to(folder).parts for pattern in ignored))


def _copy_package(name: str, dest: Path) -> Path:
    """Copy the package into ``dest``, with its kernels compiled for this FMU and their helper beside them.

    The helper (``native_kernels``) goes in as each kernel's ``_kernels.py``, where the package imports it
    relatively: the FMU imports no module of the project by its global name.
    """
    target = dest / name
    shutil.copytree(package_folder(name), target, ignore=shutil.ignore_patterns(*_ignored(name)))
    for folder, kernel in _kernels(name).items():
        kernel.build(target / folder / kernel.name)
        shutil.copy2(native_kernels.__file__, target / folder / "_kernels.py")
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
        path, imported = list(sys.path), set(sys.modules)
        try:
            fmu = FmuBuilder.build_FMU(
                script, dest=out / f"{spec.name}.fmu", project_files=files,
                needsExecutionTool=False, canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                canInterpolateInputs=False)
        finally:
            sys.path[:] = path  # pythonfmu leaves the staging folder on it
    _forget_removed(imported)
    finish(Path(fmu), spec)
    return Path(fmu)


def _forget_removed(imported: set[str]) -> None:
    """Forget the modules imported since ``imported`` whose files are gone (the build's temporary folders).

    pythonfmu leaves the script, the FMU's packages and their private names (``bicycle_fmu__bicycle``)
    imported from the staging folder and its own; another build, or an FMU run, in this process would
    find them there.
    """
    for name in set(sys.modules) - imported:
        file = getattr(sys.modules[name], "__file__", None)
        if file and not Path(file).exists():
            del sys.modules[name]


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


# What the shipped system packages ride, so that a tool that opens one rides it with no edits: the
# values the bundled scenarios (cosim/scenarios/<name>.toml) set, component by component, and their stop
# times.  BicycleRider.ssp rides the lane change; BicycleRider-<name>.ssp the others.  The straight push
# is not among them: its push is a disturbance in time, which an SSP's parameters cannot carry.
# tests/test_ssp.py checks that these values are the scenarios'.
SYSTEMS: dict[str, tuple[str, float, dict[str, dict[str, float | int]]]] = {
    "BicycleRider": ("lane-change", 10.0, {
        "bicycle": {"speed_start": 5.0},
        "rider": {"maneuver": 1, "targetSpeed": 5.0, "laneOffset": 3.5, "maneuverStart": 1.0}}),
    "BicycleRider-slalom": ("slalom", 15.0, {
        "bicycle": {"speed_start": 5.0},
        "rider": {"maneuver": 3, "targetSpeed": 5.0, "slalomAmplitude": 1.0, "slalomWavelength": 20.0,
                  "maneuverStart": 1.0}}),
    "BicycleRider-steady-turn": ("steady-turn", 20.0, {
        "bicycle": {"speed_start": 4.0},
        "rider": {"maneuver": 2, "targetSpeed": 4.0, "turnRadius": 10.0, "maneuverStart": 1.0}}),
    "BicycleRider-slow-balance": ("slow-balance", 10.0, {
        "bicycle": {"speed_start": 2.0, "roll_start": 0.05},
        "rider": {"maneuver": 0, "targetSpeed": 2.0}}),
}
_DESCRIPTIONS = {
    "lane-change": "a lane change of 3.5 m to the left at 5 m/s, starting at t = 1 s",
    "slalom": "a slalom at 5 m/s: 1 m amplitude, 20 m wavelength",
    "steady-turn": "a steady left turn of 10 m radius at 4 m/s",
    "slow-balance": "balancing at 2 m/s, where the bicycle alone is unstable, from a lean of 0.05 rad",
}


def write_system(out: Path, bicycle: Path, rider: Path, name: str = "BicycleRider") -> Path:
    """Write ``out/<name>.ssp`` connecting the two FMUs, with the parameters of :data:`SYSTEMS` ``[name]``.

    The package binds the 26 Meijaard parameters of the benchmark bicycle
    to both components (``resources/parameters.ssv``), then each
    component's values of the scenario (``resources/<scenario>-<component>.ssv``).
    """
    from bicycle.parameters import BenchmarkParameters
    from bicycle_fmi.system.write import write_ssp

    scenario, stop_time, values = SYSTEMS[name]
    benchmark = {("lambda" if k == "lam" else k): v
                 for k, v in BenchmarkParameters.benchmark().to_dict().items()}
    connections = [("bicycle", n, "rider", n) for n in SENSED]
    connections += [("rider", n, "bicycle", n) for n in DRIVEN]
    ssp = write_ssp(out / f"{name}.ssp", {"bicycle": bicycle, "rider": rider}, connections,
                    parameter_set=benchmark, start_time=0.0, stop_time=stop_time, step_size=0.01,
                    description=f"A rider FMU balancing and steering the nonlinear bicycle FMU: "
                                f"{_DESCRIPTIONS[scenario]}",
                    system_name="BicycleRider",
                    more_sets=[(f"{scenario}-{component}", settings, [component])
                               for component, settings in values.items()])
    # the same entries with the build's time stamp, sorted; the FMUs stay stored, as written
    with zipfile.ZipFile(ssp) as archive:
        stored = tuple(i.filename for i in archive.infolist() if i.compress_type == zipfile.ZIP_STORED)
    return reproducible.write_zip(ssp, reproducible.read_zip(ssp), reproducible.build_time(CHECKOUT), stored)


def build_all(dist: str | Path = "dist", only: Sequence[str] | None = None, cross_check: Path | None = None,
              fmucheck: str | None = None) -> dict[str, Path]:
    """Build the FMUs and the system packages into ``dist``; returns name -> path of everything written.

    Parameters
    ----------
    dist : str or Path
        The folder to write into (created).
    only : sequence of str, optional
        Build only these FMUs (names of :data:`FMUS`), and no system package.  None: both FMUs and
        every system package of :data:`SYSTEMS`.
    cross_check : Path, optional
        Also write the FMUs built as an FMI cross-check submission under this folder
        (:func:`.cross_check.write_cross_check`); its folders are returned as ``"<name> cross-check"``.
    fmucheck : str, optional
        The FMU Compliance Checker the cross-check runs.  None: ``$FMUCHECK``, else ``fmuCheck`` or
        ``fmuCheck.linux64`` on PATH; without one the ``_cc`` log and results are left out and the
        ReadMe says so.

    Raises
    ------
    ValueError
        ``only`` names no FMU of :data:`FMUS`.
    """
    dist = Path(dist)
    unknown = [name for name in only or () if name not in FMUS]
    if unknown:
        msg = f"only = {unknown[0]!r}: not an FMU of this project (one of {', '.join(FMUS)})"
        raise ValueError(msg)
    built = {name: build(FMUS[name], dist) for name in (only or FMUS)}
    if not only:
        for name in SYSTEMS:
            built[name] = write_system(dist, built["Bicycle"], built["Rider"], name)
    if cross_check is not None:
        from . import cross_check as submission  # numpy and fmpy: only where a cross-check is written

        checker = (fmucheck or os.environ.get("FMUCHECK") or shutil.which("fmuCheck")
                   or shutil.which("fmuCheck.linux64"))
        fmus = {name: built[name] for name in FMUS if name in built}
        version = reproducible.package_version(CHECKOUT)
        folders = submission.write_cross_check(Path(cross_check), fmus, version, checker)
        built.update({f"{name} cross-check": folder for name, folder in folders.items()})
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
            files.update({f"{name}/{p.relative_to(folder).as_posix()}": p for p in _package_files(name)})
    files["native_kernels/__init__.py"] = Path(native_kernels.__file__)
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
