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
    tested = {"simulate_bicycle.py", "cosim_by_hand.py", "run_system.py", "eigenvalues.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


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
