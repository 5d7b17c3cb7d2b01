"""Shared fixtures: the test data folder and the published reference sets."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

DATA_DIR = Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """Folder of the tests' reference data (each file cites its published source)."""
    return DATA_DIR


@pytest.fixture(scope="session")
def meijaard2007(data_dir: Path) -> dict:
    """Meijaard et al. (2007): Table 1, canonical matrices, Table 2."""
    return json.loads((data_dir / "meijaard2007.json").read_text())


@pytest.fixture(scope="session")
def basu_mandal2007(data_dir: Path) -> dict:
    """Basu-Mandal et al. (2007), Table 1: a nonlinear state and its accelerations."""
    return json.loads((data_dir / "basu_mandal2007.json").read_text())


@pytest.fixture(scope="session")
def fmi2_schema_errors():
    """Check an FMU's modelDescription.xml against fmpy's bundled FMI 2.0 XSD; list the errors."""
    import zipfile

    import fmpy
    from lxml import etree

    xsd = Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))

    def errors(fmu: Path) -> list[str]:
        with zipfile.ZipFile(fmu) as z:
            doc = etree.fromstring(z.read("modelDescription.xml"))
        return [] if schema.validate(doc) else [str(e) for e in schema.error_log]

    return errors


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """The project's FMUs, freshly built by the builder (bicycle_fmi.builder) into a temporary folder."""
    from bicycle_fmi import builder

    out = tmp_path_factory.mktemp("dist")
    return {name: builder.build(spec, out) for name, spec in builder.FMUS.items()}


@pytest.fixture(scope="session")
def extracted_bicycle(fmus, tmp_path_factory) -> tuple[Path, Path]:
    """Bicycle.fmu and the folder it is extracted into, for the C hosts (tests/support/c_host.py)."""
    import zipfile

    folder = tmp_path_factory.mktemp("Bicycle")
    with zipfile.ZipFile(fmus["Bicycle"]) as z:
        z.extractall(folder)
    return fmus["Bicycle"], folder


@pytest.fixture(scope="session")
def system(fmus) -> Path:
    """dist/BicycleRider.ssp, written by the builder next to the fresh FMUs."""
    from bicycle_fmi import builder

    return builder.write_system(fmus["Bicycle"].parent, fmus["Bicycle"], fmus["Rider"])


@pytest.fixture(scope="module")
def workdir(tmp_path_factory, system) -> Path:
    """A fresh folder (one per test module) with dist/ holding the freshly built system package."""
    folder = tmp_path_factory.mktemp("work")
    (folder / "dist").mkdir()
    (folder / "dist" / "BicycleRider.ssp").write_bytes(Path(system).read_bytes())
    return folder


def run_cli(*args: str, cwd: Path, env: dict[str, str] | None = None, timeout: float = 600):
    """``python -m cosim ARGS`` in ``cwd``; the completed process (stdout and stderr as text)."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=timeout, check=False)


def in_a_small_filesystem(script: str, size: str = "200k") -> subprocess.CompletedProcess:
    """``sh -c script`` in a private mount namespace where $SMALL is a new tmpfs of ``size``."""
    import os
    import shutil
    import subprocess

    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1)")
    prefix = ["unshare", "--mount"] + ([] if os.geteuid() == 0 else ["--map-root-user"])
    probe = subprocess.run([*prefix, "true"], capture_output=True, check=False)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a mount namespace here: {probe.stderr.decode().strip()}")
    script = (f'SMALL=$(mktemp -d) && mount -t tmpfs -o size={size} tmpfs "$SMALL" && export SMALL && '
              f'( {script} ); status=$?; umount "$SMALL"; rmdir "$SMALL"; exit $status')
    return subprocess.run([*prefix, "sh", "-c", script], capture_output=True, text=True, check=False, timeout=600)


def energy_drift(params, t_end: float) -> float:
    """Relative change of the total energy over an unforced ride of ``t_end`` s (roll 0.05 rad, 5 m/s)."""
    from bicycle.simulator import Simulator

    sim = Simulator.from_start_values(params, roll=0.05, speed=5.0, tolerance=1e-10)
    before = sim.outputs()
    assert sim.advance(t_end).status == "ok"
    after = sim.outputs()
    e0 = before["kinetic_energy"] + before["potential_energy"]
    e1 = after["kinetic_energy"] + after["potential_energy"]
    return abs(e1 - e0) / abs(e0)


@pytest.fixture(scope="session")
def host(tmp_path_factory) -> Path:
    """The project's C host (tests/host/fmi_host.c, :func:`support.c_host.build_host`), built once per session."""
    import os

    from support.c_host import build_host

    built = build_host(tmp_path_factory.mktemp("host"))
    if built is None:
        pytest.skip(f"no C compiler ({os.environ.get('CC', 'cc')}) to build the test host")
    return built
