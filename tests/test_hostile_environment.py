"""A C host's environment cannot kill or stall the FMUs' front (fmu_src/fmi/front/python.c, python_find.c).

The interpreter the front starts reads no PYTHON* variable; what is named
``python3`` but is no program (a FIFO, a folder) is passed over with its
reason, unread; a candidate that never answers costs its probe's 2 s, the
search 6 s at most; and the verdict is kept, so a host that tries again
(here after unloading and loading the FMU's library) is answered at once.
Each case runs the project's C host (tests/host/fmi_host.c) under
``timeout 15``: a host that dies has a signal's status, one that hangs 124.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from support.c_host import clean_env, run_host

pytestmark = pytest.mark.integration

LIMIT = ("timeout", "15")  # seconds: the host must have answered by then


@pytest.fixture(scope="module")
def bicycle(extracted_bicycle) -> tuple[Path, Path]:
    return extracted_bicycle


@pytest.fixture(scope="module")
def clean(host, bicycle) -> str:
    """The C host's rows in a clean environment."""
    done = run_host(host, "Bicycle", *bicycle, clean_env(), stop=0.2, wrapper=LIMIT)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def hanging(folder: Path, name: str = "python3") -> Path:
    """A program called ``name`` that never answers; each run adds a line to ``folder/runs``."""
    folder.mkdir(parents=True, exist_ok=True)
    program = folder / name
    program.write_text(f"#!/bin/sh\necho run >> {folder / 'runs'}\nexec sleep 60\n")
    program.chmod(0o755)
    return program


def runs(program: Path) -> int:
    log = program.parent / "runs"
    return len(log.read_text().splitlines()) if log.exists() else 0


def errors(done) -> list[str]:  # noqa: ANN001 - a CompletedProcess
    return [line.split(": ", 1)[1] for line in done.stderr.splitlines() if line.startswith("[host] 3")]


def test_python_variables_that_would_stop_an_interpreter_are_not_read(host, bicycle, clean, tmp_path):
    """PYTHONHOME elsewhere, a PYTHONPATH whose ``encodings`` raises, PYTHONSTARTUP and others of garbage."""
    evil = tmp_path / "evil"
    (evil / "encodings").mkdir(parents=True)
    (evil / "encodings" / "__init__.py").write_text("raise SystemExit('an encodings module of garbage')\n")
    (tmp_path / "startup.py").write_text("raise SystemExit('a startup file of garbage')\n")
    env = clean_env(PYTHONHOME="/garbage", PYTHONPATH=f"{evil}:/garbage", PYTHONSTARTUP=str(tmp_path / "startup.py"),
                    PYTHONMALLOC="garbage", PYTHONHASHSEED="garbage", PYTHONIOENCODING="garbage",
                    PYTHONWARNINGS="error", PYTHONINSPECT="1", PYTHONVERBOSE="1")
    done = run_host(host, "Bicycle", *bicycle, env, stop=0.2, wrapper=LIMIT)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout == clean


@pytest.mark.parametrize("kind", ["fifo", "directory", "hanging"])
def test_a_named_python_that_is_no_program_or_hangs_is_one_line_and_null_then_no_second_probe(
        host, bicycle, tmp_path, kind):
    folder = tmp_path / kind
    if kind == "hanging":
        named = hanging(folder)
        reason = "(did not answer the probe within 2.0 s)"
    else:
        folder.mkdir()
        named = folder / "python3"
        os.mkfifo(named) if kind == "fifo" else named.mkdir()
        reason = f"(a {'FIFO' if kind == 'fifo' else 'directory'}, not an executable file)"
    env = clean_env(BICYCLE_FMU_PYTHON=str(named), FMI_HOST_RETRY="1")
    done = run_host(host, "Bicycle", *bicycle, env, stop=0.2, wrapper=LIMIT)
    assert done.returncode == 3, done.stderr[-3000:]
    line, again = errors(done)  # one line for each NULL, the second try's from the verdict kept
    assert again == line
    assert line.startswith("no usable Python") and f"BICYCLE_FMU_PYTHON={named} {reason}" in line
    assert "second try: NULL after 0.0" in done.stderr
    assert runs(named) == (1 if kind == "hanging" else 0)


def test_what_is_named_python3_on_path_and_is_no_python_is_passed_over(host, bicycle, clean, tmp_path):
    """A FIFO, a folder and two programs that hang, all called python3, before the usable Pythons."""
    fifo, folder = tmp_path / "fifo", tmp_path / "folder"
    fifo.mkdir()
    os.mkfifo(fifo / "python3")
    (folder / "python3").mkdir(parents=True)
    first, second = hanging(tmp_path / "hang1"), hanging(tmp_path / "hang2")
    env = clean_env(FMI_HOST_LOGGING="1")
    env["PATH"] = os.pathsep.join([str(fifo), str(folder), str(first.parent), str(second.parent), env["PATH"]])
    done = run_host(host, "Bicycle", *bicycle, env, stop=0.2, wrapper=LIMIT)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout == clean
    assert runs(first) == runs(second) == 1, "probed once, for the first of the host's two instances"
