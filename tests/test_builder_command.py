"""One builder command: ``python -m bicycle_fmi.builder``, also behind ``build_fmu.py`` and ``bicycle-cosim build``.

The options' ``dest`` names are :func:`bicycle_fmi.builder.build_all`'s
keywords and the parser's ``execute`` is that function (PythonFMU's
``create_command_parser`` manner); ``bicycle-cosim build`` has the same
parser.  ``build_fmu.py`` builds from the checkout it sits in (the
editable install) and refuses, building nothing, where Python imports the
project from another copy.
"""

from __future__ import annotations

import argparse
import inspect
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from bicycle_fmi import builder
from bicycle_fmi.builder import command, cross_check

from cosim import cli

ROOT = Path(__file__).resolve().parents[1]


def _options(parser: argparse.ArgumentParser) -> list[tuple]:
    return [(tuple(a.option_strings), a.dest, a.default, a.nargs, a.choices, a.type) for a in parser._actions
            if a.dest != "help"]


def test_the_options_are_the_keywords_of_build_all():
    parser = argparse.ArgumentParser()
    command.create_command_parser(parser)
    signature = inspect.signature(builder.build_all)
    assert [dest for _, dest, *_ in _options(parser)] == list(signature.parameters)
    assert parser.get_default("execute") is builder.build_all
    defaults = vars(parser.parse_args([]))
    assert defaults.pop("execute") is builder.build_all
    assert {k: (Path(v) if k == "dist" else v) for k, v in defaults.items()} == {
        k: (Path(p.default) if k == "dist" else p.default) for k, p in signature.parameters.items()}
    assert vars(parser.parse_args(["--only", "Rider", "--cross-check", "cc", "--dist", "d"]))["only"] == ["Rider"]


def test_bicycle_cosim_build_is_the_same_command():
    ours = argparse.ArgumentParser()
    command.create_command_parser(ours)
    theirs = argparse.ArgumentParser()
    cli.create_command_parser(theirs)
    (sub,) = [a for a in theirs._actions if isinstance(a, argparse._SubParsersAction)]
    build = sub.choices["build"]
    assert _options(build) == _options(ours)
    assert build.get_default("execute") is builder.build_all


def test_an_unknown_fmu_is_refused_before_anything_is_built(tmp_path):
    with pytest.raises(ValueError, match=r"only = 'Tricycle': not an FMU of this project \(one of Bicycle, Rider\)"):
        builder.build_all(tmp_path / "d", only=["Bicycle", "Tricycle"])
    assert not (tmp_path / "d").exists()


def test_only_and_the_cross_check_take_the_fmus_built(monkeypatch, tmp_path):
    """``only``: just those FMUs, no system package; the cross-check gets them, and the checker found."""
    built, written = [], []
    monkeypatch.setattr(builder, "build", lambda spec, dist: built.append((spec.name, dist)) or dist / "x.fmu")
    monkeypatch.setattr(builder, "write_system", lambda *args: pytest.fail("no system package with only"))

    def write_cross_check(root, fmus, version, checker):
        written.append((root, fmus, version, checker))
        return {name: root / name for name in fmus}
    monkeypatch.setattr(cross_check, "write_cross_check", write_cross_check)
    monkeypatch.setenv("FMUCHECK", "/opt/fmuCheck")
    out = builder.build_all(tmp_path, only=["Rider"], cross_check=tmp_path / "cc")
    assert built == [("Rider", tmp_path)]
    assert written == [(tmp_path / "cc", {"Rider": tmp_path / "x.fmu"}, builder.reproducible.package_version(ROOT),
                        "/opt/fmuCheck")]
    assert out == {"Rider": tmp_path / "x.fmu", "Rider cross-check": tmp_path / "cc" / "Rider"}
    builder.build_all(tmp_path, only=["Rider"], cross_check=tmp_path / "cc", fmucheck="./fmuCheck.linux64")
    assert written[-1][-1] == "./fmuCheck.linux64", "the option before $FMUCHECK"


@pytest.mark.integration
def test_build_fmu_py_builds_from_this_checkout(tmp_path):
    """From another folder: only Bicycle.fmu, holding this checkout's sources (the editable install's)."""
    done = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "Bicycle", "--dist", "out"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.splitlines() == ["out/Bicycle.fmu"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["Bicycle.fmu"]
    with zipfile.ZipFile(tmp_path / "out" / "Bicycle.fmu") as z:
        carried = {name: z.read(name) for name in z.namelist() if name.endswith(".py")}
    checkout = {"resources/bicycle_fmu_fmi/models/bicycle.py": ROOT / "fmu_src" / "fmi" / "models" / "bicycle.py",
                "resources/bicycle_fmu_fmi/slave/calls.py": ROOT / "fmu_src" / "fmi" / "slave" / "calls.py",
                "resources/bicycle/native/_kernels.py": ROOT / "fmu_src" / "native_kernels" / "__init__.py"}
    checkout.update({f"resources/bicycle/{p.relative_to(ROOT / 'fmu_src' / 'bicycle')}": p
                     for p in (ROOT / "fmu_src" / "bicycle").rglob("*.py") if p.name != "_kernels.py"})
    assert {name: carried.get(name) for name in checkout} == {name: p.read_bytes() for name, p in checkout.items()}


def test_build_fmu_py_refuses_another_copy_of_the_builder(tmp_path):
    """Python imports bicycle_fmi from elsewhere first: one line naming it, status 2, nothing built."""
    shutil.copytree(ROOT / "fmu_src" / "fmi", tmp_path / "copy" / "bicycle_fmi",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "copy")}
    done = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--dist", "out"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [
        f"error: this checkout ({ROOT}) is not what Python imports: bicycle_fmi from "
        f"{tmp_path / 'copy' / 'bicycle_fmi'}; install it (make, or pip install -e .)"]
    assert not (tmp_path / "out").exists()
