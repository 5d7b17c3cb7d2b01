"""The rider riding the bicycle: co-simulation of the built FMUs through the cosim master."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli as cli

from cosim.engine.master import simulate

from cosim.engine.plan import Connection, prepare
from cosim.engine.scenario import load_scenario, parse_scenario
from cosim.system.ssp import read_ssp

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def loaded(system, tmp_path_factory):
    return read_ssp(system, tmp_path_factory.mktemp("loaded"))  # extracted there, not into /tmp for good


def ride(loaded, scenario, *, stop_time=None, step=None, algorithm=None, overrides=None, without=()):
    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    plan = prepare(sc, loaded.fmus, [Connection(*c) for c in loaded.connections], loaded.parameters,
                   stop_time=stop_time, step=step, algorithm=algorithm, overrides=overrides,
                   without=without)
    return simulate(plan)


def _speed(v: float) -> dict:
    return {"bicycle": {"speed_start": v}, "rider": {"targetSpeed": v}}


@pytest.mark.parametrize("speed", [2.0, 3.0, 5.0, 8.0])
def test_straight_push_rider_keeps_balance_and_heading(loaded, speed):
    result = ride(loaded, "straight-push", overrides=_speed(speed))
    assert result.status == "completed", result.message
    assert not result.fell
    roll = result.series("bicycle.roll")
    assert np.abs(roll).max() < 0.35
    assert abs(result.series("bicycle.yaw")[-1]) < 0.05
    # the push did disturb the bicycle
    assert np.abs(roll).max() > 1e-3
    push = result.series("bicycle.lateralForce")
    assert push.max() == 50.0 and np.count_nonzero(push) == 10


def test_without_the_rider_the_slow_bicycle_falls(loaded):
    result = ride(loaded, "straight-push", overrides={"bicycle": {"speed_start": 2.0}},
                  without=("rider",))
    assert result.status == "terminated" and result.fell
    assert 1.0 < result.fall_time < 10.0
    assert result.times[-1] == pytest.approx(result.fall_time)
    assert "fell" in result.message


def test_lane_change(loaded):
    result = ride(loaded, "lane-change")
    assert result.status == "completed", result.message
    t = result.t
    after = t >= 8.0
    y, yaw = result.series("bicycle.y"), result.series("bicycle.yaw")
    assert np.abs(y[after] - 3.5).max() < 0.10
    assert np.abs(yaw[after]).max() < 0.02
    assert np.abs(result.series("bicycle.roll")).max() < 0.35
    torque = np.abs(result.series("rider.steerTorque"))
    assert torque.max() <= 30.0 + 1e-12


def _circle_radius(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares circle through the points (algebraic fit)."""
    a = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    cx2, cy2, c = np.linalg.lstsq(a, b, rcond=None)[0]
    cx, cy = cx2 / 2, cy2 / 2
    return float(math.sqrt(c + cx * cx + cy * cy))


def test_steady_turn_radius(loaded):
    result = ride(loaded, "steady-turn")
    assert result.status == "completed", result.message
    t = result.t
    settled = t >= t[-1] - 5.0
    radius = _circle_radius(result.series("bicycle.x")[settled], result.series("bicycle.y")[settled])
    assert abs(radius - 10.0) < 0.05 * 10.0
    # and the turn is to the left, as asked
    assert np.mean(result.series("bicycle.yawRate")[settled]) > 0


def test_slalom_and_slow_balance_stay_upright(loaded):
    for name in ("slalom", "slow-balance"):
        result = ride(loaded, name)
        assert result.status == "completed", (name, result.message)
        assert np.abs(result.series("bicycle.roll")).max() < 0.35, name


def test_hand_tuned_controller_balances_too(loaded):
    overrides = _speed(5.0)
    overrides["rider"]["controller"] = 0
    result = ride(loaded, "straight-push", overrides=overrides)
    assert result.status == "completed" and not result.fell
    assert np.abs(result.series("bicycle.roll")).max() < 0.35


def test_every_call_checked_and_errors_name_the_instance(loaded):
    """A start the bicycle cannot take is refused at initialization, naming the instance and values."""
    from cosim.errors import FmuCallError
    with pytest.raises(FmuCallError, match="bicycle: fmi2ExitInitializationMode") as err:
        ride(loaded, "lane-change", overrides={"bicycle": {"roll_start": 1.5, "steer_start": 1.5}})
    assert "roll_start = 1.5, steer_start = 1.5" in str(err.value)
    assert err.value.exit_status == 2  # values refused before the run: bad input


# -- convergence to the coupled system ---------------------------------------------------------
@pytest.fixture(scope="module")
def monolithic():
    """The same bicycle model and control law in one ODE (tests/support/closed_loop.py), lane change."""
    from support import closed_loop
    from rider import RiderSettings
    ref = closed_loop.simulate(RiderSettings(maneuver=1, target_speed=5.0, lane_offset=3.5,
                                             maneuver_start=1.0), 5.0, 10.0, dt_output=0.01)
    return ref.t, ref["roll"]


@pytest.mark.slow
def test_cosimulation_converges_to_the_coupled_system(loaded, monolithic):
    t_ref, roll_ref = monolithic
    errors = {}
    for h in (0.02, 0.01, 0.005, 0.001):
        result = ride(loaded, "lane-change", step=h)
        roll = np.interp(t_ref, result.t, result.series("bicycle.roll"))
        errors[h] = float(np.abs(roll - roll_ref).max())
    ratios = [errors[0.02] / errors[0.01], errors[0.01] / errors[0.005]]
    assert all(1.6 < r < 2.5 for r in ratios), errors  # first order: halving h halves the error
    assert errors[0.001] < 1e-3, errors


# -- another master --------------------------------------------------------------------------
@pytest.mark.slow
def test_jacobi_agrees_with_libcosim(loaded, system):
    pytest.importorskip("libcosimpy")
    from cosim.engine.libcosim import run_with_libcosim
    sc = load_scenario("lane-change")
    ours = ride(loaded, sc, algorithm="jacobi", step=0.01)
    outputs = {c: sorted({v for (a, v, _, _) in loaded.connections if a == c}) for c in ("bicycle", "rider")}
    initial = {c: dict(v) for c, v in sc.parameters.items()}
    times, theirs = run_with_libcosim(system, sc.stop_time, 0.01, outputs, initial_values=initial)
    assert len(times) == len(ours.times)
    np.testing.assert_allclose(times, ours.t, atol=1e-12)
    for column, values in theirs.items():
        np.testing.assert_allclose(values, ours.series(column), rtol=0, atol=1e-9, err_msg=column)


# -- the command line --------------------------------------------------------------------------


def test_cli_run_writes_results_and_plots(workdir):
    done = cli("run", "straight-push", "--stop-time", "2", "--set", "bicycle.speed_start=4",
               "--set", "rider.targetSpeed=4", "--out", "out", "--animate", cwd=workdir)
    assert done.returncode == 0, done.stderr
    assert "results:" in done.stdout
    summary = json.loads((workdir / "out" / "straight-push.json").read_text())
    assert summary["fell"] is False and summary["end_time"] == pytest.approx(2.0)
    header = (workdir / "out" / "straight-push.csv").read_text().splitlines()[0]
    assert header.startswith('"time","bicycle.x"') and '"rider.steerTorque"' in header
    for picture in ("straight-push_time.png", "straight-push_path.png", "straight-push.gif"):
        assert (workdir / "out" / picture).stat().st_size > 1000
    assert (workdir / "out" / "straight-push.gif").read_bytes()[:6] == b"GIF89a"


def test_cli_list(workdir):
    done = cli("list", cwd=workdir)
    assert done.returncode == 0
    for name in ("straight-push", "lane-change", "steady-turn", "slalom", "slow-balance"):
        assert name in done.stdout


@pytest.mark.parametrize(("args", "expected"), [
    (("run", "no-such-scenario"), "unknown scenario 'no-such-scenario'"),
    (("run", "lane-change", "--set", "rider.noSuchParameter=1"), "no variable 'noSuchParameter' on 'rider'"),
    (("run", "lane-change", "--set", "rear.w=1"), "no component 'rear'"),
    (("run", "lane-change", "--set", "bicycle.speed_start"), "expected COMPONENT.PARAMETER=VALUE"),
    (("run", "lane-change", "--ssp", "missing.ssp"), "missing.ssp not found"),
])
def test_cli_bad_input_is_one_line_without_traceback(workdir, args, expected):
    done = cli(*args, cwd=workdir)
    assert done.returncode != 0
    assert expected in done.stderr
    assert "Traceback" not in done.stderr
    assert all(line.startswith("error: ") for line in done.stderr.strip().splitlines())


def test_cli_malformed_toml(workdir):
    bad = workdir / "bad.toml"
    bad.write_text("stop_time = [1,\n")
    done = cli("run", str(bad), cwd=workdir)
    assert done.returncode != 0 and "bad.toml: not valid TOML" in done.stderr
    assert "Traceback" not in done.stderr


def test_cli_scenario_problems_listed_together(workdir):
    bad = workdir / "problems.toml"
    bad.write_text('stop_time = -1.0\nstep = 0\nalgorithm = "euler"\n'
                   '[[disturbances]]\ncomponent = "bicycle"\nvariable = "lateralForce"\n'
                   'times = [2.0, 1.0]\nvalues = [1.0, 0.0]\n')
    done = cli("run", str(bad), cwd=workdir)
    assert done.returncode != 0 and "Traceback" not in done.stderr
    for part in ("step = 0", "algorithm = 'euler'", "times must increase"):
        assert part in done.stderr


def test_cli_malformed_ssp(workdir):
    bad = workdir / "broken.ssp"
    bad.write_bytes(b"this is not a zip file")
    done = cli("run", "lane-change", "--ssp", str(bad), cwd=workdir)
    assert done.returncode != 0 and "broken.ssp" in done.stderr and "Traceback" not in done.stderr


def test_cli_missing_fmu_in_ssp(workdir, system):
    import zipfile
    broken = workdir / "nofmu.ssp"
    with zipfile.ZipFile(system) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            if not item.filename.endswith("Rider.fmu"):
                dst.writestr(item, src.read(item.filename))
    done = cli("run", "lane-change", "--ssp", str(broken), cwd=workdir)
    assert done.returncode != 0 and "Rider.fmu" in done.stderr and "Traceback" not in done.stderr


def test_a_scenarios_system_is_found_next_to_its_file(tmp_path, system):
    """``system = "MyBike.ssp"`` and ``"systems/Other.ssp"`` are relative to the TOML, not to the cwd.

    The run starts in an empty folder with an empty cache: neither package is
    anywhere else, so a run that looked only among the built packages fails.
    """
    project, elsewhere, cache = tmp_path / "project", tmp_path / "elsewhere", tmp_path / "cache"
    (project / "systems").mkdir(parents=True)
    elsewhere.mkdir()
    (project / "MyBike.ssp").write_bytes(Path(system).read_bytes())
    (project / "systems" / "Other.ssp").write_bytes(Path(system).read_bytes())
    lane_change = (ROOT / "cosim" / "scenarios" / "lane-change.toml").read_text()
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    for name, system_line in (("mine", "MyBike.ssp"), ("other", "systems/Other.ssp")):
        toml = project / f"{name}.toml"
        toml.write_text(lane_change.replace('system = "BicycleRider.ssp"', f'system = "{system_line}"')
                        .replace("stop_time = 10.0", "stop_time = 0.5"))
        done = cli("run", str(toml), "--out", str(elsewhere / name), cwd=elsewhere, env=env)
        assert done.returncode == 0, done.stderr
        assert (elsewhere / name / f"{name}.csv").is_file()
    # no FMU built into the cache (code/ holds the FMUs' Python code, which their front places there)
    assert [p.name for p in (cache / "bicycle-fmu").glob("*") if p.name != "code"] == [], "nothing built"
    missing = project / "missing.toml"
    missing.write_text(lane_change.replace('system = "BicycleRider.ssp"', 'system = "systems/Nope.ssp"'))
    done = cli("run", str(missing), cwd=elsewhere, env=env)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert (f"missing.toml: system = 'systems/Nope.ssp': no such file {project / 'systems' / 'Nope.ssp'} "
            "(relative to the scenario's file)") in done.stderr


def test_scenario_disturbance_on_connected_input_rejected(loaded):
    from cosim.errors import ScenarioError
    sc = parse_scenario({"stop_time": 1.0, "step": 0.01, "disturbances": [
        {"component": "bicycle", "variable": "steerTorque", "times": [0.5], "values": [1.0]}]},
        "d", "d.toml")
    with pytest.raises(ScenarioError, match="d.toml, disturbance 1: input 'steerTorque' on 'bicycle' is connected"):
        ride(loaded, sc)


def test_communication_points_are_the_decimal_start_plus_k_steps_rounded_once():
    """The master's points, t_k = start + k h in decimal, against Decimal arithmetic (an independent sum)."""
    import random
    from decimal import Decimal

    from cosim.engine.clock import Clock

    rng = random.Random(8)
    cases = [(0.0, 0.01, 1000), (0.3, 0.1, 50), (-2.5, 0.003, 3000), (1e15, 1.0, 20), (12.345678, 1e-4, 500)]
    cases += [(round(rng.uniform(-50.0, 50.0), rng.randint(0, 9)), round(rng.uniform(1e-4, 1.0), rng.randint(2, 12)),
               200) for _ in range(100)]
    for start, h, n in cases:
        clock = Clock(start, h)
        got = [clock.t(k) for k in range(n + 1)]
        d_start, d_h = Decimal(repr(start)), Decimal(repr(h))
        assert got == [float(d_start + k * d_h) for k in range(n + 1)], (start, h)


# -- the shipped system packages carry their scenarios ---------------------------------------------
def test_the_shipped_packages_bind_the_values_their_scenarios_set(fmus, tmp_path):
    from bicycle_fmi import builder
    for name, (scenario, stop_time, _) in builder.SYSTEMS.items():
        ssp = builder.write_system(tmp_path, fmus["Bicycle"], fmus["Rider"], name)
        system = read_ssp(ssp, tmp_path / f"{name}-read")
        sc = load_scenario(scenario)
        assert system.stop_time == sc.stop_time == stop_time, name
        for component, values in sc.parameters.items():
            for parameter, value in values.items():
                assert system.parameters[component][parameter] == value, (name, component, parameter)


@pytest.mark.slow
def test_libcosim_rides_the_shipped_package_unchanged_as_the_master_does(loaded, system):
    """No initial values given to libcosim: what it rides is what the package binds (the lane change)."""
    pytest.importorskip("libcosimpy")
    from cosim.engine.libcosim import run_with_libcosim
    ours = ride(loaded, "lane-change", algorithm="jacobi", step=0.01)
    outputs = {c: sorted({v for (a, v, _, _) in loaded.connections if a == c}) for c in ("bicycle", "rider")}
    times, theirs = run_with_libcosim(system, 10.0, 0.01, outputs)
    assert len(times) == len(ours.times)
    for column, values in theirs.items():
        np.testing.assert_allclose(values, ours.series(column), rtol=0, atol=1e-9, err_msg=column)
    assert abs(theirs["bicycle.y"][-1] - 3.5) < 0.03  # the lane change, not straight ahead


def test_fmpy_ssp_which_applies_no_bindings_rides_the_lane_change_by_the_fmus_defaults(system, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["simulate", str(system)])  # fmpy.ssp.simulate parses them on import
    from fmpy.ssp.simulate import simulate_ssp
    result = simulate_ssp(str(system), stop_time=10.0, step_size=0.01)
    assert abs(result["bicycle.y"][-1] - 3.5) < 0.03
