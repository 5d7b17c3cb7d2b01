"""The FMUs as an FMI cross-check submission (modelica/fmi-cross-check, rules 4.1, section 9.1).

:func:`write_cross_check` writes, under a root folder,
``fmus/2.0/cs/linux64/bicycle-fmu/<version>/<Model>/`` for each FMU with

* ``<Model>.fmu``;
* ``<Model>_in.csv``: the input signals that drive the run (every input of
  the FMU; linear interpolation between rows, a repeated time is a step);
* ``<Model>_ref.opt``: StartTime, StopTime, StepSize, RelTol;
* ``<Model>_ref.csv``: the reference solution, at most 10 variables: **the
  FMU's own run through fmpy** (``fmpy.simulate_fmu`` with the inputs above),
  not an independent solution;
* ``<Model>_cc.sh``: the FMU Compliance Checker's command for this
  experiment, and, when the checker is available (``fmucheck``),
  ``<Model>_cc.log`` and ``<Model>_cc.csv`` from running it;
* ``ReadMe.md``: what the model and the experiment are, how each file was made.

CSV as the rules' appendix B: comma separated, the header quoted, C
floating-point literals, time first and increasing, names as in the model
description.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["EXPERIMENTS", "Experiment", "model_folder", "write_cross_check"]


@dataclass(frozen=True)
class Experiment:
    """One FMU's cross-check run: times, the tolerance compared with, the inputs, the recorded outputs."""

    start: float
    stop: float
    step: float
    rel_tol: float
    inputs: tuple[str, ...]
    rows: tuple[tuple[float, ...], ...]  # (time, *inputs)
    outputs: tuple[str, ...]
    description: str


def _bicycle_inputs() -> tuple[tuple[float, ...], ...]:
    # a 1 N m steer-torque pulse from 0.5 to 0.7 s; the other inputs zero
    return tuple((t, tau, 0.0, 0.0, 0.0) for t, tau in
                 ((0.0, 0.0), (0.5, 0.0), (0.5, 1.0), (0.7, 1.0), (0.7, 0.0), (5.0, 0.0)))


def _rider_inputs() -> tuple[tuple[float, ...], ...]:
    # riding straight along X at 4.5 m/s (under the 5 m/s target) with a roll oscillation of 0.02 rad
    rows = []
    for k in range(101):
        t = 0.05 * k
        w = 2 * math.pi / 2.5
        rows.append((t, 4.5 * t, 0.0, 0.0, 0.02 * math.sin(w * t), 0.02 * w * math.cos(w * t), 0.0, 0.0, 4.5))
    return tuple(rows)


EXPERIMENTS = {
    "Bicycle": Experiment(
        0.0, 5.0, 0.01, 1e-4, ("steerTorque", "rollTorque", "driveTorque", "lateralForce"), _bicycle_inputs(),
        ("x", "y", "yaw", "roll", "steer", "rollRate", "steerRate", "speed"),
        "the benchmark bicycle at 5 m/s (self-stable) given a 1 N m steer-torque pulse from 0.5 to 0.7 s"),
    "Rider": Experiment(
        0.0, 5.0, 0.01, 1e-4, ("x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed"),
        _rider_inputs(),
        ("steerTorque", "driveTorque", "rollReference", "headingReference", "lateralError"),
        "the rider (LQR, riding straight) fed a bicycle going along X at 4.5 m/s with a 0.02 rad roll "
        "oscillation of period 2.5 s (linear between samples every 0.05 s)"),
}


def model_folder(root: Path, name: str, version: str) -> Path:
    """``root/fmus/2.0/cs/linux64/bicycle-fmu/<version>/<name>``."""
    return root / "fmus" / "2.0" / "cs" / "linux64" / "bicycle-fmu" / version / name


def _write_csv(path: Path, names: list[str], rows: list[list[float]]) -> Path:
    lines = [",".join(f'"{n}"' for n in names)]
    lines += [",".join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path


def input_array(experiment: Experiment) -> np.ndarray:
    """The inputs as fmpy's structured input array."""
    dtype = [("time", np.float64)] + [(n, np.float64) for n in experiment.inputs]
    return np.array(list(experiment.rows), dtype=dtype)


def reference_run(fmu: Path, experiment: Experiment) -> np.ndarray:
    """The FMU's own run through fmpy: the reference solution."""
    from fmpy import simulate_fmu

    return simulate_fmu(str(fmu), start_time=experiment.start, stop_time=experiment.stop,
                        step_size=experiment.step, output_interval=experiment.step,
                        input=input_array(experiment), output=list(experiment.outputs),
                        fmi_type="CoSimulation")


def checker_command(name: str, experiment: Experiment, checker: str = "./fmuCheck.linux64") -> list[str]:
    """The Compliance Checker's command for this experiment, run in the model's folder."""
    return [checker, "-k", "cs", "-l", "3", "-h", repr(experiment.step), "-s", repr(experiment.stop),
            "-i", f"{name}_in.csv", "-e", f"{name}_cc.log", "-o", f"{name}_cc.csv", f"{name}.fmu"]


def _readme(name: str, experiment: Experiment, version: str, fmpy_version: str, checked: str) -> str:
    return f"""# {name}.fmu (bicycle-fmu {version}), FMI 2.0 co-simulation, linux64

The FMU was built by the project bicycle-fmu (`python build_fmu.py`, pythonfmu 0.7.0 with the project's
FMI front in C); its own documentation is `documentation/index.html` inside the FMU.  It starts a Python
of its own: a CPython 3.9-3.13 with its shared libpython and numpy must be installed (see the
documentation, "Run-time needs").

## Experiment

{experiment.description}: from {experiment.start} s to {experiment.stop} s, communication step
{experiment.step} s (`{name}_ref.opt`); inputs `{name}_in.csv` (every input of the FMU; linear
interpolation between rows, a repeated time is a step).

## How the files were made

- `{name}_ref.csv`: **the FMU's own run through fmpy {fmpy_version}** (`fmpy.simulate_fmu` with
  `{name}_in.csv`, output interval = step size), not an independent solution.  Variables:
  {", ".join(experiment.outputs)}.  Compare with the tolerance band of the cross-check
  (`fmpy.util.validate_result`); RelTol {experiment.rel_tol}.
- `{name}_cc.sh`: the FMU Compliance Checker's command for this experiment (run in this folder, with
  the checker as `./fmuCheck.linux64`).
- {checked}

Written by `python build_fmu.py --cross-check DIR` (or `make cross-check`) of the bicycle-fmu project.
"""


def write_cross_check(root: Path, fmus: dict[str, Path], version: str, fmucheck: str | None = None
                      ) -> dict[str, Path]:
    """Write the cross-check folders of ``fmus`` (name -> FMU) under ``root``; returns name -> folder.

    ``fmucheck``: the FMU Compliance Checker's executable; when given, it is
    run on each FMU and its ``_cc.log`` and ``_cc.csv`` are kept.
    """
    import fmpy

    folders = {}
    for name, fmu in fmus.items():
        experiment = EXPERIMENTS[name]
        folder = model_folder(root, name, version)
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        shutil.copyfile(fmu, folder / f"{name}.fmu")
        _write_csv(folder / f"{name}_in.csv", ["time", *experiment.inputs],
                   [list(r) for r in experiment.rows])
        (folder / f"{name}_ref.opt").write_text(
            f"StartTime,{experiment.start!r}\nStopTime,{experiment.stop!r}\n"
            f"StepSize,{experiment.step!r}\nRelTol,{experiment.rel_tol!r}\n", encoding="ascii")
        result = reference_run(folder / f"{name}.fmu", experiment)
        names = list(result.dtype.names)
        _write_csv(folder / f"{name}_ref.csv", names, [[row[n] for n in names] for row in result])
        script = folder / f"{name}_cc.sh"
        script.write_text("#!/bin/sh\n# the FMU Compliance Checker on this experiment (run in this folder)\n"
                          + " ".join(checker_command(name, experiment)) + "\n", encoding="ascii")
        script.chmod(0o755)
        if fmucheck:
            about = subprocess.run([fmucheck, "-v"], capture_output=True, text=True,  # noqa: S603
                                   check=False, timeout=60).stdout.strip().splitlines()
            done = subprocess.run(checker_command(name, experiment, fmucheck), cwd=folder,  # noqa: S603
                                  capture_output=True, text=True, check=False, timeout=600)
            checked = (f"`{name}_cc.log`, `{name}_cc.csv`: written by running `{name}_cc.sh`'s command "
                       f"with the FMU Compliance Checker ({' '.join(about[:1])}), exit status "
                       f"{done.returncode}.")
        else:
            checked = (f"`{name}_cc.log` and `{name}_cc.csv` are absent: no FMU Compliance Checker was "
                       f"found when this folder was written; run `{name}_cc.sh` with the checker to make "
                       "them.")
        (folder / "ReadMe.md").write_text(_readme(name, experiment, version, fmpy.__version__, checked),
                                          encoding="utf-8")
        folders[name] = folder
    return folders
