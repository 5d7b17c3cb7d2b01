"""Both FMUs in a host that is not Python: tests/host/fmi_host.c, compiled here.

The host loads the FMU's binary from the extracted archive with nothing set up
for Python (no LD_PRELOAD, no PYTHONPATH, no virtual environment unless the
test activates one): the FMU's front must find and start its Python itself.
"""

from __future__ import annotations

import os
import shutil
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support.c_host import CASES, clean_env, fmpy_rows, run_host

pytestmark = pytest.mark.integration

HERE = Path(__file__).parent


@pytest.fixture(scope="module", params=sorted(CASES))
def extracted(request, fmus, tmp_path_factory) -> tuple[str, Path, Path]:
    folder = tmp_path_factory.mktemp(request.param)
    with zipfile.ZipFile(fmus[request.param]) as z:
        z.extractall(folder)
    return request.param, fmus[request.param], folder


def test_runs_without_set_up_and_equals_fmpy(host, extracted):
    name, fmu, folder = extracted
    done = run_host(host, name, fmu, folder, clean_env())
    assert done.returncode == 0, done.stderr[-3000:]
    ours = np.loadtxt(done.stdout.splitlines(), delimiter=",")
    rows = fmpy_rows(fmu, name)
    assert ours.shape == (len(rows), len(CASES[name][0]) + 1)
    np.testing.assert_allclose(ours[:, 1:], rows, rtol=1e-12, atol=1e-12)


def test_runs_with_a_virtual_environment_active(host, extracted):
    name, fmu, folder = extracted
    venv = Path(sys.prefix)
    if venv == Path(sys.base_prefix):
        pytest.skip("the tests do not run in a virtual environment")
    env = clean_env(VIRTUAL_ENV=str(venv))
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    done = run_host(host, name, fmu, folder, env, stop=0.1)
    assert done.returncode == 0, done.stderr[-3000:]


def test_runs_with_the_python_named_by_the_documented_variable(host, extracted):
    name, fmu, folder = extracted
    done = run_host(host, name, fmu, folder, clean_env(BICYCLE_FMU_PYTHON=sys.executable), stop=0.1)
    assert done.returncode == 0, done.stderr[-3000:]


def test_no_usable_python_is_one_logged_line_and_null(host, extracted, tmp_path):
    name, fmu, folder = extracted
    missing = tmp_path / "no" / "python"
    done = run_host(host, name, fmu, folder, clean_env(BICYCLE_FMU_PYTHON=str(missing)), stop=0.1)
    assert done.returncode == 3
    logged = [line for line in done.stderr.splitlines() if line.startswith("[host]")]
    assert len(logged) == 1, done.stderr
    assert "no usable Python" in logged[0] and f"BICYCLE_FMU_PYTHON={missing} (not found)" in logged[0]
    assert "fmi2Instantiate returned NULL" in done.stderr


@pytest.mark.slow
def test_no_invalid_memory_access_under_valgrind(host, extracted):
    """Instantiate, step, free, instantiate, free, unload: no invalid read, write or free.

    Uses of uninitialised values are not checked (CPython 3.11 itself reports
    some); tests/host/valgrind.supp names the one loader report left out.
    """
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    name, fmu, folder = extracted
    done = run_host(host, name, fmu, folder, clean_env(), stop=0.2,
                    wrapper=("valgrind", "-q", "--undef-value-errors=no", "--error-exitcode=9",
                             f"--suppressions={HERE / 'host' / 'valgrind.supp'}"))
    assert done.returncode == 0, done.stderr[-5000:]
    assert "Invalid" not in done.stderr
