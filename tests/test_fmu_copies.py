"""Copies and builds of the FMUs in one process: each runs on its own code, and none becomes the host's.

A host may extract an FMU twice (two instances, a tool that reloads a
model), free one copy and remove its folder while the other runs on, or load
two different builds of one FMU.  Each case runs in a process of its own
(plain fmpy, as a user would write it), and its results must equal those of
the same FMU alone in a fresh process, bit for bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

# the child: FMUs from folders, instantiated, freed and removed in the order of its arguments
CHILD = r"""
import json, shutil, sys
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

fmu, plan = sys.argv[1], json.loads(sys.argv[2])
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
slaves, rows = {}, {}

def instantiate(name, folder):
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(loggingOn=True)  # fmpy prints what the FMU logs
    slaves[name] = (s, folder)

def run(names, starts):  # the instances initialized, then stepped in turn
    for name in names:
        s = slaves[name][0]
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([vr[k] for k in starts], list(starts.values()))
        s.exitInitializationMode()
        rows[name] = [s.getReal([vr[n] for n in outputs])]
    for k in range(50):
        for name in names:
            s = slaves[name][0]
            s.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
            rows[name].append(s.getReal([vr[n] for n in outputs]))

for action, name, *rest in plan:
    if action == "instantiate":
        instantiate(name, rest[0])
    elif action == "run":
        run(name.split(","), rest[0])
    elif action == "free":
        s, folder = slaves.pop(name)
        if name in rows:
            s.terminate()
        s.freeInstance()
        shutil.rmtree(folder)
top = sorted({m.split(".")[0] for m in sys.modules})
print(json.dumps({"rows": rows, "modules": top, "path": sys.path}))
"""

STARTS = {"Bicycle": {"roll_start": 0.05, "speed_start": 4.0},
          "Rider": {"speed": 4.0, "roll": 0.02, "rollRate": -0.1, "steer": 0.01}}
ORDERS = {  # the first copy freed (and its folder removed) before the second is made, after, or never
    "before": [("instantiate", "one", "A"), ("free", "one"), ("instantiate", "two", "B"), ("run", "two")],
    "after": [("instantiate", "one", "A"), ("instantiate", "two", "B"), ("free", "one"), ("run", "two")],
    "never": [("instantiate", "one", "A"), ("instantiate", "two", "B"), ("run", "two,one")],
}


def extract(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def child(fmu: Path, plan: list, folders: dict[str, Path], **env: str) -> dict:
    """Run ``plan`` (folder letters replaced by the folders, start values by the model's) in a new process."""
    steps = [[*(str(folders[x]) if x in folders else x for x in step)] for step in plan]
    steps = [[*s, STARTS[fmu.stem]] if s[0] == "run" else s for s in steps]
    done = subprocess.run([sys.executable, "-c", CHILD, str(fmu), json.dumps(steps)], capture_output=True,
                          text=True, timeout=300, check=False, env={**os.environ, **env})
    assert done.returncode == 0, done.stderr[-3000:]
    *logged, last = done.stdout.splitlines()
    return {**json.loads(last), "logged": logged}


@pytest.fixture(scope="module")
def alone(fmus, tmp_path_factory) -> dict[str, list]:
    """Each FMU's rows, one copy alone in a fresh process."""
    rows = {}
    for name, fmu in fmus.items():
        folder = extract(fmu, tmp_path_factory.mktemp(f"alone-{name}"))
        rows[name] = child(fmu, [("instantiate", "one", "A"), ("run", "one")], {"A": folder})["rows"]["one"]
    return rows


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("model", ["Bicycle", "Rider"])
def test_two_copies_each_run_as_if_alone(fmus, alone, tmp_path, model, order):
    fmu = fmus[model]
    folders = {x: extract(fmu, tmp_path / x) for x in "AB"}
    seen = child(fmu, ORDERS[order], folders)
    for name, rows in seen["rows"].items():
        assert rows == alone[model], f"copy {name!r}, first freed {order}"
    # the FMU's packages and its pythonfmu are its own, under private names; its folders are not on sys.path
    assert not {"pythonfmu", "bicycle", "rider", "bicycle_fmu", "rider_fmu"} & set(seen["modules"])
    assert not [p for p in seen["path"] if p.startswith(str(tmp_path))]


def test_without_the_per_user_cache_each_copy_runs_on_its_own_folder_and_is_forgotten_with_it(fmus, alone,
                                                                                             tmp_path):
    """Where the code cannot be placed (XDG_CACHE_HOME under a file), each copy imports its own, one warning."""
    fmu = fmus["Rider"]
    folders = {x: extract(fmu, tmp_path / x) for x in "AB"}
    seen = child(fmu, ORDERS["after"], folders, XDG_CACHE_HOME="/dev/null/cache")
    assert seen["rows"]["two"] == alone["Rider"]
    codes = [m for m in seen["modules"] if m.startswith("rider_fmu__")]
    assert len(codes) == 1 and len(codes[0].rsplit("_", 1)[1]) == 8, "the first copy's code, forgotten"
    warned = [line for line in seen["logged"] if "not from the per-user cache" in line]
    assert len(warned) == 2, seen["logged"]  # one line for each copy


def test_two_builds_of_the_bicycle_each_run_their_own(fmus, tmp_path):
    """A second build whose physics differs (g = 9.0 instead of 9.81), run alternately with the first."""
    fmu = fmus["Bicycle"]
    first, second = extract(fmu, tmp_path / "first"), extract(fmu, tmp_path / "second")
    parameters = second / "resources" / "bicycle" / "parameters.py"
    text = parameters.read_text()
    assert text.count('"g": 9.81') == 1
    parameters.write_text(text.replace('"g": 9.81', '"g": 9.0'))
    together = child(fmu, [("instantiate", "one", "A"), ("instantiate", "two", "B"), ("run", "one,two")],
                     {"A": first, "B": second})["rows"]
    apart = {name: child(fmu, [("instantiate", name, "A"), ("run", name)], {"A": folder})["rows"][name]
             for name, folder in (("one", first), ("two", second))}
    assert together["one"] == apart["one"]
    assert together["two"] == apart["two"]
    assert together["one"] != together["two"], "the builds differ in g: so must their rolls"


def test_a_build_in_process_leaves_no_modules_of_its_folders(tmp_path):
    """After bicycle_fmi.builder builds an FMU, nothing it imported points at its removed folders."""
    code = ("import sys\nfrom pathlib import Path\nfrom bicycle_fmi import builder\npath = list(sys.path)\n"
            f"builder.build(builder.FMUS['Rider'], Path({str(tmp_path)!r}))\n"
            "gone = [n for n, m in sys.modules.items() if getattr(m, '__file__', None) "
            "and not Path(m.__file__).exists()]\n"
            "print(gone, sys.path == path)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.splitlines()[-1] == "[] True"


UNLOADED = r"""
import json, shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

fmu = sys.argv[1]
md = read_model_description(fmu)
mapped = []
for k in range(12):  # as fmpy.simulate_fmu does: a new folder each time, the library unloaded at the end
    folder = extract(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="again")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    s.terminate()
    s.freeInstance()
    shutil.rmtree(folder)
    with open("/proc/self/maps") as maps:
        mapped.append(sum("/binaries/linux64/" in line for line in maps))
codes = sorted({m.split(".")[0] for m in sys.modules if m.split(".")[0].startswith(("bicycle_fmu", "rider_fmu"))})
print(json.dumps({"mapped": mapped, "bridges": len(sys._bicycle_fmu_bridges), "codes": codes}))
"""


@pytest.mark.parametrize("model", ["Bicycle", "Rider"])
def test_a_copy_freed_is_unloaded_and_the_next_compiles_nothing_again(fmus, model):
    """fmpy unloads the library at fmi2FreeInstance: nothing of it stays mapped, one bridge and one code kept."""
    if not Path("/proc/self/maps").is_file():
        pytest.skip("no /proc/self/maps to read the mapped libraries from")
    done = subprocess.run([sys.executable, "-c", UNLOADED, str(fmus[model])], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    seen = json.loads(done.stdout.splitlines()[-1])
    assert seen["mapped"] == [0] * 12
    assert seen["bridges"] == 1
    assert len(seen["codes"]) == 1, seen["codes"]
