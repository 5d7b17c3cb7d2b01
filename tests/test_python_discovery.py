"""How a C host's FMU finds its Python (fmu_src/fmi/front/python_find.c), with a PATH made for each case.

Each case puts one Python that is not usable first on PATH and a usable one
after it, and checks the message that names the first with its reason and
that the FMU runs on the second (the front logs which Python it started).
PATH holds the case's folders only (no system Python).  The Python that
built the FMU is always the last candidate; to see the
message for "nothing usable", the case hides it in a private mount namespace
(``unshare --mount``), as a machine without the build's virtual environment
would.  The usable Python is the one running the tests (a virtual
environment with numpy); the Pythons that are not usable are made from it:
a virtual environment without numpy, a wrapper that reports no shared
libpython (its sysconfig data replaced), and a pyenv shim that selects no
version.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest
from support.c_host import clean_env, run_host

pytestmark = pytest.mark.integration

VENV = Path(sys.prefix)
VERSION = f"{sys.version_info.major}.{sys.version_info.minor}"
FULL_VERSION = ".".join(map(str, sys.version_info[:3]))
PREAMBLE = "no usable Python (CPython 3.9 to 3.13 with its shared libpython and numpy) was found; looked at: "


@pytest.fixture(scope="module")
def host(host) -> Path:  # noqa: ANN001 - conftest's host, where these cases have their usable Python
    if VENV == Path(sys.base_prefix):
        pytest.skip("the tests do not run in a virtual environment (the usable Python of these cases)")
    return host


@pytest.fixture(scope="module")
def bicycle(extracted_bicycle) -> tuple[Path, Path]:
    return extracted_bicycle


@pytest.fixture(scope="module")
def pythons(tmp_path_factory) -> dict[str, Path]:
    """Folders for PATH: usable (the tests' venv), without numpy (a bare venv), without a shared libpython."""
    root = tmp_path_factory.mktemp("pythons")
    usable = VENV / "bin"
    # a virtual environment of the same base Python, without numpy (and without pip: nothing installed)
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root / "bare")], check=True)
    bare = root / "bare" / "bin"
    # a Python whose sysconfig says its libpython is nowhere, as a static build's does
    static = root / "static"
    static.mkdir()
    data = dict(sysconfig.get_config_vars())
    data.update(LIBDIR="/nonexistent/lib", INSTSONAME=f"libpython{VERSION}.a", LDLIBRARY=f"libpython{VERSION}.a",
                Py_ENABLE_SHARED=0, MULTIARCH="")
    (static / "_static_sysconfigdata.py").write_text(f"build_time_vars = {data!r}\n")
    real = Path(sys.base_prefix) / "bin" / f"python{VERSION}"
    # (the probe's -E would hide PYTHONPATH from it: this Python reads its environment whatever it is told)
    (static / "python3").write_text(textwrap.dedent(f"""\
        #!/bin/sh
        [ "$1" = -E ] && shift
        PYTHONPATH={static} _PYTHON_SYSCONFIGDATA_NAME=_static_sysconfigdata exec {real} "$@"
        """))
    (static / "python3").chmod(0o755)
    return {"usable": usable, "bare": bare, "static": static, "real": real}


def with_numpy(folder: Path) -> Path:
    """A new virtual environment of the tests' base Python that sees the tests' packages (numpy) by a .pth."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True)
    site = folder / "lib" / f"python{VERSION}" / "site-packages"
    (site / "tests_packages.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return folder


def shim(folder: Path, pyenv_root: Path) -> Path:
    """A pyenv shim (as `pyenv rehash` writes them) whose pyenv selects no version that has the program."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "python3"
    path.write_text(textwrap.dedent(f"""\
        #!/bin/bash
        set -e
        program="${{0##*/}}"
        export PYENV_ROOT="{pyenv_root}"
        echo "pyenv: $program: command not found" >&2
        exit 127
        """))
    path.chmod(0o755)
    return path


def run(host: Path, bicycle: tuple[Path, Path], path: list[Path], *, hide_build: bool = False,
        **env: str) -> subprocess.CompletedProcess:
    """The Bicycle FMU for 0.05 s in the C host with this PATH (and the build's Python hidden)."""
    fmu, folder = bicycle
    environment = clean_env(FMI_HOST_LOGGING="1", **env)
    environment["PATH"] = os.pathsep.join(map(str, path)) or str(folder)  # these folders only
    environment.pop("PYENV_ROOT", None)
    wrapper: tuple[str, ...] = ()
    if hide_build:
        unshare, mount = shutil.which("unshare"), shutil.which("mount")
        if unshare is None or mount is None:
            pytest.skip("no unshare and mount to hide the building Python")
        empty = folder.parent / "empty"
        empty.mkdir(exist_ok=True)
        wrapper = (unshare, "--mount", "/bin/sh", "-c", f'{mount} --bind {empty} {VENV} && exec "$@"', "sh")
    done = run_host(host, "Bicycle", fmu, folder, environment, stop=0.05, wrapper=wrapper)
    if hide_build and done.returncode not in (0, 3):
        pytest.skip(f"cannot hide the building Python in a private mount namespace: {done.stderr.strip()}")
    return done


def logged(done: subprocess.CompletedProcess) -> list[str]:
    return [line.split(": ", 1)[1] for line in done.stderr.splitlines() if line.startswith("[host]")]


def started_on(done: subprocess.CompletedProcess) -> str:
    """The Python the FMU says it runs on."""
    lines = [line for line in logged(done) if "the slave runs on" in line]
    assert lines, done.stderr
    return lines[0].split("the slave runs on ", 1)[1]


def test_a_python_without_numpy_is_passed_over_and_the_next_taken(host, bicycle, pythons):
    done = run(host, bicycle, [pythons["bare"], pythons["usable"]])
    assert done.returncode == 0, done.stderr
    assert started_on(done).startswith(f"CPython {FULL_VERSION}, {pythons['usable'] / 'python3'} (")


def test_a_python_without_a_shared_libpython_is_passed_over_and_the_next_taken(host, bicycle, pythons):
    done = run(host, bicycle, [pythons["static"], pythons["usable"]])
    assert done.returncode == 0, done.stderr
    assert started_on(done).startswith(f"CPython {FULL_VERSION}, {pythons['usable'] / 'python3'} (")


def test_a_pyenv_shim_first_resolves_to_its_root_s_versions(host, bicycle, pythons, tmp_path):
    pyenv = tmp_path / "pyenv"
    (pyenv / "versions").mkdir(parents=True)
    with_numpy(pyenv / "versions" / FULL_VERSION)  # an installed version (here a venv), with numpy
    shims = pyenv / "shims"
    shim(shims, pyenv)
    done = run(host, bicycle, [shims])
    assert done.returncode == 0, done.stderr
    chosen = pyenv / "versions" / FULL_VERSION / "bin" / "python3"
    assert started_on(done).startswith(f"CPython {FULL_VERSION}, {chosen} (")


def test_nothing_usable_names_every_candidate_and_the_fix_for_the_nearest_miss(host, bicycle, pythons, tmp_path):
    pyenv = tmp_path / "pyenv"
    (pyenv / "versions").mkdir(parents=True)
    shims = pyenv / "shims"
    shim(shims, pyenv)
    done = run(host, bicycle, [shims, pythons["static"], pythons["bare"]], hide_build=True)
    assert done.returncode == 3
    (message,) = [line for line in logged(done) if "no usable Python" in line]
    bare, static = pythons["bare"] / "python3", pythons["static"] / "python3"  # one name of each
    # the build's Python, hidden: a virtual environment that is not there any more
    build = f"the Python that built the FMU: {VENV / 'bin' / 'python'} (not found)"
    assert message == (
        f"{PREAMBLE}{shims / 'python3'} (not a Python 3 that runs: pyenv: python3: command not found); "
        f"{static} (CPython {FULL_VERSION} without a shared libpython (no libpython{VERSION}.so.1.0 in "
        f"/nonexistent/lib)); "
        f"{bare} (CPython {FULL_VERSION} without numpy); {build}. "
        f"Fix: {bare} -m pip install numpy, or set BICYCLE_FMU_PYTHON to a Python with numpy")


def test_nothing_usable_but_a_python_without_shared_libpython(host, bicycle, pythons):
    done = run(host, bicycle, [pythons["static"]], hide_build=True)
    assert done.returncode == 3
    (message,) = [line for line in logged(done) if "no usable Python" in line]
    assert message.endswith(f"Fix: install the shared libpython of {pythons['real']} (Debian: apt install "
                            f"libpython{VERSION}; pyenv: env PYTHON_CONFIGURE_OPTS=--enable-shared pyenv "
                            f"install {VERSION}), or set BICYCLE_FMU_PYTHON to a Python with numpy")


@pytest.mark.parametrize(("value", "reason"), [
    ("/bin/true", "not a Python 3 that runs"),
    ("/bin/sh", "not a Python 3 that runs"),
    ("/tmp", "a directory, not an executable file"),
    ("/nonexistent/python3", "not found"),
])
def test_the_named_python_that_is_no_python(host, bicycle, value, reason):
    done = run(host, bicycle, [], BICYCLE_FMU_PYTHON=value)
    assert done.returncode == 3
    (message,) = [line for line in logged(done) if "no usable Python" in line]
    assert message.startswith(f"{PREAMBLE}BICYCLE_FMU_PYTHON={value} ({reason}")
    assert message.endswith("or set BICYCLE_FMU_PYTHON to another Python (or unset it)")


HOST_WITHOUT_NUMPY = r"""
import ctypes, sys
lib = ctypes.CDLL(sys.argv[1])
LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOGGER), ("allocate", ctypes.c_void_p), ("free", ctypes.c_void_p),
                ("step_finished", ctypes.c_void_p), ("environment", ctypes.c_void_p)]
logged = []
logger = LOGGER(lambda env, name, status, category, message: logged.append((status, message.decode())))
libc = ctypes.CDLL(None)
callbacks = Callbacks(logger, ctypes.cast(libc.calloc, ctypes.c_void_p), ctypes.cast(libc.free, ctypes.c_void_p), None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
c = lib.fmi2Instantiate(b"host", 1, sys.argv[2].encode(), sys.argv[3].encode(), ctypes.byref(callbacks), 0, 0)
print(c is None)
for status, message in logged:
    print(status, message)
"""


def test_a_python_host_without_numpy_is_told_so_in_one_line(bicycle, tmp_path):
    """A Python host whose interpreter has no numpy (libcosimpy's, say): NULL and what to install."""
    venv = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    fmu, folder = bicycle
    from fmpy import read_model_description
    guid = read_model_description(str(fmu)).guid
    done = subprocess.run([str(python), "-c", HOST_WITHOUT_NUMPY, str(folder / "binaries" / "linux64" / "Bicycle.so"),
                           guid, (folder / "resources").as_uri()], capture_output=True, text=True, timeout=120,
                          env=clean_env(), check=False)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "True"
    assert lines[1] == (f"3 numpy is missing in the running interpreter ({python}, Python {FULL_VERSION}): "
                        f"{python} -m pip install numpy")
