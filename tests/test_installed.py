"""Installed rather than cloned: the wheel carries the native kernels, and the FMUs are built into a cache, once.

The slow tests build the sdist and the wheel from it as a release is built
(``python -m build`` on a copy of the checkout: no setuptools warning in its
log), install the wheel (not editable) into a fresh virtual environment and,
from an empty folder with an empty per-user cache, as a user who never saw
the repository would: import the library (the native kernels load, no make),
run ``bicycle-cosim`` (``--version``, ``--help`` in plain text, ``run``,
``build``) and every example of the sdist.  The quick ones check the lookup
order of ``cosim.system.dist`` and that two runs building into the cache at once do
not trip over each other.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tarfile
import threading
import tomllib
import zipfile
from pathlib import Path

import native_kernels
import pytest

from cosim.system import dist
from cosim.errors import CosimError

ROOT = Path(__file__).resolve().parents[1]
BUILT = ("Bicycle.fmu", "Rider.fmu", "BicycleRider.ssp", "BicycleRider-slalom.ssp", "BicycleRider-steady-turn.ssp",
         "BicycleRider-slow-balance.ssp")
# never part of what pip installs from a checkout: caches, environments, git, anywhere; and the checkout's
# own outputs at its top (a package may have the name of one: cosim/results)
NOT_SOURCES = {".git", ".venv", ".pytest_cache", ".ruff_cache", "__pycache__", ".peer-venv"}
OUTPUTS = {"dist", "results", "build", "cross-check"}
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
# the native kernels, where their packages load them from (tests/test_native*.py load them in a checkout)
KERNELS = tuple(f"{package.replace('.', '/')}/{kernel.name}" for package, kernel in native_kernels.KERNELS.items())


def _not_sources(folder: str, names: list[str]) -> set[str]:
    """Which of ``names``, in the checkout's ``folder``, are no sources (shutil.copytree's ignore)."""
    top = Path(folder).resolve() == ROOT
    return {n for n in names if n in NOT_SOURCES or (top and n in OUTPUTS) or n.endswith((".egg-info", ".pyc"))
            or ".so" in n}


def _source(path: Path) -> bool:
    """Whether a file of the checkout is a source (none of the folders it is in is left out)."""
    parts = path.relative_to(ROOT).parts
    return not any(_not_sources(str(ROOT.joinpath(*parts[:i])), [part]) for i, part in enumerate(parts))


def _environment(**extra: str) -> dict[str, str]:
    """The environment of a user's shell: no checkout on the path, .pyc files written as usual."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONDONTWRITEBYTECODE", "CC")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> tuple[Path, Path, str]:
    """The sdist and the wheel (built from the sdist) of a copy of the checkout, and the build's log."""
    tmp = tmp_path_factory.mktemp("release")
    # a copy, so that setuptools' build/ and egg-info stay out of the checkout
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=_not_sources, symlinks=True)
    out = tmp / "out"
    done = subprocess.run([sys.executable, "-m", "build", "--outdir", str(out), str(source)],
                          capture_output=True, text=True, env=_environment(), timeout=900, check=False)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log
    (sdist,) = out.glob("*.tar.gz")
    (wheel,) = out.glob("*.whl")
    return sdist, wheel, log


@pytest.fixture(scope="module")
def installed(tmp_path_factory, request, release) -> tuple[Path, dict[str, Path]]:
    """A fresh virtual environment with the wheel pip-installed into it (not editable).

    Also the checkout's own FMUs (conftest's ``fmus``), built while pip installs.
    """
    venv = tmp_path_factory.mktemp("installed") / "venv"
    # without pip: this environment's pip installs into it (--python), from pip's own cache
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    pip = subprocess.Popen(
        [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "--quiet",
         "--no-compile", str(release[1])],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=_environment())
    try:
        fmus = request.getfixturevalue("fmus")
    finally:
        output, _ = pip.communicate(timeout=900)
    assert pip.returncode == 0, output
    return venv, fmus


def _environment_for(venv: Path, cache: Path) -> dict[str, str]:
    return _environment(XDG_CACHE_HOME=str(cache), VIRTUAL_ENV=str(venv),
                        PATH=f"{venv / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}")


def _cosim(venv: Path, *args: str, cwd: Path, cache: Path) -> subprocess.Popen:
    """``bicycle-cosim ARGS`` started in ``cwd`` (a user's shell in that folder)."""
    return subprocess.Popen([str(venv / "bin" / "bicycle-cosim"), *args], cwd=cwd,
                            env=_environment_for(venv, cache), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _done(process: subprocess.Popen) -> tuple[int, str, str]:
    out, err = process.communicate(timeout=600)
    return process.returncode, out, err


def _empty(folder: Path) -> Path:
    folder.mkdir(parents=True)
    return folder


@pytest.fixture(scope="module")
def first_run(installed, tmp_path_factory) -> tuple[Path, Path, tuple[int, str, str]]:
    """``bicycle-cosim run lane-change`` from an empty folder with an empty cache: the cache, the folder, the run."""
    venv, _ = installed
    tmp = tmp_path_factory.mktemp("user")
    work, cache = _empty(tmp / "empty"), tmp / "cache"
    return cache, work, _done(_cosim(venv, "run", "lane-change", "--out", "results", cwd=work, cache=cache))


@pytest.mark.slow
def test_the_build_prints_no_setuptools_warning(release):
    _, _, log = release
    # pip's own lines about this machine's configured indexes are not the build's
    lines = [line for line in log.splitlines() if not re.match(r"WARNING: Location '.*' is ignored", line)]
    warned = [line for line in lines if re.search(r"(?i)warn|deprecat|\*{20}|^\s*!!\s*$", line)]
    assert not warned, "\n".join(warned[:40])


@pytest.mark.slow
def test_the_sdist_holds_the_sources_the_docs_the_examples_and_the_tests(release):
    sdist, _, _ = release
    with tarfile.open(sdist) as archive:
        top = f"{sdist.name.removesuffix('.tar.gz')}/"
        names = {n.removeprefix(top) for n in archive.getnames()}
        meta = archive.extractfile(f"{top}PKG-INFO").read().decode()
    required = {"LICENSE", "README.md", "pyproject.toml", "setup.py", "build_fmu.py", "Makefile"}
    for folder in ("examples", "docs", "tests", "derivation", "fmu_src", "cosim"):  # what the checkout holds
        required |= {p.relative_to(ROOT).as_posix() for p in (ROOT / folder).rglob("*")
                     if p.is_file() and _source(p)}
    assert sorted(required - names) == []
    assert not [n for n in names if n.endswith((".pyc", ".so")) or "__pycache__" in n]
    assert "License-Expression: BSD-3-Clause" in meta and "License-File: LICENSE" in meta, meta
    assert "Project-URL: " in meta


@pytest.mark.slow
def test_the_wheel_carries_the_native_kernels_and_they_load_without_make(release, installed, tmp_path):
    _, wheel, _ = release
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    assert set(KERNELS) <= set(names)
    assert "-py3-none-linux_" in wheel.name, "binaries inside: a platform wheel, for any Python 3"
    # every module and data file of the master, in its groups (pyproject.toml lists the packages by hand)
    master = {p.relative_to(ROOT).as_posix() for p in (ROOT / "cosim").rglob("*")
              if p.is_file() and p.suffix in (".py", ".c", ".toml", ".ssv")}
    assert len(master) > 60 and sorted(master - set(names)) == []
    venv, _ = installed
    script = """
import logging
logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
from bicycle import BenchmarkParameters, model, native
from rider import native as rider_native
from cosim.engine import native as loop
p = BenchmarkParameters.benchmark()
print(model.whipple(p).backend, native.unavailable_reason() or "-", rider_native.unavailable_reason() or "-",
      loop.unavailable_reason() or "-")
print(native._library.path)
print(rider_native.LIBRARY)
print(loop.LIBRARY)
"""
    work, cache = _empty(tmp_path / "empty"), tmp_path / "cache"
    done = subprocess.run([str(venv / "bin" / "python"), "-c", script], cwd=work, capture_output=True, text=True,
                          env=_environment_for(venv, cache), timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "native - - -"
    assert done.stderr == "", "no 'not available' line, no 'compiling ... into the cache'"
    site = venv / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    assert [Path(line) for line in lines[1:]] == [site / k for k in KERNELS]
    assert not cache.exists(), "nothing compiled into the user's cache"


@pytest.mark.slow
def test_installed_package_builds_its_fmus_once_and_runs(installed, first_run, tmp_path):
    venv, checkout_fmus = installed
    cache, work, (status, _, err) = first_run
    assert status == 0, err
    assert (work / "results" / "lane-change.csv").is_file()
    assert '"status": "completed"' in (work / "results" / "lane-change.json").read_text()
    # the FMUs in one folder (no temporary one, no kernel compiled); code/: one place of each FMU's Python code
    (folder,) = [f for f in (cache / "bicycle-fmu").iterdir() if f.name != "code"]
    assert len(list((cache / "bicycle-fmu" / "code").iterdir())) == 2
    assert folder.name.startswith(f"{VERSION}-")
    assert f"building the FMUs into {folder} (once)" in err
    assert "not available" not in err and "steps in Python" not in err
    assert sorted(p.name for p in folder.iterdir()) == sorted(BUILT)

    # then side by side (2 cores; the first run wrote the .pyc files they share)
    work = _empty(tmp_path / "empty")
    again = _cosim(venv, "run", "lane-change", "--out", "results", cwd=work, cache=cache)
    build = _cosim(venv, "build", "--dist", "d", cwd=work, cache=cache)
    missing = _cosim(venv, "run", "lane-change", "--dist", "nowhere", cwd=work, cache=cache)
    status, _, err = _done(again)
    assert status == 0, err
    assert "building" not in err
    assert not (work / "dist").exists()

    status, out, err = _done(missing)
    assert status == 2
    assert err.strip() == ("error: system nowhere/BicycleRider.ssp not found "
                           "(build it with: bicycle-cosim build --dist nowhere)")

    status, out, err = _done(build)
    assert status == 0, err
    assert out.split() == [f"d/{name}" for name in BUILT]
    for name in BUILT:
        assert (work / "d" / name).is_file()
    # the same files inside as the checkout's build (binaries, GUIDs and the building Python aside)
    for name, checkout in checkout_fmus.items():
        with zipfile.ZipFile(work / "d" / f"{name}.fmu") as a, zipfile.ZipFile(checkout) as b:
            assert sorted(a.namelist()) == sorted(b.namelist())
            for entry in a.namelist():
                if entry == "documentation/index.html":  # it shows the GUID and the build time too
                    assert _without_build_stamp(a.read(entry)) == _without_build_stamp(b.read(entry))
                elif not entry.endswith((".so", "modelDescription.xml")):
                    assert a.read(entry) == b.read(entry), entry


@pytest.mark.slow
def test_version_and_help_in_plain_text(installed, tmp_path):
    venv, _ = installed
    work, cache = _empty(tmp_path / "empty"), tmp_path / "cache"
    status, out, err = _done(_cosim(venv, "--version", cwd=work, cache=cache))
    assert (status, out, err) == (0, f"bicycle-cosim {VERSION}\n", "")
    status, top, err = _done(_cosim(venv, "--help", cwd=work, cache=cache))
    assert status == 0 and err == ""
    commands = re.search(r"\{([a-z,]+)\}", top).group(1).split(",")
    assert {"run", "sweep", "list", "build"} <= set(commands)
    for command in commands:
        status, text, err = _done(_cosim(venv, command, "--help", cwd=work, cache=cache))
        assert status == 0 and err == "" and f"usage: bicycle-cosim {command}" in text
        for page in (top, text):  # reST: ``literal``, :role:`target`, a `` :: `` block marker
            assert not re.search(r"``|:[a-z]+:`|::\s*$", page, re.MULTILINE), page
        if command == "sweep":  # points to the sweep format's reference, and where it is when installed
            (where,) = re.findall(r"\S*sweeps\.md", text)
            installed_copy = Path(where)
            assert installed_copy.is_file() if (ROOT / "docs" / "sweeps.md").is_file() else "source" in text
    assert not cache.exists(), "help builds nothing"


def _examples(folder: Path) -> list[Path]:
    """The runnable examples of a folder: the scripts with a main (an FMU's own script is not one)."""
    return sorted(p for p in folder.rglob("*.py") if 'if __name__ == "__main__":' in p.read_text())


@pytest.mark.slow
def test_every_example_runs_from_an_empty_folder(release, installed, first_run, tmp_path):
    """The sdist's examples, with the wheel installed, from an empty folder: they find the FMUs as the CLI does."""
    sdist, _, _ = release
    venv, _ = installed
    cache, _, (status, _, err) = first_run  # the FMUs built into the user's cache once, by that run
    assert status == 0, err
    with tarfile.open(sdist) as archive:
        archive.extractall(tmp_path / "sdist", filter="data")
    (examples,) = (tmp_path / "sdist").glob("*/examples")
    scripts = _examples(examples)
    assert {p.name for p in scripts} >= {"simulate_bicycle.py", "make_system.py", "fmpy_loop_with_fall.py"}
    for script in scripts:
        work = _empty(tmp_path / "runs" / script.stem)
        done = subprocess.run([str(venv / "bin" / "python"), str(script)], cwd=work, capture_output=True,
                              text=True, env=_environment_for(venv, cache), timeout=600, check=False)
        assert done.returncode == 0, f"{script.name}:\n{done.stderr}"
        assert "Traceback" not in done.stderr and "not available" not in done.stderr, done.stderr
        assert "building the FMUs" not in done.stderr, "found in the user's cache, where the CLI built them"
        assert list(work.iterdir()), f"{script.name} wrote nothing"
    # the system of one's own that make_system.py wrote rides from another empty folder
    elsewhere = _empty(tmp_path / "elsewhere")
    status, out, err = _done(_cosim(venv, "run", str(tmp_path / "runs" / "make_system" / "my-ride.toml"),
                                    "--out", "results", cwd=elsewhere, cache=cache))
    assert status == 0, err
    assert (elsewhere / "results" / "my-ride.csv").is_file()


def _without_build_stamp(page: bytes) -> list[bytes]:
    """The page's lines but the GUID and the generation time (the copy built has no git history)."""
    return [line for line in page.splitlines() if not line.startswith((b"<dt>GUID", b"<dt>generated"))]


def _fake_build(calls: list[Path], barrier: threading.Barrier | None = None):
    def build_dist(folder):
        calls.append(Path(folder))
        if barrier is not None:
            barrier.wait(timeout=10)  # both runs are building before either finishes
        for name in BUILT:
            (Path(folder) / name).write_text(f"{name} from {folder}")
        return {name: Path(folder) / name for name in BUILT}
    return build_dist


@pytest.fixture
def fake_cache(tmp_path, monkeypatch) -> Path:
    """The cache folder in tmp_path; the builder replaced by one that writes three small files."""
    folder = tmp_path / "cache" / "bicycle-fmu" / "0.1.0-0123456789ab"
    monkeypatch.setattr(dist, "cache_folder", lambda: folder)
    monkeypatch.chdir(tmp_path)
    return folder


def test_lookup_order_explicit_then_local_then_cache(fake_cache, tmp_path, monkeypatch, capsys):
    calls: list[Path] = []
    monkeypatch.setattr(dist, "build_dist", _fake_build(calls))
    with pytest.raises(CosimError, match=r"^system elsewhere/BicycleRider.ssp not found \(build it with: "
                                         r"bicycle-cosim build --dist elsewhere\)$"):
        dist.find_system("elsewhere", "BicycleRider.ssp")
    assert dist.find_system(None, "BicycleRider.ssp") == fake_cache / "BicycleRider.ssp"
    assert capsys.readouterr().err == f"building the FMUs into {fake_cache} (once) ...\n"
    assert dist.find_system(None, "BicycleRider.ssp") == fake_cache / "BicycleRider.ssp"
    assert capsys.readouterr().err == ""
    assert len(calls) == 1 and calls[0].parent == fake_cache.parent and calls[0] != fake_cache
    (tmp_path / "dist").mkdir()
    (tmp_path / "dist" / "BicycleRider.ssp").write_text("local")
    assert dist.find_system(None, "BicycleRider.ssp") == Path("dist") / "BicycleRider.ssp"
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "BicycleRider.ssp").write_text("mine")
    assert dist.find_system(tmp_path / "mine", "BicycleRider.ssp") == tmp_path / "mine" / "BicycleRider.ssp"
    with pytest.raises(CosimError, match="system Other.ssp not found in dist/ nor in"):
        (tmp_path / "dist" / "BicycleRider.ssp").unlink()
        dist.find_system(None, "Other.ssp")
    assert len(calls) == 1


def test_two_runs_building_at_once_both_get_one_complete_folder(fake_cache, monkeypatch, capsys):
    calls: list[Path] = []
    monkeypatch.setattr(dist, "build_dist", _fake_build(calls, threading.Barrier(2)))
    found: list[Path] = []
    runs = [threading.Thread(target=lambda: found.append(dist.find_system(None, "BicycleRider.ssp")))
            for _ in range(2)]
    for run in runs:
        run.start()
    for run in runs:
        run.join(timeout=20)
    assert found == [fake_cache / "BicycleRider.ssp"] * 2
    assert len(calls) == 2 and calls[0] != calls[1]
    assert sorted(p.name for p in fake_cache.parent.iterdir()) == [fake_cache.name]  # no temporary left
    assert sorted(p.name for p in fake_cache.iterdir()) == sorted(BUILT)
    assert (fake_cache / "Rider.fmu").read_text() in (f"Rider.fmu from {c}" for c in calls)
    assert capsys.readouterr().err.count("building the FMUs into") == 2


def test_cache_folder_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert dist.cache_root() == tmp_path / "bicycle-fmu"
    for unset in ("", "relative/path"):
        monkeypatch.setenv("XDG_CACHE_HOME", unset)
        assert dist.cache_root() == Path.home() / ".cache" / "bicycle-fmu"
