"""The master and command line under faults, tried as a careless or hostile user would (subprocess runs).

Each test runs ``python -m cosim`` in a folder holding the freshly built
system package, with ``TMPDIR`` pointing to a folder of its own, so that
leftover temporary folders can be counted.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from conftest import in_a_small_filesystem, run_cli

pytestmark = pytest.mark.integration


@pytest.fixture
def tmpdir_env(tmp_path):
    folder = tmp_path / "tmp"
    folder.mkdir()
    return folder


def env_with(tmp: Path) -> dict[str, str]:
    return {**os.environ, "TMPDIR": str(tmp)}


def cli(*args: str, cwd: Path, tmp: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return run_cli(*args, cwd=cwd, env=env_with(tmp), timeout=timeout)


def leftovers(tmp: Path) -> list[str]:
    return sorted(p.name for p in tmp.iterdir())


def read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f, quoting=csv.QUOTE_NONNUMERIC))
    return rows[0], rows[1:]


def one_line_error(done: subprocess.CompletedProcess, status: int, text: str) -> None:
    assert done.returncode == status, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr, done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines and all(line.startswith("error: ") for line in lines), done.stderr
    assert text in done.stderr, done.stderr


# -- 1. interrupts, and a killed run ---------------------------------------------------------------
def start_long_run(workdir: Path, tmp: Path, out: str) -> subprocess.Popen:
    # 6000 s: 600 000 steps, tens of seconds even for the master's C loop (600 s took 3.6 s)
    return subprocess.Popen([sys.executable, "-m", "cosim", "run", "lane-change", "--stop-time", "6000",
                             "--out", out], cwd=workdir, env=env_with(tmp), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for_rows(path: Path, rows: int, proc: subprocess.Popen, limit: float = 300.0) -> None:
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if path.is_file() and path.read_text().count("\n") > rows:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    pytest.fail(f"{path} did not reach {rows} rows")


def assert_prefix_of_a_complete_run(workdir, tmp, header, rows):
    """Every row is complete and equals the same row of an uninterrupted run."""
    assert rows and all(len(r) == len(header) for r in rows)
    t_last = rows[-1][0]
    done = cli("run", "lane-change", "--stop-time", repr(t_last), "--out", "reference", cwd=workdir, tmp=tmp)
    assert done.returncode == 0, done.stderr
    ref_header, ref_rows = read_csv(workdir / "reference" / "lane-change.csv")
    assert ref_header == header and len(ref_rows) == len(rows)
    for got, want in zip(rows, ref_rows):
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_an_interrupt_ends_the_run_with_its_results_and_no_leftovers(workdir, tmpdir_env, sig, status):
    out = f"interrupted-{sig.name}"
    proc = start_long_run(workdir, tmpdir_env, out)
    wait_for_rows(workdir / out / "lane-change.csv", 100, proc)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr
    lines = [line for line in stderr.strip().splitlines() if not line.startswith("run took")]
    assert len(lines) == 1 and f"interrupted by {sig.name} at t = " in lines[0], stderr
    header, rows = read_csv(workdir / out / "lane-change.csv")
    summary = json.loads((workdir / out / "lane-change.json").read_text())
    assert summary["status"] == "interrupted" and summary["end_time"] == rows[-1][0] < 600
    for picture in ("lane-change_time.png", "lane-change_path.png"):
        assert (workdir / out / picture).stat().st_size > 1000
    assert leftovers(tmpdir_env) == []
    assert stdout == ""
    assert_prefix_of_a_complete_run(workdir, tmpdir_env, header, rows[:120])


def test_a_killed_run_leaves_complete_rows_and_the_next_run_removes_its_folder(workdir, tmpdir_env):
    proc = start_long_run(workdir, tmpdir_env, "killed")
    path = workdir / "killed" / "lane-change.csv"
    wait_for_rows(path, 150, proc)
    seen = path.read_text().count("\n")
    proc.kill()
    proc.communicate(timeout=60)
    header, rows = read_csv(path)
    assert len(rows) + 1 >= seen  # nothing flushed before the kill is lost (flushed at every step)
    assert [p.startswith("bicycle-cosim-") for p in leftovers(tmpdir_env)] == [True]  # the killed run's
    assert_prefix_of_a_complete_run(workdir, tmpdir_env, header, rows)  # a new run: it removes it
    assert leftovers(tmpdir_env) == []


# -- 2. the output folder is checked first -------------------------------------------------------------
@pytest.mark.parametrize(("out", "text"), [
    ("a-file", "exists and is not a folder"),
    ("a-file/below", "cannot write results there"),
    ("/dev/full", "exists and is not a folder"),
    ("/sys", "cannot write results there"),  # a folder even root cannot write in
])
def test_a_bad_output_folder_is_one_line_before_anything_is_loaded(workdir, tmpdir_env, out, text):
    (workdir / "a-file").write_text("not a folder")
    done = cli("run", "lane-change", "--out", out, cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 2, f"--out {out}: {text}")
    assert leftovers(tmpdir_env) == []  # no FMU was extracted


def test_a_read_only_folder_as_a_non_root_user(workdir, tmp_path):
    if os.geteuid() != 0:
        folder = tmp_path / "read-only"
        folder.mkdir()
        folder.chmod(0o500)
        done = cli("run", "lane-change", "--out", str(folder), cwd=workdir, tmp=tmp_path)
        one_line_error(done, 2, "cannot write results there")
        return
    try:
        runs = subprocess.run([sys.executable, "-c", "pass"], user=65534, capture_output=True,
                              check=False).returncode == 0
    except PermissionError:
        runs = False
    if not runs:
        pytest.skip("running as root, and the user nobody cannot run this Python (its home is private); "
                    "the unwritable-folder case is covered by --out /sys")
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    done = subprocess.run([sys.executable, "-m", "cosim", "run", "lane-change", "--out", str(folder)],
                          user=65534, capture_output=True, text=True, cwd=workdir, check=False, timeout=600)
    one_line_error(done, 2, "cannot write results there")


# -- 3. stop times ------------------------------------------------------------------------------------
@pytest.mark.parametrize(("h", "times", "last"), [
    (0.6, [0.0, 0.6, 1.0], 0.4),
    (0.3, [0.0, 0.3, 0.6, 0.9, 1.0], 0.1),
    (0.1, [round(0.1 * k, 1) for k in range(11)], None),
])
def test_runs_end_exactly_at_the_stop_time_at_decimal_points(workdir, tmpdir_env, h, times, last):
    done = cli("run", "lane-change", "--stop-time", "1", "--step", repr(h), "--out", f"stop-{h}",
               cwd=workdir, tmp=tmpdir_env)
    assert done.returncode == 0, done.stderr
    _, rows = read_csv(workdir / f"stop-{h}" / "lane-change.csv")
    assert [r[0] for r in rows] == times  # exactly: 0.9, not 0.8999999999999999
    summary = json.loads((workdir / f"stop-{h}" / "lane-change.json").read_text())
    assert summary["end_time"] == 1.0
    if last is None:
        assert summary["last_step"] is None
    else:
        assert summary["last_step"] == pytest.approx(last, abs=1e-12)
        assert "the last step was" in done.stdout


@pytest.mark.parametrize(("args", "text"), [
    (("--stop-time", "1", "--step", "5"), "step = 5.0: larger than the run"),
    (("--step", "0"), "step = 0.0: must be positive and finite"),
    (("--step", "-0.01"), "step = -0.01: must be positive and finite"),
    (("--step", "nan"), "step = nan: must be positive and finite"),
    (("--stop-time", "inf"), "stop time = inf: must be finite"),
    (("--stop-time", "-1"), "stop time = -1.0: must be after the start time"),
    (("--step", "1e-300"), "communication steps"),
])
def test_bad_times_are_one_line(workdir, tmpdir_env, args, text):
    one_line_error(cli("run", "lane-change", *args, "--out", "times", cwd=workdir, tmp=tmpdir_env), 2, text)


# -- 4. failed runs exit 1 ----------------------------------------------------------------------------
def write_scenario(folder: Path, name: str, body: str) -> Path:
    path = folder / f"{name}.toml"
    path.write_text('system = "BicycleRider.ssp"\nstop_time = 2.0\nstep = 0.01\n' + body, encoding="utf-8")
    return path


def test_a_failed_step_exits_1_with_the_results_so_far_and_no_leftovers(workdir, tmpdir_env):
    path = write_scenario(workdir, "absurd-push", '[[disturbances]]\ncomponent = "bicycle"\n'
                          'variable = "lateralForce"\ntimes = [0.0, 0.5]\nvalues = [0.0, 1e308]\n')
    done = cli("run", str(path), "--out", "failed", cwd=workdir, tmp=tmpdir_env)
    assert done.returncode == 1, done.stderr
    assert "input lateralForce = 1e+308 at t = 0.5 s" in done.stderr and "Traceback" not in done.stderr
    _, rows = read_csv(workdir / "failed" / "absurd-push.csv")
    assert rows[-1][0] == 0.5
    assert json.loads((workdir / "failed" / "absurd-push.json").read_text())["status"] == "error"
    assert leftovers(tmpdir_env) == []


def test_a_step_below_the_resolution_of_time_is_refused(workdir, tmpdir_env):
    path = write_scenario(workdir, "late", "start_time = 1e15\n").read_text()
    late = workdir / "late.toml"
    late.write_text(path.replace("stop_time = 2.0", "stop_time = 1.0000000000000002e15"), encoding="utf-8")
    done = cli("run", str(late), "--out", "late", cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 2, "step = 0.01: below the resolution of time at the start time 1000000000000000.0 s")


def test_a_run_the_fmu_cannot_integrate_exits_1(workdir, tmpdir_env):
    path = write_scenario(workdir, "late2", "start_time = 1e15\n").read_text()
    late = workdir / "late2.toml"
    late.write_text(path.replace("stop_time = 2.0", "stop_time = 1.00000000000001e15").replace(
        "step = 0.01", "step = 1.0"), encoding="utf-8")
    done = cli("run", str(late), "--out", "late", cwd=workdir, tmp=tmpdir_env)
    assert done.returncode == 1, done.stderr
    assert "terminated (bicycle: integration failed" in done.stdout and "Traceback" not in done.stderr


# -- 5. no silent coercion ----------------------------------------------------------------------------
@pytest.mark.parametrize(("body", "text"), [
    ("[parameters.rider]\nmaneuver = 1.9\n", "parameters.rider.maneuver = 1.9: 'maneuver' is an Integer"),
    ("[parameters.rider]\nmaneuver = 4294967297\n", "'maneuver' is an Integer: outside the 32-bit range"),
    ("[parameters.bicycle]\nspeed_start = true\n", "speed_start = True: 'speed_start' is a Real"),
    ("[parameters.bicycle]\nspeed_start = \"fast\"\n", "speed_start = 'fast': 'speed_start' is a Real"),
    ("[parameters.rider]\nmaneuver = \"two\"\n", "'maneuver' is an Integer: give an integer"),
    ("[parameters.bicycle]\nw = 20.0\n", "w = 20.0: outside the declared min 0.1 and max 10.0 of 'w'"),
])
def test_values_are_checked_against_the_variable_type_before_they_are_set(workdir, tmpdir_env, body, text):
    path = write_scenario(workdir, "typed", body)
    one_line_error(cli("run", str(path), "--out", "typed", cwd=workdir, tmp=tmpdir_env), 2, text)


@pytest.mark.parametrize(("item", "text"), [
    ("rider.maneuver=3.7", "--set rider.maneuver = 3.7: 'maneuver' is an Integer"),
    ("bicycle.speed_start=fast", "--set bicycle.speed_start = 'fast': 'speed_start' is a Real"),
    ("bicycle.speed_start=true", "'speed_start' is a Real: give a number"),
])
def test_set_values_are_checked_too(workdir, tmpdir_env, item, text):
    one_line_error(cli("run", "lane-change", "--set", item, "--out", "typed", cwd=workdir, tmp=tmpdir_env),
                   2, text)


def test_every_problem_is_listed_together(workdir, tmpdir_env):
    done = cli("run", "lane-change", "--set", "rider.maneuver=3.7", "--set", "bicycle.speed_start=true",
               "--out", "typed", cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 2, "maneuver")
    assert "speed_start" in done.stderr and len(done.stderr.strip().splitlines()) == 2


# -- 6. input files ----------------------------------------------------------------------------------
@pytest.mark.parametrize(("content", "text"), [
    (b"stop_time = 1.0\nstep = 0.01\ndescription = \"caf\xe9\"\n", "not UTF-8 text"),
    ("stop_time = 1.0\nstep = 0.01\n".encode("utf-16"), "not UTF-8 text"),
    (b"a = " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested too deeply"),
    (b"stop_time = = 1\n", "not valid TOML"),
])
def test_a_bad_toml_file_is_one_line(workdir, tmpdir_env, content, text):
    path = workdir / "bad.toml"
    path.write_bytes(content)
    one_line_error(cli("run", str(path), "--out", "bad", cwd=workdir, tmp=tmpdir_env), 2, text)


def test_an_unreadable_system_package_is_one_line(workdir, tmpdir_env):
    (workdir / "folder.ssp").mkdir(exist_ok=True)
    one_line_error(cli("run", "lane-change", "--ssp", "folder.ssp", "--out", "bad", cwd=workdir,
                       tmp=tmpdir_env), 2, "folder.ssp")


def repack(source: Path, target: Path, fmu_member: str, change) -> Path:  # noqa: ANN001
    """Copy the SSP ``source`` to ``target`` with one FMU inside changed by ``change(name, data)``."""
    import io

    with zipfile.ZipFile(source) as ssp, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for item in ssp.infolist():
            data = ssp.read(item)
            if item.filename == fmu_member:
                buffer = io.BytesIO()
                with zipfile.ZipFile(io.BytesIO(data)) as fmu, zipfile.ZipFile(buffer, "w") as new:
                    for member in fmu.infolist():
                        changed = change(member.filename, fmu.read(member))
                        if changed is not None:
                            new.writestr(member, changed)
                data = buffer.getvalue()
            out.writestr(item, data)
    return target


def test_an_fmu_without_its_binary_is_one_line(workdir, tmpdir_env):
    ssp = repack(workdir / "dist" / "BicycleRider.ssp", workdir / "no-binary.ssp", "resources/Bicycle.fmu",
                 lambda name, data: None if name.startswith("binaries/linux64/") else data)
    done = cli("run", "lane-change", "--ssp", str(ssp), "--out", "bad", cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 1, "bicycle: Bicycle.fmu: no binary for this platform")
    assert leftovers(tmpdir_env) == []


def test_a_truncated_binary_is_one_line_never_a_signal(workdir, tmpdir_env):
    def truncate(name, data):  # noqa: ANN001, ANN202
        return data[: len(data) // 2] if name.startswith("binaries/linux64/") and name.endswith(".so") else data
    ssp = repack(workdir / "dist" / "BicycleRider.ssp", workdir / "truncated.ssp", "resources/Rider.fmu",
                 truncate)
    done = cli("run", "lane-change", "--ssp", str(ssp), "--out", "bad", cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 1, "truncated")
    assert "rider: Rider.fmu: binaries/linux64/" in done.stderr
    assert leftovers(tmpdir_env) == []


# -- 7., 8. a long description, an empty system --------------------------------------------------------
def test_a_long_description_is_cut_in_the_plots(workdir, tmpdir_env):
    path = write_scenario(workdir, "verbose", f'description = "{"lorem ipsum " * 90_000}"\n')
    done = cli("run", str(path), "--stop-time", "0.5", "--out", "verbose", cwd=workdir, tmp=tmpdir_env,
               timeout=120)
    assert done.returncode == 0, done.stderr
    assert (workdir / "verbose" / "verbose_time.png").stat().st_size > 1000
    from cosim.pictures.caption import DESCRIPTION_LINES
    from cosim.pictures.plots import _title
    title = _title("lorem ipsum " * 90_000, 8.0)
    assert len(title.splitlines()) == DESCRIPTION_LINES and title.endswith("\u2026")


def test_a_system_with_no_component_left_is_an_error(workdir, tmpdir_env):
    done = cli("run", "lane-change", "--without", "rider", "--without", "bicycle", "--out", "empty",
               cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 2, "no component left to simulate")


# -- 10. a zip bomb -----------------------------------------------------------------------------------
def test_a_zip_bomb_is_refused_in_one_line(workdir, tmpdir_env):
    bomb = workdir / "bomb.ssp"
    with zipfile.ZipFile(workdir / "dist" / "BicycleRider.ssp") as ssp, \
            zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as out:
        for item in ssp.infolist():
            out.writestr(item, ssp.read(item))
        with out.open("resources/zeros.bin", "w") as f:
            for _ in range(64):
                f.write(bytes(1 << 20))  # 64 MiB of zeros: about 64 KiB compressed
    assert bomb.stat().st_size < 2 << 20
    done = cli("run", "lane-change", "--ssp", str(bomb), "--out", "bomb", cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 2, "bomb.ssp: member 'resources/zeros.bin': compressed more than 100 to 1")
    assert leftovers(tmpdir_env) == []


# -- 13. a closed pipe ----------------------------------------------------------------------------------
def test_a_closed_pipe_ends_quietly(workdir, tmpdir_env):
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before anything is written
    try:
        done = subprocess.run([sys.executable, "-m", "cosim", "list"], stdout=write_end, stderr=subprocess.PIPE,
                              text=True, cwd=workdir, env=env_with(tmpdir_env), timeout=120, check=False)
    finally:
        os.close(write_end)
    assert done.returncode == 0
    assert done.stderr == ""


def test_help_documents_the_exit_statuses(workdir, tmpdir_env):
    done = cli("run", "--help", cwd=workdir, tmp=tmpdir_env)
    for status in ("0 ", "1 ", "2 ", "130", "143"):
        assert f"\n  {status}" in done.stdout


# -- 19. archives whose members cannot be extracted as themselves ------------------------------------
def patch_headers(path: Path, member: str, *, flags: int = 0, method: int | None = None) -> None:
    """Set general-purpose flag bits and/or the compression method of ``member`` in both zip headers."""
    import struct

    data, name, pos = bytearray(path.read_bytes()), member.encode(), 0
    while (at := data.find(name, pos)) >= 0:
        for signature, offset, field in ((b"PK\x03\x04", 30, 6), (b"PK\x01\x02", 46, 8)):
            header = at - offset
            if header >= 0 and data[header:header + 4] == signature:
                bits = struct.unpack_from("<H", data, header + field)[0]
                struct.pack_into("<H", data, header + field, bits | flags)
                if method is not None:
                    struct.pack_into("<H", data, header + field + 2, method)
        pos = at + 1
    path.write_bytes(bytes(data))


def hostile_zip(source: bytes, kind: str, under: str) -> tuple[bytes, str]:
    """A copy of the zip ``source`` with one hostile member of ``kind`` under ``under``; and its name."""
    import io
    import stat
    import tempfile

    buffer = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(source)) as old, zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as new:
        if kind == "file-then-folder":  # a file where the archive's folder is: first, so it would be written
            new.writestr(under, b"a file")
        for item in old.infolist():
            new.writestr(item, old.read(item))
        name = {"file-then-folder": under, "symlink": f"{under}/link", "encrypted": f"{under}/secret.bin",
                "method-99": f"{under}/aes.bin", "path-max": f"{under}/" + "/".join(["d" * 200] * 25) + "/x",
                "name-max": f"{under}/" + "n" * 300}[kind]
        if kind == "symlink":
            link = zipfile.ZipInfo(name)
            link.create_system, link.external_attr = 3, (stat.S_IFLNK | 0o777) << 16
            new.writestr(link, "/etc")
            new.writestr(f"{name}/passwd", b"below the link")
        elif kind != "file-then-folder":
            new.writestr(name, b"data")
    data = buffer.getvalue()
    if kind in ("encrypted", "method-99"):
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "archive.zip"
            path.write_bytes(data)
            patch_headers(path, name, flags=1 if kind == "encrypted" else 0,
                          method=99 if kind == "method-99" else None)
            data = path.read_bytes()
    return data, name


HOSTILE = ("file-then-folder", "symlink", "encrypted", "method-99", "path-max", "name-max")
REASONS = {"file-then-folder": "is a file, but member 'resources/", "symlink": "is a symbolic link",
           "encrypted": "is encrypted", "method-99": "compressed by method 99, which is not supported",
           "path-max": "more than the 4096 a path may have", "name-max": "more than the 255 a file name may have"}


@pytest.mark.parametrize("where", ["ssp", "fmu"])
@pytest.mark.parametrize("kind", HOSTILE)
def test_an_archive_member_that_cannot_be_extracted_as_itself_is_one_line(workdir, tmpdir_env, kind, where):
    source = workdir / "dist" / "BicycleRider.ssp"
    target = workdir / f"hostile-{where}-{kind}.ssp"
    if where == "ssp":
        data, name = hostile_zip(source.read_bytes(), kind, "resources")
        target.write_bytes(data)
        archive = target.name
    else:
        with zipfile.ZipFile(source) as ssp:
            fmu, name = hostile_zip(ssp.read("resources/Rider.fmu"), kind, "resources")
        with zipfile.ZipFile(source) as ssp, zipfile.ZipFile(target, "w") as out:
            for item in ssp.infolist():
                out.writestr(item, fmu if item.filename == "resources/Rider.fmu" else ssp.read(item))
        archive = "rider: Rider.fmu"
    done = cli("run", "lane-change", "--ssp", str(target), "--stop-time", "0.1", "--out", "hostile",
               cwd=workdir, tmp=tmpdir_env)
    shown = repr(name) if len(name) <= 100 else repr(name[:60])
    one_line_error(done, 2, f"{archive}: member {shown}")
    assert REASONS[kind] in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert leftovers(tmpdir_env) == []  # nothing extracted is left
    assert not (workdir / "hostile" / "lane-change.csv").exists()  # refused before the run


# -- 20. what an FMU logs when it cannot be instantiated reaches the user --------------------------------
LOGGED = """
import ctypes, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \\
    fmi2CallbackFreeMemoryTYPE
from fmpy.fmi1 import calloc, free
path = sys.argv[1]
md = read_model_description(path)
logged = []
def log(env, name, status, category, message):
    if status > 0:
        logged.append((-status, (message or b"").decode("utf-8", "replace")))
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(log)
callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="probe")
try:
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
except Exception:
    pass
else:
    sys.exit("instantiated")
print(" ".join(sorted(logged)[0][1].split()))  # the worst message
"""


@pytest.mark.parametrize("fault", ["wrong-guid", "script-raises"])
def test_the_reason_an_fmu_logs_for_a_failed_instantiate_is_the_error_line(workdir, tmpdir_env, fault):
    import re

    def change(name: str, data: bytes) -> bytes:
        if fault == "wrong-guid" and name == "modelDescription.xml":
            return re.sub(rb'guid="[^"]*"', b'guid="{00000000-0000-0000-0000-000000000000}"', data, count=1)
        if fault == "script-raises" and name == "resources/bicycle_fmu.py":
            return b"raise RuntimeError('this script refuses to start')\n" + data
        return data
    ssp = repack(workdir / "dist" / "BicycleRider.ssp", workdir / f"{fault}.ssp", "resources/Bicycle.fmu", change)
    with zipfile.ZipFile(ssp) as z:
        (tmpdir_env.parent / "Bicycle.fmu").write_bytes(z.read("resources/Bicycle.fmu"))
    probe = subprocess.run([sys.executable, "-c", LOGGED, str(tmpdir_env.parent / "Bicycle.fmu")],
                           capture_output=True, text=True, timeout=120, check=False, env=env_with(tmpdir_env.parent))
    assert probe.returncode == 0 and probe.stdout.strip(), probe  # the FMU refused, and logged why
    logged = probe.stdout.strip()
    if fault == "script-raises":
        assert "this script refuses to start" in logged
    done = cli("run", "lane-change", "--ssp", str(ssp), "--out", "refused", cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 1, f"bicycle: fmi2Instantiate failed with status exception: {logged}")
    assert len(done.stderr.strip().splitlines()) == 1
    assert leftovers(tmpdir_env) == []


# -- 10. the stale-folder clean-up removes only folders it can prove this program made ---------------------
def test_a_folder_named_like_a_run_folder_is_left_alone_and_a_stale_one_removed(workdir, tmpdir_env, tmp_path):
    made = subprocess.run([sys.executable, "-c", "from cosim.workdir import new_folder; print(new_folder())"],
                          capture_output=True, text=True, env=env_with(tmpdir_env), check=True, timeout=120)
    stale = Path(made.stdout.strip())  # made by a process that has ended
    dead = int(stale.name.split("-")[2])
    assert stale.parent == tmpdir_env and stale.is_dir()
    theirs = {"results": f"bicycle-cosim-{dead}-results", "no-marker": f"bicycle-cosim-{dead}-x",
              "forged": f"bicycle-cosim-{dead}-forged"}
    for name in theirs.values():
        (tmpdir_env / name).mkdir()
        (tmpdir_env / name / "thesis.tex").write_text("three years of work\n")
    (tmpdir_env / theirs["forged"] / ".bicycle-cosim-folder").write_text("pid 1\n")  # another pid than its name's
    outside = tmp_path / "the-users-data"
    outside.mkdir()
    (outside / "notes.txt").write_text("keep\n")
    (tmpdir_env / f"bicycle-cosim-{dead}-link").symlink_to(outside, target_is_directory=True)
    if os.geteuid() == 0:  # a marked folder of another user: not this user's to remove
        other = tmpdir_env / f"bicycle-cosim-{dead}-other"
        other.mkdir()
        (other / ".bicycle-cosim-folder").write_text(f"pid {dead}\n")
        os.chown(other / ".bicycle-cosim-folder", 65534, 65534)
        os.chown(other, 65534, 65534)
        theirs["other"] = other.name
    before = {p.relative_to(tmpdir_env) for p in tmpdir_env.rglob("*")}
    done = cli("run", "lane-change", "--stop-time", "0.1", "--out", "clean-up", cwd=workdir, tmp=tmpdir_env)
    assert done.returncode == 0, done.stderr
    assert not stale.exists()  # the folder this program made and whose process is gone
    after = {p.relative_to(tmpdir_env) for p in tmpdir_env.rglob("*")}
    assert after == {p for p in before if stale.name not in p.parts}  # everything else untouched
    for name in ("results", "no-marker", "forged"):
        assert (tmpdir_env / theirs[name] / "thesis.tex").read_text() == "three years of work\n"
    assert (outside / "notes.txt").read_text() == "keep\n"


# -- 14. signals while the FMUs are instantiated -------------------------------------------------------
def test_two_sigints_while_the_fmus_are_instantiated_end_the_run_as_an_interrupt(workdir, tmpdir_env):
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", "lane-change", "--out", "instantiating"],
                            cwd=workdir, env=env_with(tmpdir_env), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    while not list(tmpdir_env.glob("bicycle-cosim-*/bicycle_*")):  # the bicycle's folder: its instantiation
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.002)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "lane-change: interrupted by SIGINT while " in lines[0], stderr
    assert "instantiating the FMUs" in lines[0] or "initializing the FMUs" in lines[0], stderr
    summary = json.loads((workdir / "instantiating" / "lane-change.json").read_text())
    assert summary["status"] == "interrupted" and summary["communication_steps"] == 0
    assert leftovers(tmpdir_env) == []  # the FMUs were freed and the run folder removed


# -- 15. a signal while the pictures are drawn ----------------------------------------------------------
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_while_the_pictures_are_drawn_stops_the_drawing(workdir, tmpdir_env, sig, status):
    out = workdir / f"drawing-{sig.name}"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", "lane-change", "--animate", "--out", out.name],
                            cwd=workdir, env=env_with(tmpdir_env), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 300
    while not (out / "lane-change.json").exists():  # the summary is written just before the drawing
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr and stdout == ""
    lines = [line for line in stderr.strip().splitlines() if not line.startswith("run took")]
    assert len(lines) == 1 and f"completed, then interrupted by {sig.name} while drawing" in lines[0], stderr
    assert not (out / "lane-change.gif").exists()  # the drawing stopped before the GIF (20 s of drawing)
    assert not [p.name for p in out.iterdir() if ".partial" in p.name]  # no half-written picture left
    summary = json.loads((out / "lane-change.json").read_text())
    assert summary["status"] == "completed"
    header, rows = read_csv(out / "lane-change.csv")
    assert rows[-1][0] == 10.0 and summary["end_time"] == 10.0
    assert_prefix_of_a_complete_run(workdir, tmpdir_env, header, rows)


# -- 7. two runs into one results folder -------------------------------------------------------------------
def test_a_second_run_into_a_folder_another_run_writes_is_refused(workdir, tmpdir_env):
    first = start_long_run(workdir, tmpdir_env, "shared")
    wait_for_rows(workdir / "shared" / "lane-change.csv", 50, first)
    done = cli("run", "lane-change", "--stop-time", "1", "--set", "bicycle.speed_start=4", "--out", "shared",
               cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 2, "--out shared: another run is writing its results there")
    first.send_signal(signal.SIGINT)
    _, stderr = first.communicate(timeout=300)
    assert first.returncode == 130, stderr
    header, rows = read_csv(workdir / "shared" / "lane-change.csv")  # the first run's, whole
    summary = json.loads((workdir / "shared" / "lane-change.json").read_text())
    assert summary["status"] == "interrupted" and summary["end_time"] == rows[-1][0]
    assert all(len(r) == len(header) for r in rows)
    assert_prefix_of_a_complete_run(workdir, tmpdir_env, header, rows[:200])  # the C loop ran far meanwhile
    again = cli("run", "lane-change", "--stop-time", "0.1", "--out", "shared", cwd=workdir, tmp=tmpdir_env)
    assert again.returncode == 0, again.stderr  # the folder is free once the first run has ended


# -- 8. a full disk ----------------------------------------------------------------------------------------
def test_a_full_disk_cuts_the_csv_back_to_complete_rows_and_says_so_in_one_line(workdir, tmpdir_env, tmp_path):
    kept = tmp_path / "kept"
    done = in_a_small_filesystem(
        f'cd {workdir} && TMPDIR={tmpdir_env} {sys.executable} -m cosim run lane-change --out "$SMALL/r"; '
        f'status=$?; cp -r "$SMALL/r" {kept}; exit $status')
    one_line_error(done, 1, "lane-change.csv: cannot write the row at t = ")
    assert "(No space left on device)" in done.stderr and "it holds the header and the " in done.stderr
    header, rows = read_csv(kept / "lane-change.csv")
    assert f"complete rows to t = {rows[-1][0]!r} s" in done.stderr
    assert 10 < len(rows) < 1001  # the disk was full before the end of the run
    assert (kept / "lane-change.csv").read_text().endswith("\n")
    if (kept / "lane-change.json").exists():
        summary = json.loads((kept / "lane-change.json").read_text())
        assert summary["status"] == "error" and summary["end_time"] == rows[-1][0]
        assert "the summary of the rows written is in" in done.stderr
    else:
        assert "lane-change.json: not written (No space left on device)" in done.stderr
    assert not [p.name for p in kept.iterdir() if p.name not in ("lane-change.csv", "lane-change.json")]
    assert leftovers(tmpdir_env) == []
    assert_prefix_of_a_complete_run(workdir, tmpdir_env, header, rows)


# -- 21. the standard output, the environment, long names, deep files ----------------------------------------
# --quiet: a loaded machine's run of more than a second would add its "run took 1.1 s" line (progress, no
# error); the error is printed under --quiet too
@pytest.mark.parametrize("command", [("list",), ("run", "lane-change", "--stop-time", "0.2", "--out", "to-full",
                                              "--quiet")])
def test_a_full_standard_output_is_one_line(workdir, tmpdir_env, command):
    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "cosim", *command], stdout=full, stderr=subprocess.PIPE,
                              text=True, cwd=workdir, env=env_with(tmpdir_env), timeout=300, check=False)
    one_line_error(done, 1, "cannot write to the standard output (No space left on device)")
    assert len(done.stderr.strip().splitlines()) == 1
    if command[0] == "run":  # the results were written before the report
        assert json.loads((workdir / "to-full" / "lane-change.json").read_text())["status"] == "completed"


def test_an_unknown_matplotlib_backend_of_the_environment_does_not_apply(workdir, tmpdir_env):
    done = run_cli("run", "lane-change", "--stop-time", "0.2", "--out", "backend", cwd=workdir,
                   env={**env_with(tmpdir_env), "MPLBACKEND": "garbage"})
    assert done.returncode == 0, done.stderr
    assert (workdir / "backend" / "lane-change_time.png").read_bytes()[:4] == b"\x89PNG"


def test_names_too_long_for_the_results_are_refused_before_the_run(workdir, tmpdir_env):
    long_out = "o" * 300
    one_line_error(cli("run", "lane-change", "--out", long_out, cwd=workdir, tmp=tmpdir_env), 2,
                   f"--out {long_out}: cannot write results there (File name too long)")
    stem = "s" * 248  # <stem>.csv fits in 255 bytes, <stem>_time.png does not
    write_scenario(workdir, stem, "")
    done = cli("run", f"{stem}.toml", "--out", "long-name", cwd=workdir, tmp=tmpdir_env)
    one_line_error(done, 2, "the name makes results' file names too long")
    assert f"{stem}_time.png"[:40] in done.stderr and "more than the 255 a file name may have" in done.stderr
    assert list((workdir / "long-name").iterdir()) == []  # refused before anything was written
    assert leftovers(tmpdir_env) == []
    missing = "m" * 300  # no such file, and too long a name to look up as a bundled scenario
    one_line_error(cli("run", f"{missing}.toml", "--out", "long-name", cwd=workdir, tmp=tmpdir_env), 2,
                   "File name too long")


def test_a_table_nested_5000_deep_is_one_line(workdir, tmpdir_env):
    path = workdir / "deep.toml"
    path.write_text('stop_time = 1.0\nstep = 0.01\n[parameters]\n' + "a." * 5000 + "b = 1\n", encoding="utf-8")
    one_line_error(cli("run", str(path), "--out", "deep", cwd=workdir, tmp=tmpdir_env), 2,
                   "deep.toml: parameters.a.a = a table of 1 key: must be a finite number, a boolean or a string")


def test_a_slave_that_cannot_be_instantiated_leaves_no_extracted_copy(workdir, tmp_path, monkeypatch):
    import tempfile

    from cosim.errors import FmuCallError
    from cosim.fmi.fmu import Slave

    ssp = repack(workdir / "dist" / "BicycleRider.ssp", tmp_path / "guid.ssp", "resources/Bicycle.fmu",
                 lambda name, data: data.replace(b'guid="', b'guid="{0', 1) if name == "modelDescription.xml" else data)
    with zipfile.ZipFile(ssp) as z:
        (tmp_path / "Bicycle.fmu").write_bytes(z.read("resources/Bicycle.fmu"))
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setenv("TMPDIR", str(scratch))
    monkeypatch.setattr(tempfile, "tempdir", None)
    with pytest.raises(FmuCallError, match="bicycle: fmi2Instantiate failed"):
        Slave.from_fmu(tmp_path / "Bicycle.fmu", "bicycle")  # extracts into a folder of its own
    assert list(scratch.iterdir()) == []


def test_folders_named_like_the_packages_in_the_current_folder_do_not_shadow_them(system, tmp_path):
    """``python -m`` puts the current folder first on sys.path: an FMU extracted into ./bicycle (and
    ./rider, ./fmpy) must not be imported instead of the installed packages (it was: "cannot import
    name 'BenchmarkParameters' from 'bicycle' (unknown location)")."""
    for name in ("bicycle", "rider", "fmpy"):
        (tmp_path / name).mkdir()
    (tmp_path / "bicycle" / "modelDescription.xml").write_text("<fmiModelDescription/>")
    (tmp_path / "sweep.toml").write_text('scenario = "lane-change"\nstop_time = 0.5\n[axes]\n'
                                         '"bicycle.speed_start" = [4.0, 5.0]\n')
    done = run_cli("run", "lane-change", "--ssp", str(system), "--stop-time", "0.5", "--html", "--out", "r",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "r" / "lane-change_time.png").is_file() and (tmp_path / "r" / "lane-change.html").is_file()
    done = run_cli("sweep", "sweep.toml", "--ssp", str(system), "--workers", "1", "--out", "s", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "s" / "sweep.png").is_file()
