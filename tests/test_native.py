"""The native kernel against the pure-Python path: the same algorithm, results equal to rounding."""

from __future__ import annotations

import math
import os
import random
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from bicycle import BenchmarkParameters, model, native
from bicycle.model import initial_state
from bicycle.simulator import Simulator

pytestmark = pytest.mark.skipif(native.library() is None, reason=f"no native kernel: "
                                f"{native.unavailable_reason()}")


def bicycles() -> list[BenchmarkParameters]:
    """The benchmark and three perturbed bicycles (masses, geometry, inertia products)."""
    b = BenchmarkParameters.benchmark()
    return [b, b.replace(w=1.2, c=0.03, lam=0.4, mB=70.0),
            b.replace(IBxz=-1.0, xH=0.85, zH=-0.8, mH=6.0, rF=0.3),
            b.replace(rR=0.35, mR=3.0, IRxx=0.07, IRyy=0.13, xB=0.4, zB=-1.1)]


def random_states(params: BenchmarkParameters, n: int, seed: int) -> list[list[float]]:
    """Reduced states at large lean and steer where the bicycle can stand (pitch solvable)."""
    rng, wh, out = random.Random(seed), model.whipple(params, "python"), []
    while len(out) < n:
        y = [rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3), rng.uniform(-1.3, 1.3),
             rng.uniform(-1.45, 1.45), rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-4, 4),
             rng.uniform(-4, 4), rng.uniform(-30, 30)]
        try:
            wh.pitch(y[3], y[4])
        except ArithmeticError:
            continue
        out.append(y)
    return out


@pytest.mark.parametrize("index", range(4))
def test_derivatives_agree_at_large_lean_and_steer(index):
    params = bicycles()[index]
    inputs = (1.5, -0.7, 3.0, 20.0)
    py = model.reduced_rhs(model.whipple(params, "python"), inputs)
    nat = model.reduced_rhs(model.whipple(params, "native"), inputs)
    worst = 0.0
    for y in random_states(params, 300, seed=index):
        a, b = py(0.0, y), nat(0.0, y)
        worst = max(worst, *(abs(u - v) / max(abs(u), 1e-300) for u, v in zip(a, b) if u != v), 0.0)
    assert worst <= 1e-13


def test_derivatives_agree_at_basu_mandals_state(basu_mandal2007):
    params = BenchmarkParameters.benchmark()
    q, u = basu_mandal2007["coordinates"], basu_mandal2007["rates"]
    roll, steer = q["psi"] - math.pi / 2, q["psif"]
    y = [0.0, 0.0, q["theta"], roll, steer, q["betar"], q["betaf"], u["psi"], u["psif"], u["betar"]]
    a = model.reduced_rhs(model.whipple(params, "python"))(0.0, y)
    b = model.reduced_rhs(model.whipple(params, "native"))(0.0, y)
    np.testing.assert_allclose(b, a, rtol=1e-13, atol=0.0)
    for name in ("pitch", "accelerations"):
        wp, wn = model.whipple(params, "python"), model.whipple(params, "native")
        if name == "pitch":
            assert wn.pitch(roll, steer) == pytest.approx(wp.pitch(roll, steer), rel=1e-14)
        else:
            pitch = wp.pitch(roll, steer)
            args = (roll, pitch, steer, u["psi"], u["psif"], u["betar"])
            np.testing.assert_allclose(wn.accelerations(*args)[1], wp.accelerations(*args)[1], rtol=1e-13)


def test_trajectories_agree_to_the_tolerance():
    params = bicycles()[0]  # self-stable at 5 m/s: a 5 s ride without a fall
    start = initial_state(params, speed=5.0, roll=0.1, steer=0.05, roll_rate=0.5)
    runs = [model.simulate(params, start, 5.0, dt_output=0.05, rtol=1e-9, atol=1e-9, backend=b)
            for b in ("python", "native")]
    for name in ("roll", "steer", "yaw", "x", "y"):
        np.testing.assert_allclose(runs[1][name], runs[0][name], rtol=0.0, atol=1e-8)


@pytest.mark.parametrize(("speed", "roll"), [(3.0, 0.01), (1.0, 1.1)])
def test_fall_times_agree(speed, roll):
    params = BenchmarkParameters.benchmark()
    falls = []
    for backend in ("python", "native"):
        sim = Simulator.from_start_values(params, speed=speed, roll=roll, tolerance=1e-9, backend=backend)
        for k in range(1000):
            result = sim.advance((k + 1) * 0.01)
            if result.status != "ok":
                break
        assert result.status == "fallen", result
        falls.append(result.time)
    assert abs(falls[1] - falls[0]) <= 1e-9


def test_a_state_of_one_path_restores_in_the_other():
    params = BenchmarkParameters.benchmark()
    sims = {b: Simulator.from_start_values(params, speed=4.0, roll=0.2, roll_rate=0.3, backend=b)
            for b in ("python", "native")}
    for sim in sims.values():
        sim.advance(0.5, (0.2, 0.0, 1.0, 0.0))
    for source, target in (("python", "native"), ("native", "python")):
        other = Simulator.from_start_values(params, speed=9.0, backend=target)
        other.set_state(sims[source].get_state())
        again = Simulator.from_start_values(params, speed=9.0, backend=source)
        again.set_state(sims[source].get_state())
        other.advance(1.0, (0.2, 0.0, 1.0, 0.0))
        again.advance(1.0, (0.2, 0.0, 1.0, 0.0))
        a, b = other.outputs(), again.outputs()
        for name, value in a.items():
            assert value == pytest.approx(b[name], rel=1e-12, abs=1e-12), name


def test_native_state_restore_repeats_a_step_bit_for_bit():
    params = BenchmarkParameters.benchmark()
    sim = Simulator.from_start_values(params, speed=5.0, roll=0.1, backend="native")
    sim.advance(0.3)
    state = sim.get_state()
    sim.advance(0.7, (0.5, 0.0, 0.0, 0.0))
    first = sim.outputs()
    sim.set_state(state)
    sim.advance(0.7, (0.5, 0.0, 0.0, 0.0))
    assert sim.outputs() == first


def test_failed_native_step_leaves_the_state_as_it_was():
    params = BenchmarkParameters.benchmark()
    sim = Simulator.from_start_values(params, speed=5.0, roll=0.1, backend="native")
    sim.advance(0.2)
    before = sim.get_state()
    result = sim.advance(0.4, (1e200, 0.0, 0.0, 0.0))  # the equations blow up
    assert result.status == "failed"
    assert sim.get_state() == before


def test_backend_keyword_and_environment():
    params = BenchmarkParameters.benchmark()
    assert model.whipple(params, "python").backend == "python"
    assert model.whipple(params, "native").backend == "native"
    with pytest.raises(ValueError, match="backend = 'fortran'"):
        model.whipple(params, "fortran")


def test_python_path_is_chosen_with_one_line_when_the_kernel_is_missing(tmp_path):
    script = textwrap.dedent("""
        import logging, sys
        logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(message)s")
        import dataclasses
        from bicycle import native
        native._library.kernel = dataclasses.replace(native.KERNEL, name="missing.so")
        from bicycle import BenchmarkParameters, model
        p = BenchmarkParameters.benchmark()
        print(model.whipple(p).backend, model.whipple(p.replace(w=1.1)).backend)
    """)
    # no compiler to compile it into the (empty) per-user cache on first use either
    env = {**os.environ, "CC": str(tmp_path / "no-cc"), "XDG_CACHE_HOME": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          check=True, env=env)
    lines = done.stdout.splitlines()
    assert lines[-1] == "python python"
    said = [line for line in lines if "native kernel is not available" in line]
    assert len(said) == 1 and "missing.so is not built" in said[0]
    assert f"no C compiler (CC='{tmp_path / 'no-cc'}')" in said[0]
    assert not done.stderr and not (tmp_path / "cache").exists()


# -- Meijaard's canonical matrices in closed form (canonical.c) --------------------------------------
def test_canonical_matrices_in_c_equal_the_published_benchmark():
    import json

    data = json.loads((Path(__file__).parent / "data" / "meijaard2007.json").read_text())
    published = data["canonical_matrices"]
    got = dict(zip(("M", "C1", "K0", "K2"), native.canonical_matrices(BenchmarkParameters.benchmark())))
    for name, value in published.items():
        if name not in got:
            continue
        ref = np.array(value["value"] if isinstance(value, dict) else value, dtype=float)
        assert np.allclose(np.array(got[name]), ref, rtol=1e-12, atol=1e-12), name


def test_canonical_matrices_in_c_equal_the_linearized_model_for_random_bicycles():
    from bicycle import linear

    rng = np.random.default_rng(7)
    base = BenchmarkParameters.benchmark().to_dict()
    for _ in range(20):
        values = {k: v * (1.0 + rng.uniform(-0.1, 0.1)) if k[:2] not in ("la", "g", "IR", "IF") else v
                  for k, v in base.items()}  # the wheels' inertias stay a disc's
        values["lam"] = base["lam"] + rng.uniform(-0.2, 0.2)
        p = BenchmarkParameters(**values)
        for c, lin in zip(native.canonical_matrices(p), linear.canonical_matrices(p)):
            assert np.max(np.abs(np.array(c) - lin)) <= 1e-12 * max(1.0, np.max(np.abs(lin)))
