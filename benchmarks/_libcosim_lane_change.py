"""The lane change end to end in OSP libcosim (benchmarks/speed.py times this process against cosim run).

Usage: ``python benchmarks/_libcosim_lane_change.py SSP OUT.csv``.  What ``cosim run lane-change --no-plots``
does, in libcosim: read and validate the package, set the scenario's values, run 10 s at 10 ms recording
every output of both FMUs, write them as CSV.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from cosim.engine.libcosim import run_with_libcosim
from cosim.engine.scenario import load_scenario
from cosim.system.ssp import read_ssp


def main() -> None:
    """Run, write the CSV."""
    ssp, out = Path(sys.argv[1]), Path(sys.argv[2])
    scenario = load_scenario("lane-change")
    scratch = out.parent / "libcosim-system"
    system = read_ssp(ssp, scratch)
    variables = {}
    for name, path in system.fmus.items():
        variables[name] = [v.name for v in read_model_description(str(path)).modelVariables
                           if v.causality == "output" and v.type == "Real"]
    times, values = run_with_libcosim(ssp, scenario.stop_time, scenario.step, variables,
                                      initial_values=scenario.parameters)
    columns = list(values)
    np.savetxt(out, np.column_stack([times, *(values[c] for c in columns)]), delimiter=",",
               header=",".join(["time", *columns]), comments="", fmt="%.17g")


if __name__ == "__main__":
    main()
