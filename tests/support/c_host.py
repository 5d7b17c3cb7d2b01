"""The project's own C host (tests/host/fmi_host.c): building it and running an FMU in it.

The host loads the FMU's binary from the extracted archive with nothing set up
for Python (no LD_PRELOAD, no PYTHONPATH, no virtual environment unless a
test activates one): the FMU's front must find and start its Python itself.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from fmpy import read_model_description

TESTS = Path(__file__).resolve().parents[1]  # its host/ holds the C hosts
CASES = {  # FMU: (outputs, start values)
    "Bicycle": (["roll", "steer", "x", "y", "yaw", "speed", "kineticEnergy"],
                {"roll_start": 0.05, "speed_start": 4.0}),
    "Rider": (["steerTorque", "driveTorque", "rollReference", "headingReference", "lateralError"],
              {"speed": 4.0, "roll": 0.02, "rollRate": -0.1, "steer": 0.01}),
}
STOP, STEP = 10.0, 0.01


def build_host(folder: Path) -> Path | None:
    """fmi_host compiled into ``folder`` (None: no C compiler)."""
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        return None
    import fmpy
    out = folder / "fmi_host"
    subprocess.run([cc, "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-Wall", "-Wextra", "-Werror",
                    f"-I{Path(fmpy.__file__).parent / 'c-code'}", str(TESTS / "host" / "fmi_host.c"),
                    "-o", str(out), "-ldl"], check=True)
    return out


def fmpy_rows(fmu: Path, name: str):  # noqa: ANN201 - numpy array
    """``name``'s case (its outputs at every step, t = 0 included) through fmpy on the Python running the tests."""
    import numpy as np

    from cosim.fmi.fmu import Slave

    outputs, starts = CASES[name]
    with Slave.from_fmu(fmu, name.lower()) as s:
        s.setup(0.0)
        s.set(starts)
        s.exit_initialization()
        rows = [s.get(outputs)]
        for k in range(round(STOP / STEP)):
            if s.do_step(k * STEP, STEP).status != "ok":
                msg = f"{name}: the step from t = {k * STEP} s did not complete"
                raise AssertionError(msg)
            rows.append(s.get(outputs))
    return np.array(rows)


def clean_env(**extra: str) -> dict[str, str]:
    """The environment of a non-Python host: nothing that points at a Python."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "BICYCLE_FMU_PYTHON")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if not Path(p, "activate").exists())  # no venv's bin first
    env.update(extra)
    return env


def run_host(host: Path, name: str, fmu: Path, folder: Path, env: dict[str, str], stop: float = STOP,
             wrapper: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs, starts = CASES[name]
    return subprocess.run(
        [*wrapper, str(host), str(folder), name, md.guid, repr(stop), repr(STEP),
         ",".join(str(vr[n]) for n in outputs), ",".join(f"{vr[k]}={v!r}" for k, v in starts.items())],
        capture_output=True, text=True, env=env, timeout=1200, check=False)


