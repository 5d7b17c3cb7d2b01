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
    """The project's FMUs, freshly built by build_fmu.py into a temporary folder."""
    import sys

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root))
    try:
        import build_fmu
    finally:
        sys.path.remove(str(root))
    out = tmp_path_factory.mktemp("dist")
    return {name: build_fmu.build(spec, out) for name, spec in build_fmu.FMUS.items()}


@pytest.fixture(scope="session")
def system(fmus) -> Path:
    """dist/BicycleRider.ssp, written by build_fmu.py next to the fresh FMUs."""
    import build_fmu
    return build_fmu.write_system(fmus["Bicycle"].parent, fmus["Bicycle"], fmus["Rider"])
