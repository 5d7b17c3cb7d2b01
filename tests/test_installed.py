"""Installed rather than cloned: the package builds its FMUs itself, into a per-user cache, once.

The slow test installs the project (``pip install <copy of the checkout>``,
not editable) into a fresh virtual environment and runs ``bicycle-cosim``
from an empty folder, as a user who never saw the repository would.  The
quick ones check the lookup order of ``cosim.dist`` and that two runs
building into the cache at once do not trip over each other.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import zipfile
from pathlib import Path

import pytest

from cosim import dist
from cosim.errors import CosimError

ROOT = Path(__file__).resolve().parents[1]
BUILT = ("Bicycle.fmu", "Rider.fmu", "BicycleRider.ssp", "BicycleRider-slalom.ssp", "BicycleRider-steady-turn.ssp",
         "BicycleRider-slow-balance.ssp")
# never part of what pip installs from a checkout: caches, builds, environments, git
NOT_SOURCES = {".git", ".venv", "dist", "results", "build", ".pytest_cache", ".ruff_cache", "__pycache__",
               ".peer-venv"}


def _not_sources(_folder: str, names: list[str]) -> set[str]:
    return {n for n in names if n in NOT_SOURCES or n.endswith(".egg-info") or n.startswith("_kernel.so")}


def _environment(**extra: str) -> dict[str, str]:
    """The environment of a user's shell: no checkout on the path, .pyc files written as usual."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONDONTWRITEBYTECODE")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def installed(tmp_path_factory, request) -> tuple[Path, dict[str, Path]]:
    """A fresh virtual environment with the project pip-installed into it (not editable).

    Also the checkout's own FMUs (conftest's ``fmus``), built while pip installs.
    """
    tmp = tmp_path_factory.mktemp("installed")
    # a copy, so that setuptools' in-tree build/ and egg-info stay out of the checkout
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=_not_sources, symlinks=True)
    venv = tmp / "venv"
    # without pip: this environment's pip installs into it (--python), from pip's own cache
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    pip = subprocess.Popen(
        [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "--quiet",
         "--no-compile", str(source)],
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


@pytest.mark.slow
def test_installed_package_builds_its_fmus_once_and_runs(installed, tmp_path):
    venv, checkout_fmus = installed
    work = tmp_path / "empty"
    work.mkdir()
    cache = tmp_path / "cache"

    first = _cosim(venv, "run", "lane-change", "--out", "results", cwd=work, cache=cache)
    status, _, err = _done(first)
    assert status == 0, err
    assert (work / "results" / "lane-change.csv").is_file()
    assert '"status": "completed"' in (work / "results" / "lane-change.json").read_text()
    (folder,) = (cache / "bicycle-fmu").iterdir()  # one folder, no temporary one left
    assert folder.name.startswith("0.1.0-")
    assert f"building the FMUs into {folder} (once)" in err
    assert sorted(p.name for p in folder.iterdir()) == sorted(BUILT)

    # then side by side (2 cores; the first run wrote the .pyc files they share)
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
