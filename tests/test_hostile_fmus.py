"""The FMUs against the second round of hostile input (issue 23, the items the FMUs answer).

Each test names its item.  A crash or a hang of the host would be the
child's (every case runs in a process of its own: the project's C hosts, or
tests/support/fmi_probe.py through ctypes, or the command line), seen here as its
exit status; each refusal must be one logged line that names the thing.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from support.c_host import clean_env, run_host
from fmpy import read_model_description

pytestmark = pytest.mark.integration

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
HERE = Path(__file__).parent
SUPPORT = HERE / "support"
ROOT = HERE.parent


def probe(fmu: Path, scenario: str, other: Path | None = None, env: dict[str, str] | None = None) -> dict:
    import json

    args = [sys.executable, str(SUPPORT / "fmi_probe.py"), str(fmu), scenario, *([str(other)] if other else [])]
    done = subprocess.run(args, capture_output=True, text=True, timeout=300, check=False,
                          env={**os.environ, **(env or {})})
    assert done.returncode == 0, f"the host process ended with {done.returncode}:\n{done.stderr[-3000:]}"
    return json.loads(done.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def threads_host(tmp_path_factory) -> Path:
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        pytest.skip("no C compiler to build the test host")
    import fmpy
    out = tmp_path_factory.mktemp("threads") / "threads_host"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(HERE / "host" / "threads_host.c"), "-o", str(out), "-ldl", "-lpthread"], check=True)
    return out


def extract(fmu: Path, folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def logged_errors(done: subprocess.CompletedProcess) -> list[str]:
    return [line.split(": ", 1)[1] for line in done.stderr.splitlines() if line.startswith("[host] 3")]


# -- 1. a literal %20 in the path --------------------------------------------------------------------
@pytest.mark.parametrize("name", ["x%20y", "a b=c%d", "%2520"])
def test_1_a_folder_whose_name_looks_encoded_runs_in_a_c_host(host, fmus, tmp_path, name):
    folder = extract(fmus["Bicycle"], tmp_path / name)
    done = run_host(host, "Bicycle", fmus["Bicycle"], folder, clean_env(), stop=0.05)
    assert done.returncode == 0, done.stderr[-2000:]


def test_1_a_run_whose_temporary_folder_has_a_literal_percent_20_completes(tmp_path):
    tmp = tmp_path / "x%20y"
    tmp.mkdir()
    done = subprocess.run([sys.executable, "-m", "cosim", "run", "lane-change", "--stop-time", "1",
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "TMPDIR": str(tmp)}, cwd=ROOT, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = (tmp_path / "out" / "lane-change.csv").read_text().splitlines()
    assert len(rows) == 1 + 101
    assert list(tmp.iterdir()) == []  # the run folder went with the run


# -- 2. slavemodule.txt naming a module that is not there ----------------------------------------------
@pytest.fixture()
def nosuchmodule(fmus, tmp_path) -> Path:
    folder = extract(fmus["Bicycle"], tmp_path / "nosuchmodule")
    (folder / "resources" / "slavemodule.txt").write_text("nosuchmodule\n")
    return folder


def test_2_a_missing_slave_module_is_one_line_in_a_c_host(host, fmus, nosuchmodule):
    done = run_host(host, "Bicycle", fmus["Bicycle"], nosuchmodule, clean_env(), stop=0.05)
    assert done.returncode == 3, done.stderr  # NULL from fmi2Instantiate, no signal
    (line,) = logged_errors(done)[:1]
    assert "names the slave module 'nosuchmodule', this FMU's is 'bicycle_fmu'" in line


def test_2_a_missing_slave_module_is_one_line_in_a_python_host(fmus, nosuchmodule):
    code = ("import sys; sys.path.insert(0, %r)\n"
            "from fmi_probe import Raw\n"
            "fmu = Raw(%r, %r)\n"
            "print(fmu.instantiate() is None, fmu.errors())\n") % (str(SUPPORT), str(fmus["Bicycle"]), str(nosuchmodule))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("True [")
    assert "names the slave module 'nosuchmodule'" in done.stdout


# -- 3. threads instantiating at once, as the first instances of a process -------------------------------
@pytest.mark.parametrize("model", ["Bicycle", "Rider"])
def test_3_eight_threads_of_a_c_host_instantiate_at_once(threads_host, fmus, tmp_path, model):
    folder = extract(fmus[model], tmp_path / model)
    guid = read_model_description(str(fmus[model])).guid
    done = subprocess.run([str(threads_host), str(folder), model, guid, "8"], capture_output=True, text=True,
                          env=clean_env(), timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip() == "ok 8 of 8"


def test_3_eight_threads_of_a_python_host_instantiate_at_once(fmus):
    code = f"""
import sys, threading
sys.path.insert(0, {str(SUPPORT)!r})
from fmi_probe import Raw
fmus = [Raw({str(fmus['Bicycle'])!r}) for _ in range(4)] + [Raw({str(fmus['Rider'])!r}) for _ in range(4)]
barrier, results = threading.Barrier(8), []
def run(fmu):
    barrier.wait()
    c = fmu.instantiate()
    ok = c is not None and fmu.initialize(c) == [0, 0, 0] and all(fmu.step(c, 0.01 * k, 0.01) == 0 for k in range(5))
    results.append((ok, fmu.errors()))
threads = [threading.Thread(target=run, args=(f,)) for f in fmus]
for t in threads: t.start()
for t in threads: t.join()
print(sum(ok for ok, _ in results), [e for _, e in results if e])
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip() == "8 []"


# -- 4. a communication step of 1e50 s ---------------------------------------------------------------------
def test_4_a_huge_step_ends_bounded_in_work_with_one_line(fmus):
    r = probe(fmus["Bicycle"], "huge_steps")
    for case in ("1e50", "1e300", "max"):
        assert r[case]["status"] == DISCARD, r[case]
        (message,) = [m for m in r[case]["messages"] if "steps" in m]
        assert "more than 20000 steps" in message and "too long for one step" in message
        assert r[case]["last_successful_time"] == 0.0


def test_4_the_rider_takes_a_huge_step_at_once(fmus):
    r = probe(fmus["Rider"], "huge_steps")
    assert {r[case]["status"] for case in ("1e50", "1e300", "max")} == {OK}


# -- 11. the resources of another FMU ---------------------------------------------------------------------
def test_11_the_resources_of_another_fmu_are_refused(fmus):
    for mine, theirs, module in (("Bicycle", "Rider", "rider_fmu"), ("Rider", "Bicycle", "bicycle_fmu")):
        r = probe(fmus[mine], "resources_of_another_fmu", fmus[theirs])
        assert r["null"] is True
        (line,) = r["errors"][:1]
        assert f"names the slave module '{module}'" in line and "the resources are another FMU's" in line


# -- 12. an edited serialized state ---------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["Bicycle", "Rider"])
def test_12_a_state_whose_header_and_content_disagree_on_the_time_is_refused(fmus, model):
    r = probe(fmus[model], "header_time_edited")
    time = r["time"]
    for case, header, content in (("header_100", "100.0", repr(time)), ("header_minus_zero", "-0.0", repr(time)),
                                  ("content_100", repr(time), "100.0")):
        assert r[case]["status"] == ERROR, (case, r[case])
        (line,) = r[case]["errors"]
        assert f"its header says t = {header} s, its content t = {content} s" in line
    assert r["then"] == OK  # the instance went on from its own state


# -- 16. the project's environment variables --------------------------------------------------------------------
@pytest.mark.parametrize(("variable", "value"), [("BICYCLE_BACKEND", "garbage"), ("BICYCLE_FMU_NATIVE_STEP", "no"),
                                                   ("BICYCLE_FMU_MIRROR", "1")])
def test_16_an_environment_variable_of_no_known_value_is_refused_at_instantiation(host, fmus, tmp_path, variable,
                                                                                 value):
    folder = extract(fmus["Rider"], tmp_path / "rider")
    done = run_host(host, "Rider", fmus["Rider"], folder, clean_env(**{variable: value}), stop=0.05)
    assert done.returncode == 3
    (line,) = logged_errors(done)
    assert line.startswith(f'the environment variable {variable} = "{value}" is not one of ')


# -- 17. every parameter at its declared bound -------------------------------------------------------------------
# What else must hold, besides a parameter's own bounds: a refusal at a bound must name one of these, and the
# parameter's description must say it.
CONDITIONS = ("positive definite", "triangle inequality", "trail", "front wheel", "rolling constraints",
              "no steady turn", "10000 grid speeds", "gainSpeedMin")


@pytest.mark.parametrize("model", ["Bicycle", "Rider"])
def test_17_a_parameter_at_its_declared_bound_is_accepted_or_its_description_says_why_not(fmus, model):
    from cosim.errors import FmuCallError
    from cosim.fmi.fmu import Slave

    md = read_model_description(str(fmus[model]))
    checked = 0
    for v in md.modelVariables:
        for side in ("min", "max"):
            bound = getattr(v, side, None)
            if v.causality != "parameter" or bound is None:
                continue
            value = float(bound) if v.type == "Real" else int(bound)
            with Slave.from_fmu(fmus[model], "bounds") as s:
                s.setup(0.0)
                try:
                    s.set({v.name: value})
                    s.exit_initialization()
                except FmuCallError as err:
                    named = [c for c in CONDITIONS if c in str(err) and c in (v.description or "")]
                    assert named, f"{v.name} = {bound} ({side}) refused: {err}; description: {v.description}"
            checked += 1
    assert checked > (40 if model == "Bicycle" else 30)


# -- 18. messages that name the right variable, by its FMI name -----------------------------------------------
def test_18_the_rider_names_the_bicycle_parameters_for_a_bicycle_without_steady_turn(fmus):
    from cosim.errors import FmuCallError
    from cosim.fmi.fmu import Slave

    with Slave.from_fmu(fmus["Rider"], "r") as s, pytest.raises(FmuCallError) as err:
        s.setup(0.0)
        s.set({"zB": 0.0})
        s.exit_initialization()
    text = str(err.value)
    assert "the bicycle's parameters give a linearized bicycle with no steady turn at about 2.2 m/s" in text
    assert "raise gainSpeedMin above it, or change the bicycle's parameters" in text


def test_18_the_rider_refuses_in_fmi_names_only(fmus):
    from cosim.errors import FmuCallError
    from cosim.fmi.fmu import Slave

    from rider.control import SETTINGS_TABLE
    python_names = {name for name, *_ in SETTINGS_TABLE if "_" in name}
    for values in ({"gainSpeedMax": 0.5}, {"turnRadius": 0.2}, {"zB": 0.0}, {"gainSpeedStep": 1e-6}):
        with Slave.from_fmu(fmus["Rider"], "r") as s, pytest.raises(FmuCallError) as err:
            s.setup(0.0)
            s.set(values)
            s.exit_initialization()
        words = set(str(err.value).replace("(", " ").replace(")", " ").replace(",", " ").split())
        assert not words & python_names, (values, str(err.value))


def test_18_a_start_speed_of_1e308_is_refused_naming_it(tmp_path):
    done = subprocess.run([sys.executable, "-m", "cosim", "run", "lane-change", "--set", "bicycle.speed_start=1e308",
                           "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT, timeout=300,
                          check=False)
    assert done.returncode == 2
    assert done.stderr == ("error: --set bicycle.speed_start = 1e+308: outside the declared min -1000.0 and max "
                           "1000.0 of 'speed_start'\n")


# -- 20 (the FMU's side). a broken script: one line saying what is wrong -------------------------------------
@pytest.mark.parametrize(("change", "words"), [
    (lambda text: "def broken(:\n" + text, "SyntaxError: "),
    (lambda text: "import no_such_package\n" + text, "ModuleNotFoundError: No module named 'no_such_package'"),
])
def test_20_a_broken_script_is_one_line_naming_what_is_wrong(host, fmus, tmp_path, change, words):
    folder = extract(fmus["Bicycle"], tmp_path / "broken")
    script = folder / "resources" / "bicycle_fmu.py"
    script.write_text(change(script.read_text()))
    done = run_host(host, "Bicycle", fmus["Bicycle"], folder, clean_env(), stop=0.05)
    assert done.returncode == 3
    (line, *_) = logged_errors(done)
    assert line.startswith("cannot import the slave module 'bicycle_fmu': ") and words in line
    assert "(bicycle_fmu.py, line 1)" in line
