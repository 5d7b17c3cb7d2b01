"""The examples in examples/ run, each in its own process, on the freshly built FMUs, and say what they should.

The hand-written co-simulation loop (examples/cosim_by_hand.py) gives the
same rows as cosim's master running the same scenario.
"""

from __future__ import annotations

import csv
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

pytestmark = pytest.mark.integration


def run(script: str, *args: str | Path, cwd: Path) -> str:
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    return done.stdout


def is_png(path: Path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_example_is_tested():
    tested = {"simulate_bicycle.py", "cosim_by_hand.py", "run_system.py", "eigenvalues.py",
              "fmpy_loop_with_fall.py", "own_controller/make_system.py",
              "own_controller/steer_into_the_fall.py"}
    assert {str(p.relative_to(EXAMPLES)) for p in EXAMPLES.rglob("*.py")} == tested


def _table(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_fmpy_loop_keeps_its_rows_when_the_bicycle_falls(fmus, tmp_path):
    out = run("fmpy_loop_with_fall.py", fmus["Bicycle"], "--let-go", "2.0", "--csv", tmp_path / "ride.csv",
              cwd=tmp_path)
    fell = float(re.search(r"the bicycle fell at t = ([\d.]+) s", out).group(1))
    header, rows = _table(tmp_path / "ride.csv")
    t, roll, torque = rows[:, 0], rows[:, header.index("roll")], rows[:, header.index("steerTorque")]
    assert 2.0 < fell < 20.0 and t[-1] == pytest.approx(fell, abs=1e-6)
    assert np.all(np.diff(t) > 0) and len(t) == int(np.ceil(fell / 0.01)) + 1, "a row per step, and the fall"
    held = t < 2.0
    assert np.abs(roll[held]).max() < 0.05 and np.any(torque[held] != 0.0), "balanced while controlled"
    assert np.all(torque[~held] == 0.0) and abs(roll[-1]) > 0.3, "let go, it fell"


def test_a_controller_of_ones_own_rides_the_bicycle_in_a_system_of_ones_own(fmus, tmp_path):
    """make_system.py builds the pythonfmu controller and the SSP; the master rides it as 'controller'."""
    subprocess.run([sys.executable, str(EXAMPLES / "own_controller" / "make_system.py"), "--bicycle",
                    str(fmus["Bicycle"]), "--out", str(tmp_path / "mine")], cwd=tmp_path, check=True,
                   capture_output=True, timeout=300)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    done = subprocess.run([sys.executable, "-m", "cosim", "run", str(tmp_path / "mine" / "my-ride.toml"),
                           "--out", str(elsewhere / "results")], cwd=elsewhere, capture_output=True,
                          text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    header, rows = _table(elsewhere / "results" / "my-ride.csv")
    column = {name: rows[:, i] for i, name in enumerate(header)}
    law = (60.0 * column["bicycle.roll"] + 20.0 * column["bicycle.rollRate"] - 10.0 * column["bicycle.steer"]
           - 1.0 * column["bicycle.steerRate"])
    # Gauss-Seidel: the controller steps after the bicycle, on its outputs at the same time
    np.testing.assert_allclose(column["controller.steerTorque"][1:], law[1:], rtol=0, atol=1e-12)
    assert column["bicycle.rollRate"][0] == 0.2 and column["bicycle.speed"][0] == 3.0, "the scenario's start"
    assert np.abs(column["bicycle.roll"][column["time"] > 8.0]).max() < 1e-3, "balanced at 3 m/s"


def test_simulate_bicycle(fmus, tmp_path):
    out = run("simulate_bicycle.py", fmus["Bicycle"], "--out", tmp_path / "pulse.png", cwd=tmp_path)
    assert "fallen False" in out and is_png(tmp_path / "pulse.png")
    peak = float(re.search(r"peak roll ([\d.]+) deg", out).group(1))
    assert 1.0 < peak < 20.0


def test_cosim_by_hand_equals_the_master(fmus, system, tmp_path):
    from cosim.run import run_scenario

    run("cosim_by_hand.py", fmus["Bicycle"], fmus["Rider"], "--csv", tmp_path / "hand.csv", cwd=tmp_path)
    with (tmp_path / "hand.csv").open() as f:
        rows = list(csv.reader(f))
    hand = np.array(rows[1:], dtype=float)
    result, _ = run_scenario("lane-change", ssp=system, out=tmp_path / "master", plot=False)
    assert result.status == "completed"
    master = np.column_stack([result.t] + [result.series(f"bicycle.{n}") for n in rows[0][1:]])
    assert hand.shape == master.shape
    np.testing.assert_allclose(hand, master, rtol=0, atol=1e-12)
    assert abs(hand[-1, 2] - 3.5) < 0.05


def test_run_system(system, tmp_path):
    out = run("run_system.py", system, "--out", tmp_path / "results", cwd=tmp_path)
    lines = [line for line in out.splitlines() if "completed" in line]
    assert len(lines) == 2, out
    peaks = [float(re.search(r"peak roll ([\d.]+) rad", line).group(1)) for line in lines]
    assert peaks[0] != peaks[1], "the changed parameter changes the run"
    assert (tmp_path / "results" / "changed" / "lane-change.csv").is_file()


def test_eigenvalues(tmp_path):
    out = run("eigenvalues.py", "--out", tmp_path / "eig.png", cwd=tmp_path)
    weave, capsize = map(float, re.search(r"weave speed ([\d.]+) m/s, capsize speed ([\d.]+)", out).groups())
    assert weave == pytest.approx(4.292383, abs=1e-5) and capsize == pytest.approx(6.024262, abs=1e-5)
    assert is_png(tmp_path / "eig.png")
