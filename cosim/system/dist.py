"""Where a run finds the built FMUs and system package, and the per-user cache it builds them into.

:func:`find_system` (a system package) and :func:`find_fmu` (one of the
FMUs, e.g. for a loop of one's own on fmpy) look, in this order:

1. in an explicit ``dist`` folder (``--dist DIR``): the package must be
   there, else an error;
2. in ``dist/`` of the current folder (where ``python build_fmu.py`` and
   ``bicycle-cosim build`` write);
3. in the cache folder :func:`cache_folder`,
   ``$XDG_CACHE_HOME/bicycle-fmu/<version>-<digest>/`` (``~/.cache`` when
   ``XDG_CACHE_HOME`` is unset), where ``<digest>`` is a short hash of the
   FMUs' sources and of the Python that builds them, so that a new version
   or an edited source gets a new folder;

and where none holds it, builds the FMUs and the package into the cache
(once: later runs find them there), saying so in one line on stderr.  The
build goes into a temporary folder next to the cache folder, renamed to it
when complete: two runs that start at once both build, the first rename
wins, and neither sees a half-written folder.

The building itself is the project's builder (``bicycle_fmi.builder``, the
code behind ``python -m bicycle_fmi.builder``); this module only calls it.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from types import ModuleType

from native_kernels import cache_root  # the kernels' cache is under it too

from cosim.errors import CosimError

__all__ = ["DIST", "build_dist", "cache_folder", "cache_root", "find_fmu", "find_system", "system_path",
           "version"]

# the FMUs' builder (bicycle_fmi.builder: pythonfmu, the front's compiler) is imported where the FMUs are
# built (start-up time; where it cannot be imported, one line says so)

DIST = Path("dist")  # the folder ./dist looked in second, and what build_dist writes by default
_DISTRIBUTION = "bicycle-fmu"


def _builder() -> ModuleType:
    try:
        from bicycle_fmi import builder
    except ImportError as err:
        msg = (f"the FMU builder cannot be imported ({err}); reinstall the project "
               "(pip install .), or in a checkout build with: python build_fmu.py")
        raise CosimError(msg) from err
    return builder


def version() -> str:
    """The installed distribution's version (``0+unknown`` for a checkout that is not installed)."""
    try:
        return metadata.version(_DISTRIBUTION)
    except metadata.PackageNotFoundError:  # a checkout that is not installed
        return "0+unknown"


def cache_folder() -> Path:
    """The cache folder for the FMUs of this version, these sources and this Python."""
    return cache_root() / f"{version()}-{_builder().source_digest()}"


def build_dist(folder: str | Path = DIST, **options: object) -> dict[str, Path]:
    """Build both FMUs and the system package into ``folder``; returns name -> path.

    What ``bicycle-cosim build`` runs: the builder's ``build_all`` (``python -m
    bicycle_fmi.builder``), given ``options`` (``only``, ``cross_check``,
    ``fmucheck``).  A build that fails (no C compiler, an unwritable folder,
    ...) raises :class:`CosimError` with the builder's message.
    """
    builder = _builder()
    try:
        return builder.build_all(Path(folder), **options)
    except (RuntimeError, OSError) as err:
        msg = f"building the FMUs into {folder} failed: {err}"
        raise CosimError(msg) from err


def _build_into_cache(folder: Path) -> None:
    folder.parent.mkdir(parents=True, exist_ok=True)
    sys.stderr.write(f"building the FMUs into {folder} (once) ...\n")
    sys.stderr.flush()
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".tmp", dir=folder.parent))
    try:
        build_dist(tmp)
        try:
            tmp.rename(folder)
        except OSError:  # another run's build got there first: use that one
            if not folder.is_dir():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # gone already where the rename succeeded


def find_system(dist: str | Path | None, name: str) -> Path:
    """The system package ``name`` (e.g. ``BicycleRider.ssp``), looked for as the module says.

    Parameters
    ----------
    dist : path or None
        An explicit folder of built FMUs, which must hold ``name``; None
        looks in ``./dist``, then in the cache, and builds into the cache.
    name : str
        The package's file name; an absolute path is that file, wherever
        ``dist`` points.

    Returns
    -------
    Path
        The package's path.

    Raises
    ------
    CosimError
        ``name`` is not in the explicit folder, or the build failed, or the
        build did not write ``name`` (a scenario naming another system).
    """
    return _find(dist, name, "system")


def system_path(name: str, ssp: str | Path | None = None, dist: str | Path | None = None) -> Path:
    """The system package a run uses: ``ssp`` if given, else ``name`` as :func:`find_system` finds it."""
    path = Path(ssp) if ssp else find_system(dist, name)
    if not path.is_file():
        msg = f"system {path} not found"
        raise CosimError(msg)
    return path


def find_fmu(name: str = "Bicycle.fmu", dist: str | Path | None = None) -> Path:
    """One of the built FMUs (``Bicycle.fmu`` or ``Rider.fmu``), looked for as :func:`find_system` looks.

    Parameters
    ----------
    name : str
        The FMU's file name.
    dist : path or None
        An explicit folder of built FMUs, which must hold it; None: ``./dist``,
        else the per-user cache, built into once.

    Returns
    -------
    Path
        The FMU's path.

    Raises
    ------
    CosimError
        As for :func:`find_system`.
    """
    return _find(dist, name, "FMU")


def _find(dist: str | Path | None, name: str, what: str) -> Path:
    if Path(name).is_absolute():  # a scenario's own file (cosim.engine.scenario resolved it)
        path = Path(name)
        if not path.is_file():
            msg = f"{what} {path} not found"
            raise CosimError(msg)
        return path
    if dist is not None:
        path = Path(dist) / name
        if not path.is_file():
            msg = f"{what} {path} not found (build it with: bicycle-cosim build --dist {dist})"
            raise CosimError(msg)
        return path
    local = DIST / name
    if local.is_file():
        return local
    folder = cache_folder()
    path = folder / name
    if not path.is_file():
        if not folder.exists():
            _build_into_cache(folder)
        if not path.is_file():
            held = ", ".join(sorted(p.name for p in folder.iterdir())) or "nothing"
            msg = (f"{what} {name} not found in {DIST}/ nor in {folder} (which holds {held}; "
                   "remove it to build again)")
            raise CosimError(msg)
    return path
