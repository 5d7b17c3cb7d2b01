"""Meijaard-style stability plot of the linearized bicycle: eigenvalues against speed.

Usage::

    python docs/scripts/stability_plot.py [--out results/stability.png] [--params FILE.json]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from bicycle import BenchmarkParameters
from bicycle.linear import capsize_speed, eigenvalues, weave_speed


def draw(params: BenchmarkParameters) -> tuple[plt.Figure, float, float]:
    """The figure, the weave speed and the capsize speed."""
    speeds = np.linspace(0.0, 10.0, 501)
    ev = np.array([eigenvalues(params, v) for v in speeds])
    v_w, v_c = weave_speed(params), capsize_speed(params)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(speeds, ev.real, "k.", markersize=2)
    ax.plot(speeds, np.abs(ev.imag), ".", color="tab:blue", markersize=2)
    ax.plot([], [], "k.", label="real part")
    ax.plot([], [], ".", color="tab:blue", label="|imaginary part|")
    ax.axvspan(v_w, v_c, color="tab:green", alpha=0.15,
               label=f"self-stable {v_w:.3f}-{v_c:.3f} m/s")
    ax.axhline(0.0, color="grey", linewidth=0.8)
    ax.set_ylim(-10, 10)
    ax.set_xlabel("forward speed v [m/s]")
    ax.set_ylabel("eigenvalue [1/s]")
    ax.set_title("Linearized nonlinear model about upright straight running")
    ax.legend(loc="lower left")
    fig.tight_layout()
    return fig, v_w, v_c


DPI = 120


def main(argv: list[str] | None = None) -> int:
    """Write the plot and print where it is."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/stability.png"))
    parser.add_argument("--params", type=Path, help="parameter set (JSON); default the benchmark")
    args = parser.parse_args(argv)
    params = BenchmarkParameters.from_json(args.params) if args.params else BenchmarkParameters.benchmark()
    fig, v_w, v_c = draw(params)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=DPI)
    print(f"weave speed {v_w:.6f} m/s, capsize speed {v_c:.6f} m/s")
    print(f"stability plot written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
