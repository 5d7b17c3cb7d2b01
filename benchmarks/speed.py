"""The five speed figures of the native kernel and the lean master, measured in one run.

Usage: ``python benchmarks/speed.py [--no-peer]``.  Builds the FMUs (and two
trivial pythonfmu FMUs) into a temporary folder, then prints the least times
of repeated runs (other load on the machine only adds time) of:

1. one right-hand side (accelerations with the constraints eliminated, pitch
   solved) through the Python path, the native kernel and pydy's Cython
   backend on the same Whipple model at the same state;
2. the monolithic 10 s ride (upright, roll rate 0.5 rad/s, 5 m/s,
   rtol = atol = 1e-8): ``bicycle.model.simulate`` against pydy-Cython with
   scipy's DOP853;
3. Bicycle.fmu alone, 10 s through fmpy's FMU2Slave, at 100 ms and 10 ms;
4. the lane change (both FMUs, 10 s at 10 ms) through the project's master,
   against the floor: two trivial pythonfmu FMUs exchanging 8 values each way,
   stepped by a hand-written FMU2Slave loop (and by the project's master);
5. memory: RSS per further Bicycle.fmu instance, and over 200
   instantiate/free cycles;
6. goal 3 of issue #20: the master's lane-change stepping (the C loop of
   ``cosim.engine.native``, and the Python loop) against a C host stepping the same
   two FMUs (``benchmarks/pair_host.c``, built here with the system
   compiler; its last row must equal the master's bit for bit), in time
   (least of interleaved rounds) and in instructions per communication step
   (callgrind, ``PYTHONHASHSEED=0``, counted between marks: the host's 1000
   steps over 1000; the master's run of 1000 steps less its run of 500, over
   500, in one process after a warm-up run);
7. goal 4: ``python -m cosim run lane-change --no-plots`` end to end against
   libcosim end to end (``benchmarks/_libcosim_lane_change.py``: the same
   package, values and outputs, a CSV), the two PNG pictures (the run with
   them less the run without) and the GIF (``--animate`` less the run with
   pictures), least of interleaved rounds.

``--goals`` measures 6 and 7 only.

The peer (pydy 0.9.4, cython) is installed into a virtual environment of its
own, ``benchmarks/.peer-venv``, never into the project's; where that cannot
be done the peer's figures are skipped and the script says so.  For the
record: no test asserts timings.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
import venv
from pathlib import Path

from bicycle import BenchmarkParameters, model
from bicycle_fmi import builder
from fmpy import extract, read_model_description
from pythonfmu import FmuBuilder

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from _slave import initialized  # noqa: E402

PEER_VENV = ROOT / "benchmarks" / ".peer-venv"
PEER_PACKAGES = ("pydy==0.9.4", "cython", "sympy==1.14.0", "numpy", "scipy", "setuptools")
RTOL = ATOL = 1e-8
# the lane change's connections: (source, output, target, input)
PAIR_CONNECTIONS = (*(("bicycle", n, "rider", n) for n in builder.SENSED),
                    *(("rider", n, "bicycle", n) for n in builder.DRIVEN))
PAIR_ROUNDS = 15


def best_time(function: object, repeat: int = 7, number: int = 1) -> float:
    """Least over ``repeat`` runs of the time of ``number`` calls, per call [s].

    The least, as ``timeit`` advises: other load on the machine only ever adds time.
    """
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            function()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


# -- 1 and 2: the physics --------------------------------------------------------------------------
def physics_state() -> tuple[BenchmarkParameters, list[float], list[float], model.State]:
    """The benchmark bicycle, a generic reduced state, the same as the peer's full state, the ride's start."""
    p = BenchmarkParameters.benchmark()
    s = model.initial_state(p, speed=5.0, roll=0.1, steer=0.05, roll_rate=0.3, steer_rate=-0.2)
    wh = model.whipple(p, "python")
    dep = wh.dependent_speeds(s.roll, s.pitch, s.steer, s.roll_rate, s.steer_rate, s.rear_wheel_rate)
    y = model.to_reduced(s)
    # the peer's state: x, y, yaw, roll, pitch, steer, wheel angles, then the six speeds
    full = [s.x, s.y, s.yaw, s.roll, s.pitch, s.steer, s.rear_wheel_angle, s.front_wheel_angle,
            s.roll_rate, s.steer_rate, s.rear_wheel_rate, *dep]
    ride = model.initial_state(p, speed=5.0, roll_rate=0.5)
    return p, y, full, ride


def peer(p: BenchmarkParameters, full: list[float], ride: model.State) -> dict | None:
    """The peer's figures, or None (with the reason printed)."""
    python = PEER_VENV / "bin" / "python"
    try:
        if not python.exists():
            print(f"installing the peer into {PEER_VENV} (a virtual environment of its own) ...", flush=True)
            venv.create(PEER_VENV, with_pip=True)
            subprocess.run([str(python), "-m", "pip", "install", "--quiet", *PEER_PACKAGES], check=True,
                           timeout=1800)
        wh = model.whipple(p, "python")
        dep = wh.dependent_speeds(ride.roll, ride.pitch, ride.steer, ride.roll_rate, ride.steer_rate,
                                  ride.rear_wheel_rate)
        request = {"parameters": list(p.as_tuple()), "state": full, "rtol": RTOL, "atol": ATOL,
                   "ride": [ride.x, ride.y, ride.yaw, ride.roll, ride.pitch, ride.steer,
                            ride.rear_wheel_angle, ride.front_wheel_angle, ride.roll_rate,
                            ride.steer_rate, ride.rear_wheel_rate, *dep]}
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            json.dump(request, f)
        done = subprocess.run([str(python), str(ROOT / "benchmarks" / "_pydy_peer.py"), f.name],
                              capture_output=True, text=True, check=True, timeout=3600)
        Path(f.name).unlink()
        return json.loads(done.stdout.splitlines()[-1])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError) as err:
        detail = getattr(err, "stderr", "") or ""
        print(f"peer skipped: pydy-Cython could not be set up or run here ({err}) {detail[-500:]}")
        return None


def rhs_figures(p: BenchmarkParameters, y: list[float]) -> dict[str, float]:
    """Seconds per right-hand side, per backend."""
    out = {}
    for backend in ("python", "native"):
        rhs = model.reduced_rhs(model.whipple(p, backend))
        out[backend] = best_time(lambda rhs=rhs: rhs(0.0, y), number=2000)
    return out


def ride_figures(p: BenchmarkParameters, ride: model.State) -> dict[str, float]:
    """Seconds per 10 s ride."""
    out = {}
    for backend in ("native", "python"):
        out[backend] = best_time(lambda b=backend: model.simulate(
            p, ride, 10.0, dt_output=10.0, rtol=RTOL, atol=ATOL, backend=b),
            repeat=5 if backend == "native" else 3)
    out["native_10ms_output"] = best_time(lambda: model.simulate(
        p, ride, 10.0, dt_output=0.01, rtol=RTOL, atol=ATOL, backend="native"), repeat=5)
    return out


# -- 3: Bicycle.fmu alone ----------------------------------------------------------------------------
def fmu_ride(path: Path, h: float, starts: dict[str, float], outputs: list[str]) -> float:
    """Seconds of 10 s of stepping at ``h`` (each step: doStep, then one getReal of ``outputs``)."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = initialized(md, extract(str(path)), starts)
    out = [vr[n] for n in outputs]
    n = round(10.0 / h)
    t0 = time.perf_counter()
    for k in range(n):
        fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        fmu.getReal(out)
    elapsed = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return elapsed


def exchange_steps(path: Path, inputs: list[str], starts: dict[str, float], values: list[list[float]],
                   h: float = 0.01) -> float:
    """Seconds of 1000 steps of one FMU as the master makes them (``Exchange.cycle``: set, step, get).

    ``values``: the inputs of each step (taken in turn).
    """
    from cosim.fmi.fmu import Exchange, Slave

    with Slave.from_fmu(path, path.stem) as slave:
        slave.setup(0.0, stop_time=1e9)
        if starts:
            slave.set(starts)
        slave.exit_initialization()
        outputs = [v.name for v in slave.model.modelVariables if v.causality == "output"]
        exchange = Exchange(slave, outputs, inputs)
        t0 = time.perf_counter()
        for k in range(1000):
            exchange.cycle(values[k % len(values)], k * h, h)
        return time.perf_counter() - t0


def each_fmu(bicycle: Path, rider: Path) -> dict[str, float]:
    """Seconds per 1000 master steps of each FMU alone, with the inputs of a lane change's first 10 s."""
    from cosim.engine.master import simulate
    from cosim.engine.plan import Connection, prepare
    from cosim.engine.scenario import load_scenario

    run = simulate(prepare(
        load_scenario("lane-change"), {"bicycle": bicycle, "rider": rider},
        [Connection(*c) for c in PAIR_CONNECTIONS], {}, stop_time=10.0, step=0.01))
    column = {c: i for i, c in enumerate(run.columns)}
    driven = [[row[column[f"rider.{n}"]] for n in builder.DRIVEN] for row in run.rows]
    sensed = [[row[column[f"bicycle.{n}"]] for n in builder.SENSED] for row in run.rows]
    rounds = range(7)
    return {"bicycle": min(exchange_steps(bicycle, list(builder.DRIVEN), {}, driven) for _ in rounds),
            "rider": min(exchange_steps(rider, list(builder.SENSED), {"maneuver": 1}, sensed)
                         for _ in rounds)}



# -- 4: the pair ---------------------------------------------------------------------------------------
TRIVIAL = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class {name}(Fmi2Slave):
        """Eight inputs, eight outputs: out_i = in_i + t."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.t = 0.0
            for i in range(8):
                setattr(self, f"in{{i}}", 0.0)
                setattr(self, f"out{{i}}", 0.0)
                self.register_variable(Real(f"in{{i}}", causality=Fmi2Causality.input,
                                            variability=Fmi2Variability.continuous, start=0.0))
                self.register_variable(Real(f"out{{i}}", causality=Fmi2Causality.output,
                                            variability=Fmi2Variability.continuous))

        def do_step(self, current_time, step_size):
            self.t = current_time + step_size
            for i in range(8):
                setattr(self, f"out{{i}}", getattr(self, f"in{{i}}") + self.t)
            return True
''')


def trivial_pair(out: Path) -> tuple[Path, Path]:
    """Build the two trivial FMUs."""
    fmus = []
    for name in ("TrivialA", "TrivialB"):
        script = out / f"{name.lower()}_bench.py"
        script.write_text(TRIVIAL.format(name=name))
        fmus.append(Path(FmuBuilder.build_FMU(script, dest=out, needsExecutionTool=False)))
    return fmus[0], fmus[1]


def hand_loop(a: Path, b: Path, h: float = 0.01) -> float:
    """The floor: 1000 steps, 8 values each way, a plain FMU2Slave loop."""
    slaves = []
    for path in (a, b):
        md = read_model_description(str(path))
        fmu = initialized(md, extract(str(path)), instance_name=path.stem)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        slaves.append((fmu, [vr[f"in{i}"] for i in range(8)], [vr[f"out{i}"] for i in range(8)]))
    (fa, ina, outa), (fb, inb, outb) = slaves
    ya = fa.getReal(outa)
    t0 = time.perf_counter()
    for k in range(1000):
        t = k * h
        yb = fb.getReal(outb)
        fa.setReal(ina, yb)
        fa.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        ya = fa.getReal(outa)
        fb.setReal(inb, ya)
        fb.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    elapsed = time.perf_counter() - t0
    for fmu, _, _ in slaves:
        fmu.terminate()
        fmu.freeInstance()
    return elapsed


def master_run(fmus: dict[str, Path], connections: list[tuple[str, str, str, str]],
               scenario: str = "straight-push", h: float = 0.01) -> float:
    """Seconds of stepping (not instantiation) of 10 s of a system through cosim.engine.master.

    The bundled ``scenario``'s parameters and disturbances are used only if
    its components are the system's.
    """
    import dataclasses

    from cosim.engine.master import simulate
    from cosim.engine.plan import Connection, prepare
    from cosim.engine.scenario import load_scenario

    sc = load_scenario(scenario)
    if set(sc.parameters) - set(fmus) or any(d.component not in fmus for d in sc.disturbances):
        sc = dataclasses.replace(sc, parameters={}, disturbances=())
    plan = prepare(sc, fmus, [Connection(*c) for c in connections], {}, stop_time=10.0,
                          step=h)
    result = simulate(plan)
    assert result.status == "completed", result.message
    return result.step_time


def pair_figures(out: Path, bicycle: Path, rider: Path, rounds: int = 9) -> dict[str, float]:
    """Seconds of 10 s at 10 ms: the floor, the master on the trivial pair, the lane change.

    The three are measured in turn, ``rounds`` times.  The figures are the
    least time of each (as ``timeit`` advises: other load on the machine only
    ever adds time, and this machine's speed drifts by tens of per cent), and
    their ratios; the medians of each round's ratios are given beside them.
    """
    a, b = trivial_pair(out)
    trivial_connections = [("a", f"out{i}", "b", f"in{i}") for i in range(8)]
    trivial_connections += [("b", f"out{i}", "a", f"in{i}") for i in range(8)]
    connections = list(PAIR_CONNECTIONS)
    floors, masters, lanes = [], [], []
    for _ in range(rounds):
        floors.append(hand_loop(a, b))
        masters.append(master_run({"a": a, "b": b}, trivial_connections))
        lanes.append(master_run({"bicycle": bicycle, "rider": rider}, connections, scenario="lane-change"))
    return {"floor": min(floors), "master_trivial": min(masters), "lane_change": min(lanes),
            "lane_change_median": statistics.median(lanes),
            "master_ratio": min(masters) / min(floors), "lane_ratio": min(lanes) / min(floors),
            "master_ratio_median": statistics.median(m / f for m, f in zip(masters, floors)),
            "lane_ratio_median": statistics.median(la / f for la, f in zip(lanes, floors))}


# -- 5: memory -----------------------------------------------------------------------------------------
def memory_figures(bicycle: Path) -> tuple[float, float]:
    """MiB over 200 cycles, MiB per further instance."""
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "_memory_probe.py"), str(bicycle)],
                          capture_output=True, text=True,
                          check=True, timeout=1200)
    cycles, per = (float(v) for v in done.stdout.split())
    return cycles, per


# -- 6: goal 3, the master's step against the C floor --------------------------------------------------
# the figures, before the C loop (2 cores; callgrind, PYTHONHASHSEED=0)
BASELINE_3 = {"master_ms": 17.3, "host_ms": 8.4, "master_instructions": 132.8e3, "host_instructions": 66.9e3}


def _host_spec(folder: Path, bicycle: Path, rider: Path) -> tuple[Path, list[float]]:
    """The C host's spec for the lane change (benchmarks/pair_host.c), and the master's last row."""
    from fmpy import extract as unzip

    from cosim.engine.master import simulate
    from cosim.engine.plan import Connection, prepare
    from cosim.engine.scenario import load_scenario

    plan = prepare(load_scenario("lane-change"), {"bicycle": bicycle, "rider": rider},
                          [Connection(*c) for c in PAIR_CONNECTIONS], {}, stop_time=10.0, step=0.01)
    reference = simulate(plan)
    lines, outputs = [], {}
    for i, (name, path) in enumerate((("bicycle", bicycle), ("rider", rider))):
        md = read_model_description(str(path))
        where = Path(unzip(str(path), unzipdir=str(folder / name)))
        lines.append(f"fmu {where} {md.coSimulation.modelIdentifier} {md.guid}")
        variables = {v.name: v for v in md.modelVariables}
        for key, value in plan.parameters.get(name, {}).items():
            kind = "integer" if variables[key].type in ("Integer", "Enumeration") else "real"
            lines.append(f"{kind} {i} {variables[key].valueReference} {value!r}")
        outputs[name] = [v.name for v in md.modelVariables if v.causality == "output"]
        lines += [f"out {i} {variables[n].valueReference} {'b' if variables[n].type == 'Boolean' else 'r'}"
                  for n in outputs[name]]
    for i, name in enumerate(("bicycle", "rider")):
        md_vars = {v.name: v for v in read_model_description(str((bicycle, rider)[i])).modelVariables}
        for c in PAIR_CONNECTIONS:
            if c[2] == name:
                lines.append(f"in {i} {md_vars[c[3]].valueReference} {outputs[c[0]].index(c[1])}")
    lines.append("h 0.01 1 100")
    spec = folder / "lane-change.spec"
    spec.write_text("\n".join(lines) + "\n")
    return spec, reference.rows[-1]


def _instructions(command: list[str], env: dict[str, str], folder: Path) -> list[int] | None:
    """Instructions callgrind counts between the marks (calls of getppid) of ``command`` (None: no valgrind).

    The counts of the stretches up to each mark from the one before (``--dump-before=getppid``), in
    order: the last ones end at the command's own marks (the FMUs' front may call getppid once before).
    """
    import re
    import shutil

    if shutil.which("valgrind") is None:
        return None
    out = folder / "callgrind.out"
    for old in folder.glob("callgrind.out*"):
        old.unlink()
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",  # noqa: S607
                    "--dump-before=getppid", *command], capture_output=True, text=True, env=env, timeout=1800,
                   check=True)
    counts = []
    for part in sorted(folder.glob("callgrind.out.*"), key=lambda p: int(p.suffix[1:])):
        found = re.search(r"^(?:summary|totals): (\d+)", part.read_text(errors="replace"), re.MULTILINE)
        counts.append(int(found.group(1)) if found else 0)
    return counts


def goal3(folder: Path, bicycle: Path, rider: Path, rounds: int = 7, callgrind: bool = True) -> None:
    """Print the master's stepping against the C host's, in time and instructions."""
    import shutil

    import fmpy

    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        print("   skipped: no C compiler for the C host")
        return
    host = folder / "pair_host"
    subprocess.run([cc, "-std=c99", "-O2", "-D_POSIX_C_SOURCE=200809L", "-Wall", "-Wextra", "-Werror",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(ROOT / "benchmarks" / "pair_host.c"),
                    "-o", str(host), "-ldl"], check=True)
    spec, last = _host_spec(folder, bicycle, rider)
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    python_env = {**env, "COSIM_STEPPING": "python"}
    steps = [sys.executable, str(ROOT / "benchmarks" / "_master_steps.py"), str(bicycle), str(rider)]
    hosts, loops, pythons = [], [], []
    for _ in range(rounds):
        done = subprocess.run([str(host), str(spec), "1000", "3"], capture_output=True, text=True, check=True)
        hosts += [float(line.split()[1]) for line in done.stdout.splitlines() if line.startswith("round")]
        host_last = [float(v) for v in done.stdout.splitlines()[-1].split()[1:]]
        for kind, env_of in ((loops, env), (pythons, python_env)):
            done = subprocess.run([*steps, "1000"], capture_output=True, text=True, env=env_of, check=True)
            kind.append(float(done.stdout.split()[-1]))
    same = host_last == last
    print(f"   C host's last row equals the master's bit for bit: {same}")
    host_t, loop_t, python_t = min(hosts), min(loops), min(pythons)
    print(f"   time, 1000 steps: C host {host_t * 1e3:6.2f} ms   master (C loop) {loop_t * 1e3:6.2f} ms   "
          f"master (Python loop) {python_t * 1e3:6.2f} ms")
    print(f"   master / C host = {loop_t / host_t:.2f} (goal <= 1.3; before: Python loop "
          f"{BASELINE_3['master_ms']} / {BASELINE_3['host_ms']} ms = "
          f"{BASELINE_3['master_ms'] / BASELINE_3['host_ms']:.2f}; this run's Python loop "
          f"{python_t / host_t:.2f})")
    if not callgrind:
        return
    # each stretch between two marks: the C host's 1000 steps; the master's lane change of 1000 steps and
    # of 500 steps (instantiation and all), whose difference is what 500 steps cost
    host_counts = _instructions([str(host), str(spec), "1000", "1"], env, folder)
    if host_counts is None:
        print("   callgrind skipped: no valgrind")
        return
    per = {"host": host_counts[-1] / 1000}
    for label, env_of in (("loop", env), ("python", python_env)):
        counts = _instructions([*steps, "0", "--marked"], env_of, folder) or [0, 0]
        per[label] = (counts[-2] - counts[-1]) / 500
    print("   instructions per step (callgrind, PYTHONHASHSEED=0; the host's 1000 steps / 1000, the "
          f"master's (1000-step run - 500-step run) / 500): C host "
          f"{per['host'] / 1e3:6.1f} k   master (C loop) {per['loop'] / 1e3:6.1f} k   master (Python loop) "
          f"{per['python'] / 1e3:6.1f} k")
    before = BASELINE_3["master_instructions"], BASELINE_3["host_instructions"]
    print(f"   master / C host = {per['loop'] / per['host']:.2f} (goal <= 1.3; before: "
          f"{before[0] / 1e3:.1f} k / {before[1] / 1e3:.1f} k = {before[0] / before[1]:.2f}; this run's "
          f"Python loop {per['python'] / per['host']:.2f})")


# -- 7: goal 4, cosim run end to end -------------------------------------------------------------------------
BASELINE_4 = {"run_s": 1.8, "plots_s": 1.2, "libcosim_s": 0.49, "gif_s": 30.0}


def _wall(command: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(command, cwd=cwd, check=False, capture_output=True, text=True)
    if done.returncode != 0:
        msg = f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()[-1000:]}"
        raise RuntimeError(msg)
    return time.perf_counter() - t0


def goal4(folder: Path, ssp: Path, rounds: int = 5) -> None:
    """Print ``cosim run`` end to end against libcosim's, the pictures' and the GIF's cost."""
    run = [sys.executable, "-m", "cosim", "run", "lane-change", "--ssp", str(ssp), "--out",
           str(folder / "out")]
    lib = [sys.executable, str(ROOT / "benchmarks" / "_libcosim_lane_change.py"), str(ssp),
           str(folder / "lc.csv")]
    plain, pictures, libs = [], [], []
    for _ in range(rounds):
        plain.append(_wall([*run, "--no-plots"], folder))
        pictures.append(_wall(run, folder))
        libs.append(_wall(lib, folder))
    gifs = [_wall([*run, "--animate"], folder) for _ in range(2)]
    ours, theirs = min(plain), min(libs)
    print(f"   cosim run --no-plots {ours:5.2f} s   libcosim {theirs:5.2f} s   ratio {ours / theirs:.2f} "
          f"(goal <= 2; "
          f"before: {BASELINE_4['run_s'] - BASELINE_4['plots_s']:.1f} s without the plots, libcosim "
          f"{BASELINE_4['libcosim_s']} s)")
    print(f"   the two pictures {min(pictures) - ours:5.2f} s (goal <= 0.5; before "
          f"{BASELINE_4['plots_s']} s)   "
          f"the GIF {min(gifs) - min(pictures):5.2f} s (goal <= 5; before about "
          f"{BASELINE_4['gif_s']:.0f} s)")


def main() -> None:
    """Build, measure, print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-peer", action="store_true", help="skip pydy-Cython")
    parser.add_argument("--goals", action="store_true", help="only the figures of issue #20's goals 3 and 4")
    parser.add_argument("--no-callgrind", action="store_true", help="goal 3 in time only")
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores; Python {sys.version.split()[0]}; least times of repeated runs")
    if args.goals:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            built = builder.build_all(out)
            print("\n6. goal 3: the master's lane change (10 s at 10 ms) against a C host of the same FMUs")
            goal3(out, built["Bicycle"], built["Rider"], callgrind=not args.no_callgrind)
            print("\n7. goal 4: cosim run lane-change end to end (least of rounds)")
            goal4(out, out / "BicycleRider.ssp")
        return
    p, y, full, ride = physics_state()
    the_peer = None if args.no_peer else peer(p, full, ride)
    rhs = rhs_figures(p, y)
    print("\n1. one right-hand side")
    print(f"   python path     {rhs['python'] * 1e6:8.2f} us")
    print(f"   native kernel   {rhs['native'] * 1e6:8.2f} us   python / native = "
          f"{rhs['python'] / rhs['native']:.1f}  (goal >= 20)")
    if the_peer:
        ours = model.reduced_rhs(model.whipple(p, "native"))(0.0, y)[7:]
        agree = max(abs(a - b) / max(1.0, abs(b)) for a, b in zip(ours, the_peer["accelerations"]))
        print(f"   pydy-Cython     {the_peer['rhs_s'] * 1e6:8.2f} us   pydy / native = "
              f"{the_peer['rhs_s'] / rhs['native']:.2f}  (goal > 1); accelerations agree to {agree:.1e}")
    rides = ride_figures(p, ride)
    print("\n2. monolithic 10 s ride, rtol = atol = 1e-8")
    print(f"   native, free steps          {rides['native'] * 1e3:8.2f} ms")
    print(f"   native, output every 10 ms  {rides['native_10ms_output'] * 1e3:8.2f} ms")
    print(f"   python, free steps          {rides['python'] * 1e3:8.2f} ms")
    peer_ride = the_peer["ride_s"] if the_peer else math.nan
    if the_peer:
        print(f"   pydy-Cython + DOP853        {peer_ride * 1e3:8.2f} ms ({the_peer['ride_evaluations']} "
              f"evaluations)   native / pydy = {rides['native'] / peer_ride:.2f}  (goal <= 0.5)")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        built = builder.build_all(out)
        bicycle, rider = built["Bicycle"], built["Rider"]
        print("\n3. Bicycle.fmu alone, 10 s through fmpy (doStep and one getReal of 8 outputs per step)")
        outputs = list(builder.SENSED)
        for h, goal in ((0.1, 1.0), (0.01, 2.0)):
            t = min(fmu_ride(bicycle, h, {"rollRate_start": 0.5}, outputs) for _ in range(7))
            ratio = f"   / pydy ride = {t / peer_ride:.2f}  (goal <= {goal:g})" if the_peer else ""
            print(f"   {h * 1e3:5g} ms steps  {t * 1e3:8.2f} ms{ratio}")
        pair = pair_figures(out, bicycle, rider, PAIR_ROUNDS)
        print(f"\n4. two FMUs, 10 s at 10 ms (stepping, without instantiation; least of "
              f"{PAIR_ROUNDS} rounds, medians of the rounds' ratios in brackets)")
        print(f"   floor: trivial pair, hand FMU2Slave loop    {pair['floor'] * 1e3:8.2f} ms")
        print(f"   trivial pair through the project's master   {pair['master_trivial'] * 1e3:8.2f} ms"
              f"   master / floor = {pair['master_ratio']:.2f} ({pair['master_ratio_median']:.2f})")
        print(f"   lane change through the project's master    {pair['lane_change'] * 1e3:8.2f} ms"
              f"   / floor = {pair['lane_ratio']:.2f} ({pair['lane_ratio_median']:.2f})  (goal <= 2); "
              f"{10.0 / pair['lane_change']:.0f} x real time (goal >= 300; median of the rounds "
              f"{10.0 / pair['lane_change_median']:.0f} x; the floor itself: {10.0 / pair['floor']:.0f} x)")
        alone = each_fmu(bicycle, rider)
        print("   each FMU alone, 1000 steps as the master makes them (set inputs, step, get outputs), with "
              "the lane change's inputs:")
        bike, rider_alone = alone["bicycle"] * 1e3, alone["rider"] * 1e3
        print(f"     Bicycle.fmu {bike:8.2f} ms    Rider.fmu {rider_alone:8.2f} ms")
        cycles, per = memory_figures(bicycle)
        print("\n5. memory (Bicycle.fmu, in a fresh process)")
        per_cycle = cycles / 200 * 1024
        print(f"   RSS growth over 200 instantiate/free cycles  {cycles:6.2f} MiB  ({per_cycle:.2f} kB per "
              "cycle; pythonfmu 0.7.0's binary, which the front's bridge replaced, leaked about 1 kB)")
        print(f"   each further live instance                   {per:6.3f} MiB  (goal <= 0.2)")
        gc.collect()


if __name__ == "__main__":
    main()
