"""Wall time of 10 s of uncontrolled riding through fmpy, against a trivial pythonfmu FMU.

Usage: ``python benchmarks/fmu_step.py`` (builds the FMUs into a temporary
folder first).  Prints both wall times and their ratio: the cost of the
bicycle's physics on top of pythonfmu's per-step overhead.  For the record;
no test asserts timings.
"""

from __future__ import annotations

import sys
import tempfile
import textwrap
import time
from pathlib import Path

from bicycle_fmi import builder
from fmpy import extract, read_model_description
from pythonfmu import FmuBuilder

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from _slave import initialized  # noqa: E402

TRIVIAL = textwrap.dedent("""
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class Trivial(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.y = 0.0
            self.register_variable(Real("y", causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous))

        def do_step(self, current_time, step_size):
            self.y += step_size
            return True
""")


def ride(fmu_path: Path, steps: int, h: float, starts: dict[str, float]) -> float:
    """Seconds to instantiate, initialize and take ``steps`` steps of ``h``, reading one output."""
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = extract(str(fmu_path))
    out = vr["roll"] if "roll" in vr else vr["y"]
    t0 = time.perf_counter()
    fmu = initialized(md, folder, starts)
    for k in range(steps):
        fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        fmu.getReal([out])
    elapsed = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return elapsed


def main() -> None:
    """Build, time, print."""
    steps, h = 1000, 0.01
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        bicycle = builder.build(builder.FMUS["Bicycle"], out)
        script = out / "trivial_fmu_bench.py"
        script.write_text(TRIVIAL)
        trivial = Path(FmuBuilder.build_FMU(script, dest=out, needsExecutionTool=False))
        t_bike = ride(bicycle, steps, h, {"speed_start": 5.0, "roll_start": 0.2})
        t_trivial = ride(trivial, steps, h, {})
    print(f"10 s of uncontrolled riding, {steps} steps of {h * 1e3:g} ms through fmpy:")
    print(f"  Bicycle.fmu         {t_bike:8.3f} s  ({t_bike / steps * 1e3:.3f} ms per step)")
    print(f"  trivial pythonfmu   {t_trivial:8.3f} s  ({t_trivial / steps * 1e3:.3f} ms per step)")
    print(f"  ratio               {t_bike / t_trivial:8.1f}")


if __name__ == "__main__":
    main()
