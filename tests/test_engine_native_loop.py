"""The master's C stepping loop (cosim.engine.native) gives the Python loop's rows, bit for bit.

``COSIM_STEPPING=python`` steps in Python, the reference; every test runs the
same plan both ways and compares everything the run recorded and how it
ended: every bundled scenario in both algorithms, a fall, an input the FMU
refuses, disturbances switching inside a run and at its end, an interrupt,
a stop time that is no multiple of the step.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
from pathlib import Path

import pytest

import cosim.engine.native as native
from cosim.errors import FmuCallError
from cosim.engine.master import simulate
from cosim.engine.plan import Connection, prepare
from cosim.engine.scenario import Disturbance, list_scenarios, load_scenario
from cosim.system.ssp import read_ssp
from native_kernels import Library

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def loaded(system, tmp_path_factory):
    return read_ssp(system, tmp_path_factory.mktemp("loaded"))


@pytest.fixture
def counted(monkeypatch):
    """How many times the C loop was entered (so that no test compares Python with Python)."""
    assert native.library() is not None, native.unavailable_reason()
    calls = [0]
    steps = native.Stepper.steps

    def counting(self, *args):
        calls[0] += 1
        return steps(self, *args)
    monkeypatch.setattr(native.Stepper, "steps", counting)
    return calls


def plan_of(loaded, scenario, **kwargs):
    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    return prepare(sc, loaded.fmus, [Connection(*c) for c in loaded.connections], loaded.parameters, **kwargs)


def both(plan, monkeypatch, **kwargs):
    """(C loop's result or error, Python loop's) of the same plan."""
    def one():
        try:
            return simulate(plan, **kwargs), None
        except FmuCallError as err:
            return err.result, str(err)
    in_c = one()
    with monkeypatch.context() as m:
        m.setenv("COSIM_STEPPING", "python")
        m.setattr(native, "_library", Library(native.KERNEL, native._bind, native._library.abi, ctypes.PyDLL))
        in_python = one()
    return in_c, in_python


def assert_same(c, python):
    (a, a_error), (b, b_error) = c, python
    assert a_error == b_error
    assert (a.status, a.message, a.fell, a.fall_time, a.last_step) == (b.status, b.message, b.fell, b.fall_time,
                                                                        b.last_step)
    assert a.columns == b.columns
    assert a.times == b.times
    assert a.rows == b.rows  # every value, bit for bit


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("scenario", list_scenarios())
def test_every_bundled_scenario_in_c_equals_python(loaded, monkeypatch, counted, scenario, algorithm):
    c, python = both(plan_of(loaded, scenario, algorithm=algorithm, stop_time=6.0), monkeypatch)
    assert_same(c, python)
    assert c[0].status == "completed" and len(c[0].rows) > 500 and counted[0] >= 1


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_fall_in_c_equals_python(loaded, monkeypatch, counted, algorithm):
    c, python = both(plan_of(loaded, "slow-balance", without=("rider",), algorithm=algorithm), monkeypatch)
    assert_same(c, python)
    assert c[0].fell and c[0].status == "terminated" and 1.0 < c[0].fall_time < 5.0


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_an_input_the_fmu_refuses_in_c_equals_python(loaded, monkeypatch, counted, algorithm):
    """A lateral force beyond the bicycle's bounds at 1.5 s: fmi2DoStep returns fmi2Error."""
    base = load_scenario("straight-push")
    bad = dataclasses.replace(base, disturbances=(Disturbance("bicycle", "lateralForce", (1.0, 1.5), (50.0, 1e12)),))
    c, python = both(plan_of(loaded, bad, algorithm=algorithm), monkeypatch)
    assert_same(c, python)
    assert c[1] is not None and "fmi2DoStep" in c[1] and c[0].times[-1] == 1.5


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_disturbances_switching_anywhere_in_c_equal_python(loaded, monkeypatch, counted, algorithm):
    """Switch times on, between and just off the communication points, one at the stop time."""
    base = load_scenario("straight-push")
    pushes = (Disturbance("bicycle", "lateralForce", (0.0, 0.3, 1.0049999999, 2.5 + 1e-10, 3.333, 4.0),
                          (5.0, -20.0, 30.0, 0.0, 12.5, -1.0)),
              Disturbance("bicycle", "rollTorque", (0.5, 1.7), (2.0, 0.0)))
    plan = plan_of(loaded, dataclasses.replace(base, disturbances=pushes), algorithm=algorithm, stop_time=4.0)
    c, python = both(plan, monkeypatch)
    assert_same(c, python)
    force = c[0].series("bicycle.lateralForce")
    assert {5.0, -20.0, 30.0, 0.0, 12.5, -1.0} <= set(force.tolist())
    assert counted[0] >= 6  # a call per stretch between switches


def test_a_stop_time_off_the_grid_ends_with_the_same_short_step(loaded, monkeypatch, counted):
    c, python = both(plan_of(loaded, "lane-change", stop_time=2.345), monkeypatch)
    assert_same(c, python)
    assert c[0].times[-1] == 2.345 and math.isclose(c[0].last_step, 0.005)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_an_interrupt_between_slices_in_c_equals_python(loaded, monkeypatch, counted, algorithm):
    """With slices of no time, the C loop asks for a stop at every point, as the Python loop does."""
    monkeypatch.setattr(native, "SLICE_SECONDS", 0.0)
    plan = plan_of(loaded, "lane-change", algorithm=algorithm, stop_time=3.0)

    def runs():
        reached = [0.0]

        def stop():
            return "SIGINT" if reached[0] >= 0.4 else None
        return {"progress": lambda f: reached.__setitem__(0, f), "stop": stop}
    a = simulate(plan, **runs())
    monkeypatch.setenv("COSIM_STEPPING", "python")
    monkeypatch.setattr(native, "_library", Library(native.KERNEL, native._bind, native._library.abi, ctypes.PyDLL))
    b = simulate(plan, **runs())
    assert_same((a, None), (b, None))
    assert a.status == "interrupted" and a.message == "interrupted by SIGINT at t = 1.2 s" and len(a.rows) == 121
    assert counted[0] >= 120


def test_the_c_loop_returns_to_python_at_every_slice(loaded, monkeypatch, counted):
    """A slice of no time: one step per call; the rows are the same."""
    plan = plan_of(loaded, "lane-change", stop_time=0.5)
    whole = simulate(plan)
    calls = counted[0]
    monkeypatch.setattr(native, "SLICE_SECONDS", 0.0)
    sliced = simulate(plan)
    assert sliced.rows == whole.rows and sliced.times == whole.times
    assert calls == 1 and counted[0] - calls == 50


def test_the_python_loop_is_the_fallback_with_one_line_saying_so(loaded, monkeypatch, caplog, tmp_path):
    not_built = dataclasses.replace(native.KERNEL, name="_loop_not_built.so")
    monkeypatch.setattr(native, "_library", Library(not_built, native._bind, native._library.abi, ctypes.PyDLL))
    monkeypatch.setenv("CC", "no-such-cc")  # and not to be compiled into the (empty) cache on first use
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    with caplog.at_level("WARNING", logger="cosim.engine.native"):
        first = simulate(plan_of(loaded, "lane-change", stop_time=0.5))
        simulate(plan_of(loaded, "lane-change", stop_time=0.5))
    lines = [r.getMessage() for r in caplog.records if r.name == "cosim.engine.native"]
    assert len(lines) == 1
    assert lines[0].startswith(f"the master steps in Python: {native.HERE / '_loop_not_built.so'} is not built, "
                               "and there is no C compiler (CC='no-such-cc') to compile it into ")
    assert first.status == "completed" and len(first.rows) == 51


def test_the_loop_is_built_warning_free_and_clean_under_valgrind(tmp_path):
    import shutil
    import subprocess

    built = native.build(tmp_path / "_loop.so")  # -Wall -Wextra -Werror
    assert built.is_file()
    assert Path(native.HERE / "loop.c").read_text().count("#include") == 3  # no header of the FMI standard needed
    if shutil.which("valgrind") is None:
        pytest.skip("no valgrind")
    host = tmp_path / "host.c"
    host.write_text(HOST)
    exe = tmp_path / "host"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", str(host), "-o", str(exe), "-ldl"], check=True)
    done = subprocess.run(["valgrind", "--error-exitcode=9", "--leak-check=full", str(exe), str(built)],
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split() == ["rows", "3", "outcome", "2", "which", "1", "status", "2"]


# A host of the loop alone, with two fake FMUs: the second discards its third step.
HOST = r"""
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
typedef struct { void *set_real, *do_step, *get_real, *get_boolean, *instance, *logged;
    int64_t n_in; void *in_vr, *in_source, *in_index, *in_values;
    int64_t n_out, n_real; void *real_vr, *real_at, *real_values;
    int64_t n_bool; void *bool_vr, *bool_at, *bool_values, *values, *stepped; } comp;
typedef struct { int64_t n; void *components, *order; int32_t jacobi, r0; int64_t s, q, scale; double h;
    int64_t n_dist; void *dist_now, *dist_next; int64_t switch_at, width; void *rows, *times;
    int64_t done; int32_t which, function, status, r1; int64_t since; } run;
static double state[2];
static int steps[2];
static int set_real(void *c, const unsigned *vr, size_t n, const double *v) { (void)vr; state[*(int *)c] += n ? v[0] : 0; return 0; }
static int get_real(void *c, const unsigned *vr, size_t n, double *v) { (void)vr; for (size_t i = 0; i < n; i++) v[i] = state[*(int *)c]; return 0; }
static int get_boolean(void *c, const unsigned *vr, size_t n, int *v) { (void)c; (void)vr; memset(v, 0, n * sizeof *v); return 0; }
static int do_step(void *c, double t, double h, int x) { (void)t; (void)h; (void)x; int i = *(int *)c; return ++steps[i] == 4 && i == 1 ? 2 : 0; }
int main(int argc, char **argv) {
    if (argc != 2) return 2;
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 3; }
    int (*cl_steps)(run *, int64_t, int64_t, double);
    *(void **)&cl_steps = dlsym(lib, "cl_steps");
    int ids[2] = {0, 1}; int64_t logged[2] = {0, 0};
    unsigned vr[1] = {0}; int32_t src[2] = {1, 0}, idx[1] = {0}, at[1] = {0}, order[2] = {0, 1};
    double in_values[2][1], real_values[2][1], values[2][1] = {{0}, {0}}, stepped[2][1], rows[5 * 3], times[5];
    double dist[1] = {1.5};
    int bools[1];
    comp c[2];
    memset(c, 0, sizeof c);
    for (int i = 0; i < 2; i++) {
        c[i].set_real = (void *)set_real; c[i].do_step = (void *)do_step; c[i].get_real = (void *)get_real;
        c[i].get_boolean = (void *)get_boolean; c[i].instance = &ids[i]; c[i].logged = &logged[i];
        c[i].n_in = 1; c[i].in_vr = vr; c[i].in_source = &src[i]; c[i].in_index = idx; c[i].in_values = in_values[i];
        c[i].n_out = 1; c[i].n_real = 1; c[i].real_vr = vr; c[i].real_at = at; c[i].real_values = real_values[i];
        c[i].n_bool = 0; c[i].bool_vr = vr; c[i].bool_at = at; c[i].bool_values = bools;
        c[i].values = values[i]; c[i].stepped = stepped[i];
    }
    run r;
    memset(&r, 0, sizeof r);
    r.n = 2; r.components = c; r.order = order; r.s = 0; r.q = 1; r.scale = 100; r.h = 0.01;
    r.n_dist = 1; r.dist_now = dist; r.dist_next = dist; r.switch_at = -1; r.width = 3; r.rows = rows; r.times = times;
    int outcome = cl_steps(&r, 0, 5, 1.0);
    printf("rows %lld outcome %d which %d status %d\n", (long long)r.done, outcome, r.which, r.status);
    dlclose(lib);
    return 0;
}
"""
