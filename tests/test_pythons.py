"""One Bicycle.fmu and one Rider.fmu on every CPython from 3.9 to 3.13 the machine has.

For each version (skipped, saying why, where the machine has none): a new
virtual environment with numpy only, from the package registry (no
pythonfmu: the FMUs carry their own).  With that environment active and
nothing else (``env -i``), the project's C host (tests/host/fmi_host.c) runs
both FMUs, which must say they run on that version, with the same results as
fmpy on the Python running the tests to 1e-12.  Then fmpy is installed into
the environment and rides the lane change through both FMUs
(tests/support/lane_change_by_hand.py), with the same rows as the Python running the
tests gives to 1e-12.
"""

from __future__ import annotations

import glob
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support.c_host import CASES, fmpy_rows, run_host


pytestmark = [pytest.mark.integration, pytest.mark.slow]

HERE = Path(__file__).parent
VERSIONS = ("3.9", "3.10", "3.11", "3.12", "3.13")


def cpython(version: str) -> Path | None:
    """A CPython of this version on the machine: pyenv's newest, else the system's."""
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv"))
    found = sorted(glob.glob(str(pyenv / "versions" / f"{version}.*" / "bin" / f"python{version}")),
                   key=lambda p: [int(x) for x in re.findall(r"\d+", Path(p).parents[1].name)])
    for candidate in [*reversed(found), f"/usr/bin/python{version}", f"/usr/local/bin/python{version}"]:
        if Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return Path(candidate)
    return None


def pip(python: Path, *packages: str) -> None:
    done = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                           *packages], capture_output=True, text=True, timeout=900, check=False)
    if done.returncode != 0:
        pytest.skip(f"cannot install {' '.join(packages)} into {python}: {done.stderr.strip()[-300:]}")


@pytest.fixture(scope="module", params=VERSIONS)
def venv(request, tmp_path_factory) -> tuple[Path, str]:
    """A new virtual environment of CPython ``request.param`` with numpy only, and its full version."""
    base = cpython(request.param)
    if base is None:
        pytest.skip(f"no CPython {request.param} on this machine")
    folder = tmp_path_factory.mktemp(f"py{request.param}")
    done = subprocess.run([str(base), "-m", "venv", str(folder)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"{base} cannot make a virtual environment: {done.stderr.strip()[-300:]}")
    pip(folder / "bin" / "python", "numpy")
    listed = subprocess.run([str(folder / "bin" / "python"), "-m", "pip", "list", "--format=freeze"],
                            capture_output=True, text=True, check=True).stdout
    assert "pythonfmu" not in listed.lower()
    full = subprocess.run([str(folder / "bin" / "python"), "-c", "import platform; print(platform.python_version())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    return folder, full


@pytest.fixture(scope="module")
def extracted(fmus, tmp_path_factory) -> dict[str, Path]:
    folders = {}
    for name in CASES:
        folders[name] = tmp_path_factory.mktemp(name)
        with zipfile.ZipFile(fmus[name]) as z:
            z.extractall(folders[name])
    return folders


@pytest.fixture(scope="module")
def reference(fmus) -> dict[str, np.ndarray]:
    """Each FMU's case through fmpy on the Python running the tests."""
    return {name: fmpy_rows(fmus[name], name) for name in CASES}


def test_the_c_host_runs_both_fmus_on_this_python(host, venv, fmus, extracted, reference):
    folder, version = venv
    for name in CASES:
        env = {"VIRTUAL_ENV": str(folder), "PATH": "/usr/bin:/bin", "FMI_HOST_LOGGING": "1"}  # env -i, venv active
        done = run_host(host, name, fmus[name], extracted[name], env)
        assert done.returncode == 0, done.stderr[-3000:]
        runs_on = [line for line in done.stderr.splitlines() if "the slave runs on" in line]
        assert runs_on, done.stderr[-2000:]
        assert f"the slave runs on CPython {version}, {folder / 'bin' / 'python'} (" in runs_on[0]
        ours = np.loadtxt(done.stdout.splitlines(), delimiter=",")
        np.testing.assert_allclose(ours[:, 1:], reference[name], rtol=1e-12, atol=1e-12, err_msg=name)


def test_fmpy_on_this_python_rides_the_lane_change_as_here(venv, fmus):
    python = venv[0] / "bin" / "python"
    pip(python, "fmpy")
    dist = fmus["Bicycle"].parent
    script = str(HERE / "support" / "lane_change_by_hand.py")
    theirs = subprocess.run([str(python), script, str(dist)], capture_output=True, text=True, timeout=600,
                            check=False)
    assert theirs.returncode == 0, theirs.stderr[-3000:]
    ours = subprocess.run([sys.executable, script, str(dist)], capture_output=True, text=True, timeout=600,
                          check=True)
    a = np.loadtxt(theirs.stdout.splitlines(), delimiter=",")
    b = np.loadtxt(ours.stdout.splitlines(), delimiter=",")
    assert a.shape == b.shape == (1001, b.shape[1])
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    assert abs(a[-1, 2] - 3.5) < 0.03  # the bicycle's y: the lane change was ridden
