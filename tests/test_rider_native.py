"""The rider's native kernel against control.Rider: the same arithmetic, so results equal bit for bit.

Every comparison is ``==`` (no tolerance): commands, path points, the
integral of the speed loop after ``advance`` and along a sequence of
``rk_step`` calls, and the saved states, which either implementation
restores.  Also: ``rk_step`` through its address leaves the struct as it was
when it refuses a step, and the package loads under another name (as in the
Rider FMU).
"""

from __future__ import annotations

import ctypes
import dis
import importlib.util
import inspect
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from rider import Measurements, Rider, RiderSettings
from rider import control as rcontrol
from rider import native

from bicycle import BenchmarkParameters
from bicycle import linear as blinear

ROOT = Path(__file__).resolve().parents[1]
P = BenchmarkParameters.benchmark()
CANONICAL = blinear.canonical_matrices(P)


@pytest.fixture(scope="session", autouse=True)
def kernel():
    """The loaded kernel: built first if missing or older than its sources; the module skips without it."""
    sources = [native.HERE / s for s in (*native.KERNEL.sources, "rider_kernel.h")]
    lib = native.LIBRARY
    if not lib.is_file() or lib.stat().st_mtime < max(s.stat().st_mtime for s in sources):
        try:
            native.build()
        except native.KernelError as err:
            pytest.skip(f"the native rider kernel cannot be built: {err}")
    if native.library() is None:
        pytest.skip(f"no native rider kernel: {native.unavailable_reason()}")
    return native.library()


def pair(start: Measurements | None = None, **kw) -> tuple[Rider, native.NativeRider]:
    """control.Rider and NativeRider on one gain table (the law's arithmetic is what is compared)."""
    settings = RiderSettings(**kw)
    start = Measurements(speed=settings.target_speed) if start is None else start
    py = Rider(settings, CANONICAL, P.g, start)
    return py, native.NativeRider(settings, CANONICAL, P.g, start, schedule=py.schedule)


def as_list(c: rcontrol.Commands, point: tuple[float, float]) -> list[float]:
    return [c.steer_torque, c.drive_torque, c.roll_reference, c.heading_reference, c.lateral_error, *point]


def random_measurements(rng: np.random.Generator, settings: RiderSettings, start: Measurements,
                        n: int) -> list[Measurements]:
    """Near and far from the path, yaw up to laps away from the start, speeds on, off and beyond the grid."""
    grid = settings.speed_grid()
    speeds = [settings.gain_speed_min, settings.gain_speed_max, 0.0, -1.0, 0.2, 0.9999, 30.0, *grid[1:-1:7]]
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    out = []
    for k in range(n):
        if settings.maneuver == 2 and k % 2:  # about the turn's circle
            radius = settings.turn_radius
            beta = rng.uniform(-math.pi, math.pi)
            rho = abs(radius) * rng.choice([1.0, rng.uniform(0.0, 2.0), rng.uniform(0.95, 1.05)])
            xi = settings.target_speed * settings.maneuver_start + rho * math.cos(beta)
            eta = radius + rho * math.sin(beta)
        else:
            xi = rng.uniform(-30.0, 150.0)
            eta = rng.choice([rng.uniform(-5.0, 5.0), rng.uniform(-300.0, 300.0), rng.uniform(-0.01, 0.01)])
        yaw = start.yaw + rng.choice([rng.uniform(-0.5, 0.5), rng.uniform(-25.0, 25.0)])
        speed = float(rng.choice(speeds)) if k % 3 == 0 else rng.uniform(-2.0, 16.0)
        out.append(Measurements(
            x=start.x + c * xi - s * eta, y=start.y + s * xi + c * eta, yaw=yaw,
            roll=rng.uniform(-0.6, 0.6), roll_rate=rng.uniform(-3.0, 3.0), steer=rng.uniform(-1.2, 1.2),
            steer_rate=rng.uniform(-8.0, 8.0), speed=speed))
    return out


CASES = [  # settings (controller 0 where the gain table is not the point: the LQR table takes 70 ms)
    *({"maneuver": m, "controller": c} for m in range(4) for c in (0, 1)),
    {"maneuver": 1, "lane_offset": -2.5, "lane_change_length": 12.0, "controller": 0},
    {"maneuver": 2, "turn_radius": -8.0, "controller": 0},
    {"maneuver": 2, "turn_radius": 1.0, "controller": 0},
    {"maneuver": 2, "turn_radius": 35.0, "curvature_preview_time": 0.0, "controller": 0},
    {"maneuver": 3, "slalom_amplitude": 2.0, "slalom_wavelength": 9.0, "maneuver_start": 0.0,
     "controller": 0},
    {"maneuver": 1, "lane_offset": 0.0, "target_speed": 9.0, "max_roll_reference": 0.05, "controller": 0},
    {"maneuver": 3, "curvature_preview_time": 0.0, "gain_speed_min": 2.0, "gain_speed_max": 9.0,
     "gain_speed_step": 0.7},
]
STARTS = [Measurements(speed=5.0), Measurements(x=-3.25, y=7.5, yaw=2.9, speed=4.0),
          Measurements(x=100.0, y=-40.0, yaw=-9.0)]


@pytest.mark.parametrize("index", range(len(CASES)))
def test_commands_and_path_point_bit_for_bit(index):
    start = STARTS[index % len(STARTS)]
    py, nat = pair(start, **CASES[index])
    rng = np.random.default_rng(index)
    for k, m in enumerate(random_measurements(rng, py.settings, start, 300)):
        py.drive_integral = nat.drive_integral = rng.uniform(-50.0, 50.0)
        expected = py.commands(0.0, m)
        assert nat.outputs(m) == as_list(expected, py.path_point(m)), m
        if k % 10 == 0:
            assert nat.commands(0.0, m) == expected
            assert nat.path_point(m) == py.path_point(m)
            assert nat.references(m) == py.references(m)
            assert nat.derivatives(0.0, m) == py.derivatives(0.0, m)


SPECIAL = [  # (settings, path-frame points (xi, eta, yaw)) with the start pose at the origin
    # Newton's projection not converged in its 30 steps; the lane change's start and end
    ({"maneuver": 3, "controller": 0}, [(12.5693624513424, -14.67332302207005, 0.0)]),
    ({"maneuver": 1}, [(23.832730577633335, -17.60204440953872, 0.0), (5.0, 0.0, 0.0), (25.0, 3.5, 0.0)]),
    ({"maneuver": 3, "slalom_amplitude": 2.0, "slalom_wavelength": 9.0, "maneuver_start": 0.0,
      "controller": 0},
     [(123.7388943002384, -1.0582575305959874, 0.0), (65.24275086631972, 0.964911400588683, 0.0)]),
    # the turn's entry; straight below the centre of a right turn (wrap(-pi): a zero remainder)
    ({"maneuver": 2, "turn_radius": -8.0},
     [(5.0, -20.0, -3.0), (5.0, 0.0, 0.0), (5.0, -16.0, -0.5 * math.pi)]),
    ({"maneuver": 2, "controller": 0},
     [(5.0, 0.0, 0.0), (5.0, 0.0, 0.5 * math.pi), (-1e3, 1e3, 0.0), (1e6, -1e6, 99.0)]),
]


@pytest.mark.parametrize("index", range(len(SPECIAL)))
def test_special_points(index):
    kw, points = SPECIAL[index]
    py, nat = pair(**kw)
    for xi, eta, yaw in points:
        for speed in (0.0, py.settings.gain_speed_min, py.settings.gain_speed_max, 5.0):
            m = Measurements(x=xi, y=eta, yaw=yaw, roll=0.1, speed=speed)
            assert nat.outputs(m) == as_list(py.commands(0.0, m), py.path_point(m)), m


def test_measurements_as_integers_and_sequences():
    py, nat = pair(maneuver=1)
    for m in (Measurements(x=20, y=1, speed=5), Measurements(x=3, yaw=1, speed=1), Measurements(speed=12)):
        assert nat.commands(0.0, m) == py.commands(0.0, m)
        values = [m.x, m.y, m.yaw, m.roll, m.roll_rate, m.steer, m.steer_rate, m.speed]
        assert nat.outputs(values) == nat.outputs(m) == nat.outputs(np.array(values, dtype=float))


def test_nonfinite_measurements_raise_as_measurements_check():
    py, nat = pair(maneuver=3)
    for field in ("x", "roll_rate", "speed"):
        for bad in (math.nan, math.inf, -math.inf):
            m = Measurements(**{field: bad, "speed": 5.0} if field != "speed" else {field: bad})
            with pytest.raises(ValueError) as expected:
                py.commands(0.0, m)
            for call in (lambda m=m: nat.commands(0.0, m), lambda m=m: nat.path_point(m),
                         lambda m=m: nat.advance(0.0, 0.1, m), lambda m=m: nat.step(1.0, m),
                         lambda m=m: nat.derivatives(0.0, m), lambda m=m: nat.outputs(m)):
                with pytest.raises(ValueError) as got:
                    call()
                assert str(got.value) == str(expected.value)
    with pytest.raises(ValueError, match="measurement roll = 'a'"):
        nat.outputs([0.0, 0.0, 0.0, "a", 0.0, 0.0, 0.0, 5.0])
    with pytest.raises(ValueError, match="must be 8 values"):
        nat.outputs([0.0] * 7)
    for h in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError) as expected:
            py.advance(0.0, h, Measurements(speed=5.0))
        with pytest.raises(ValueError) as got:
            nat.advance(0.0, h, Measurements(speed=5.0))
        assert str(got.value) == str(expected.value)


def _advance_cases(rng: np.random.Generator, s: RiderSettings, n: int) -> list[tuple[float, float, float]]:
    """(speed, initial integral, h): large and small speed errors, integrals at and near the limits."""
    tmax = s.max_drive_torque
    cases = []
    for _ in range(n):
        e = float(rng.choice([rng.uniform(-0.3, 0.3), rng.uniform(-6.0, 6.0), 0.0, rng.uniform(-1e-9, 1e-9)]))
        c = s.speed_kp * e
        edge = float(rng.choice([tmax, -tmax])) - c
        i0 = float(rng.choice([edge, edge + rng.uniform(-1.0, 1.0), edge * (1 + 1e-15),
                               rng.uniform(-3 * tmax, 3 * tmax), edge + rng.uniform(-1e-9, 1e-9)]))
        h = float(10.0 ** rng.uniform(-3.0, 1.0))
        if rng.random() < 0.1:
            h = float(rng.choice([0.0, 1e-3, 10.0]))
        cases.append((s.target_speed - e, i0, h))
    return cases


def _lines_run(function, calls) -> set[int]:
    code, seen = function.__code__, set()

    def tracer(frame, event, _arg):
        if frame.f_code is code:
            if event == "line":
                seen.add(frame.f_lineno)
            return tracer
        return None

    sys.settrace(tracer)
    try:
        calls()
    finally:
        sys.settrace(None)
    return seen


@pytest.mark.parametrize("kw", [{}, {"speed_ki": 0.0}, {"speed_tracking_time": 0.05, "max_drive_torque": 3.0},
                                {"speed_kp": 0.0, "speed_ki": 40.0}])
def test_advance_bit_for_bit_on_every_branch(kw):
    py, nat = pair(controller=0, **kw)
    cases = _advance_cases(np.random.default_rng(7), py.settings, 800)

    def run():
        for speed, i0, h in cases:
            m = Measurements(speed=speed)
            py.drive_integral = nat.drive_integral = i0
            py.advance(0.0, h, m)
            nat.advance(0.0, h, m)
            assert nat.drive_integral == py.drive_integral, (speed, i0, h)
            assert nat.t == h

    seen = _lines_run(Rider.advance, run)
    if not kw:  # every line of Rider.advance has run, but those that reject a bad step
        source, first = inspect.getsourcelines(Rider.advance)
        missing = {line for _, line in dis.findlinestarts(Rider.advance.__code__) if line is not None} - seen
        texts = [source[line - first].strip() for line in sorted(missing)]
        assert all(t.startswith(("msg = f\"h = ", "raise ValueError", "def advance")) for t in texts), texts


def test_advance_in_a_chain_of_steps():
    py, nat = pair(controller=0)
    rng = np.random.default_rng(11)
    t = 0.0
    for _ in range(1500):
        m = Measurements(speed=float(rng.choice([rng.uniform(0.0, 10.0), 5.0, 5.0 + 1e-3])))
        h = float(10.0 ** rng.uniform(-3.0, 1.0))
        py.advance(t, h, m)
        nat.advance(t, h, m)
        t += h
        assert nat.drive_integral == py.drive_integral
        assert nat.derivatives(t, m) == py.derivatives(t, m)


def trajectory(settings: RiderSettings, start: Measurements, n: int, seed: int):
    """(t_end, measurements) of a rider roughly on its path: varied steps, speed surges, laps of a turn."""
    rng = np.random.default_rng(seed)
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    lead = settings.target_speed * settings.maneuver_start
    t = xi = 0.0
    out = []
    for k in range(n):
        h = float(rng.choice([0.0, 1e-3, 0.01, 0.02, rng.uniform(0.0, 0.2)]))
        t += h
        speed = 5.0 + 3.0 * math.sin(0.4 * t) + (6.0 if (k // 200) % 3 == 1 else 0.0) + 1e-3 * rng.normal()
        xi += speed * h
        eta = 0.4 * math.sin(0.3 * t) + 0.05 * rng.normal()
        yaw = 0.2 * math.sin(0.7 * t)
        if settings.maneuver == 2 and xi > lead:  # ride the circle, lap after lap
            radius = settings.turn_radius
            phi = (xi - lead) / abs(radius)
            p_xi, p_eta = lead + abs(radius) * math.sin(phi), radius * (1.0 - math.cos(phi))
            yaw += math.copysign(phi, radius)
        else:
            p_xi, p_eta = xi, 0.0
        p_eta += eta
        out.append((t, Measurements(
            x=start.x + c * p_xi - s * p_eta, y=start.y + s * p_xi + c * p_eta, yaw=start.yaw + yaw,
            roll=0.1 * math.sin(2.0 * t), roll_rate=0.2 * math.cos(2.0 * t), steer=0.05 * math.sin(3.0 * t),
            steer_rate=0.15 * math.cos(3.0 * t), speed=speed)))
    return out


@pytest.mark.parametrize("kw", [{"maneuver": 0}, {"maneuver": 1, "controller": 0},
                                {"maneuver": 2, "turn_radius": -6.0}, {"maneuver": 3}])
def test_step_sequence_equals_advance_and_commands(kw):
    start = Measurements(x=2.0, y=-1.0, yaw=0.4, speed=5.0)
    py, nat = pair(start, **kw)
    t = 0.0
    for t_end, m in trajectory(py.settings, start, 2000, seed=kw["maneuver"]):
        py.advance(t, t_end - t, m)
        expected = as_list(py.commands(t_end, m), py.path_point(m))
        assert nat.step(t_end, m) == expected, (t_end, m)
        assert nat.drive_integral == py.drive_integral
        assert nat.t == t_end
        t = t_end


def test_states_restore_across_the_two():
    start = Measurements(speed=5.0)
    py, nat = pair(start, maneuver=1, controller=0)
    steps = trajectory(py.settings, start, 600, seed=3)
    t = 0.0
    for t_end, m in steps[:300]:
        py.advance(t, t_end - t, m)
        nat.step(t_end, m)
        t = t_end
    assert nat.get_state() == py.get_state()
    saved_py, saved_nat = json.loads(json.dumps(py.get_state())), json.loads(json.dumps(nat.get_state()))
    py2, nat2 = pair(start, maneuver=1, controller=0)
    py2.set_state(saved_nat)  # native -> Python
    nat2.set_state(saved_py)  # Python -> native
    nat2.t = t
    assert nat2.state_vector() == py2.state_vector() == py.state_vector()
    for t_end, m in steps[300:]:
        py2.advance(t, t_end - t, m)
        assert nat2.step(t_end, m) == as_list(py2.commands(t_end, m), py2.path_point(m))
        t = t_end
    nat3 = pair(start, maneuver=1, controller=0)[1]
    nat3.set_state_vector(py2.state_vector())
    assert nat3.get_state() == py2.get_state()
    for garbage in ({"version": 2, "drive_integral": 0.0}, {"version": 1, "drive_integral": math.nan},
                    {"version": 1, "drive_integral": True}, [1.0]):
        with pytest.raises(ValueError) as expected:
            py2.set_state(garbage)
        with pytest.raises(ValueError) as got:
            nat3.set_state(garbage)
        assert str(got.value) == str(expected.value)
    assert nat3.get_state() == py2.get_state()


def test_step_through_its_address_and_refused_steps_leave_the_struct_unchanged():
    start = Measurements(speed=5.0)
    _, nat = pair(start, maneuver=3)
    proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                             ctypes.POINTER(ctypes.c_double))
    step = proto(nat.step_function_address)
    ctx, size = nat.context_address, nat.context_size
    assert size == native.library().rk_sizeof_rider()
    steps = trajectory(nat.settings, start, 200, seed=5)
    for t_end, m in steps[:100]:
        nat.step(t_end, m)
    saved = ctypes.string_at(ctx, size)
    out = (ctypes.c_double * 7)(*range(7))
    good = (ctypes.c_double * 8)(*nat._load(steps[100][1]))
    t = nat.t
    for t_end, values, status in ((t + 0.1, [0.0, math.nan, 0, 0, 0, 0, 0, 5.0], native.MEASUREMENT),
                                  (t + 0.1, [0.0, 0, 0, 0, 0, 0, math.inf, 5.0], native.MEASUREMENT),
                                  (t - 1e-3, good[:], native.STEP), (math.nan, good[:], native.STEP),
                                  (math.inf, good[:], native.STEP)):
        assert step(ctx, t_end, (ctypes.c_double * 8)(*values), out) == status
        assert ctypes.string_at(ctx, size) == saved
        assert out[:] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    with pytest.raises(ValueError, match="h = "):
        nat.step(t - 1.0, steps[100][1])
    with pytest.raises(ValueError, match="measurement yaw = nan"):
        nat.step(t + 1.0, Measurements(yaw=math.nan))
    assert ctypes.string_at(ctx, size) == saved
    # a memcpy save and restore (what the FMU's front does) repeats a run bit for bit
    first = []
    for t_end, m in steps[100:]:
        assert step(ctx, t_end, nat._load(m), out) == native.OK
        first.append(out[:])
    ctypes.memmove(ctx, saved, size)
    assert [nat.step(t_end, m) for t_end, m in steps[100:]] == first


def test_absurd_measurements_raise_where_python_returns_nan():
    # the one intended difference: no non-finite output or state leaves the kernel
    start = Measurements(x=-1e308, speed=5.0)
    py, nat = pair(start, controller=0)
    m = Measurements(x=1.7e308, speed=5.0)
    assert math.isnan(py.commands(0.0, m).lateral_error)
    with pytest.raises(ValueError, match="outputs are not finite"):
        nat.commands(0.0, m)
    saved = ctypes.string_at(nat.context_address, nat.context_size)
    with pytest.raises(ValueError, match="integral would not be finite"):
        nat.step(1.0, Measurements(speed=-1e308))
    with pytest.raises(ValueError, match="outputs are not finite"):
        nat.step(1.0, m)
    assert ctypes.string_at(nat.context_address, nat.context_size) == saved
    py.advance(0.0, 1.0, Measurements(speed=-1e308))
    assert math.isnan(py.drive_integral)


def test_interface_like_control_rider():
    py, nat = pair(maneuver=2, controller=0)
    assert (nat.settings, nat.g, nat.start) == (py.settings, py.g, py.start)
    assert np.array_equal(nat.schedule.gains, py.schedule.gains)
    assert type(nat.path) is type(py.path)
    assert nat.t == 0.0 and nat.drive_integral == 0.0
    nat.drive_integral = 3
    assert nat.drive_integral == 3.0 and nat.state_vector() == [3.0]
    with pytest.raises(ValueError, match="t = nan"):
        nat.t = math.nan
    with pytest.raises(ValueError, match="gain_speed_min"):
        native.NativeRider(RiderSettings(gain_speed_min=0.5), CANONICAL, P.g, Measurements())
    with pytest.raises(TypeError):
        native.NativeRider(object(), CANONICAL, P.g, Measurements())
    assert native.unavailable_reason() == ""


def test_builds_with_the_warnings_as_errors(tmp_path):
    out = native.build(tmp_path / "k.so")
    lib = native._bind(ctypes.CDLL(str(out)))
    assert lib.rk_version() == native.VERSION


def test_loads_under_another_package_name():
    alias = "rider_native_test__rider"
    folder = ROOT / "fmu_src" / "rider"
    spec = importlib.util.spec_from_file_location(alias, folder / "__init__.py",
                                                  submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[alias] = module
    try:
        spec.loader.exec_module(module)
        nat_mod = importlib.import_module(f"{alias}.native")
        ctrl = importlib.import_module(f"{alias}.control")
        settings, start = ctrl.RiderSettings(maneuver=1), ctrl.Measurements(speed=5.0)
        py = Rider(RiderSettings(maneuver=1), CANONICAL, P.g, Measurements(speed=5.0))
        nat = nat_mod.NativeRider(settings, CANONICAL, P.g, start, schedule=py.schedule)
        m = ctrl.Measurements(x=12.0, y=0.5, speed=4.0)
        assert nat.outputs(m) == as_list(py.commands(0.0, Measurements(x=12.0, y=0.5, speed=4.0)),
                                         py.path_point(Measurements(x=12.0, y=0.5, speed=4.0)))
    finally:
        for name in [n for n in sys.modules if n == alias or n.startswith(alias + ".")]:
            del sys.modules[name]


# -- the gain table in C (gain_schedule.c) against lqr.GainSchedule (numpy) ----------------------------
def perturbed(rng: np.random.Generator) -> BenchmarkParameters:
    """The benchmark bicycle with each length and mass changed by up to 10 % (inertias by up to 5 %)."""
    values = P.to_dict()
    for name in ("w", "c", "rR", "rF", "xB", "zB", "xH", "zH", "mR", "mB", "mH", "mF"):
        values[name] *= 1.0 + rng.uniform(-0.1, 0.1)
    for name in ("IBxx", "IByy", "IBzz", "IHxx", "IHyy", "IHzz"):
        values[name] *= 1.0 + rng.uniform(-0.05, 0.05)
    return BenchmarkParameters(**values)


@pytest.mark.parametrize("seed", range(6))
def test_gain_table_in_c_equals_the_numpy_lqr_to_1e12(seed):
    rng = np.random.default_rng(seed)
    bicycle = P if seed == 0 else perturbed(rng)
    canonical = blinear.canonical_matrices(bicycle)
    settings = RiderSettings(lqr_roll_scale=float(rng.uniform(0.02, 0.2)), lqr_torque_scale=float(rng.uniform(2, 20)))
    weights, r = settings.lqr_weights()
    py = Rider(settings, canonical, bicycle.g, Measurements(speed=5.0)).schedule
    table = native.gain_schedule(canonical, bicycle.g, settings.speed_grid(), weights=weights, r=r)
    gains = np.array(table.gains)
    assert np.max(np.abs(gains - py.gains) / np.maximum(1.0, np.abs(py.gains))) < 1e-12
    assert np.array(table.feedforward).tolist() == py.feedforward.tolist()  # the same operations
    assert list(table.speeds) == py.speeds.tolist()


def test_gain_table_in_c_of_the_hand_tuned_law_is_its_gains():
    settings = RiderSettings(controller=0)
    py = Rider(settings, CANONICAL, P.g, Measurements(speed=5.0)).schedule
    nat = native.NativeRider(settings, CANONICAL, P.g, Measurements(speed=5.0)).schedule
    assert np.array(nat.gains).tolist() == py.gains.tolist()
    assert np.array(nat.feedforward).tolist() == py.feedforward.tolist()


def test_gain_table_in_c_is_made_once_per_values():
    settings = RiderSettings()
    a = native.NativeRider(settings, CANONICAL, P.g, Measurements(speed=5.0)).schedule
    b = native.NativeRider(settings, CANONICAL, P.g, Measurements(speed=2.0, x=3.0)).schedule
    c = native.NativeRider(RiderSettings(lqr_roll_scale=0.037), CANONICAL, P.g, Measurements(speed=5.0)).schedule
    assert a is b and a is not c


def test_a_sweep_cycling_through_200_rider_settings_makes_each_table_once():
    """A sweep's fastest axis a rider setting of 200 values, run for every speed: the second and later
    passes make no table (with 64 kept, first in first out, every case made its table anew)."""
    scales = [0.05 + 0.15 * k / 199 for k in range(200)]

    def tables():
        return [native.NativeRider(RiderSettings(lqr_roll_scale=x), CANONICAL, P.g,
                                   Measurements(speed=5.0)).schedule for x in scales]

    first, second = tables(), tables()
    assert all(a is b for a, b in zip(first, second))
    assert len({id(t) for t in first}) == 200


def test_the_least_recently_used_table_goes_first():
    keep = native.NativeRider(RiderSettings(lqr_roll_scale=0.0333), CANONICAL, P.g, Measurements()).schedule
    old = native.NativeRider(RiderSettings(lqr_roll_scale=0.0444), CANONICAL, P.g, Measurements()).schedule
    for k in range(native._SCHEDULES_KEPT - 1):  # noqa: SLF001 - the cache's size
        native.NativeRider(RiderSettings(lqr_roll_scale=0.3 + k * 1e-4), CANONICAL, P.g, Measurements())
        if k % 50 == 0:  # used again: stays
            assert native.NativeRider(RiderSettings(lqr_roll_scale=0.0333), CANONICAL, P.g,
                                      Measurements()).schedule is keep
    assert native.NativeRider(RiderSettings(lqr_roll_scale=0.0333), CANONICAL, P.g, Measurements()).schedule is keep
    assert native.NativeRider(RiderSettings(lqr_roll_scale=0.0444), CANONICAL, P.g, Measurements()).schedule \
        is not old  # the least recently used was dropped, and is made again


def test_gain_table_refusals_as_in_python():
    settings = RiderSettings(gain_speed_min=0.5)  # below the speed of no steady turn (about 0.58 m/s)
    with pytest.raises(ValueError) as py:
        Rider(settings, CANONICAL, P.g, Measurements())
    with pytest.raises(ValueError) as nat:
        native.NativeRider(settings, CANONICAL, P.g, Measurements())
    assert str(nat.value) == str(py.value)
    assert "no steady turn at about 0.5" in str(nat.value)


def test_the_native_rider_needs_no_numpy():
    code = (
        "import sys\n"
        "sys.modules['numpy'] = None\n"  # importing numpy would now fail
        f"sys.path.insert(0, {str(ROOT / 'fmu_src')!r})\n"
        "from rider import control, native\n"
        "from bicycle import BenchmarkParameters, native as kernel\n"
        "p = BenchmarkParameters.benchmark()\n"
        "r = native.NativeRider(control.RiderSettings(maneuver=1), kernel.canonical_matrices(p), p.g,\n"
        "                       control.Measurements(speed=5.0))\n"
        "print(r.step(0.01, control.Measurements(speed=5.0))[0])\n"
    )
    import subprocess

    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert math.isfinite(float(done.stdout))
