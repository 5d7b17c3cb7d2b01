"""Goals 1 and 2 of issue #20: a sweep case against its steps, and a sweep's throughput, in one run.

Usage: ``python benchmarks/sweep.py [--speeds 50] [--gains 40] [--ssp dist/BicycleRider.ssp]``.

Runs ``python -m cosim sweep`` of the bundled lane change (10 s at 10 ms) over ``speeds`` speeds from 3
to 7 m/s (the rider's target speed tied to it) times ``gains`` LQR roll weights (``rider.lqrRollScale``
from 0.05 to 0.2 rad: a gain schedule each), 2000 cases by default, on the local default cluster (one
worker per core) and with ``--workers 1``, and prints from what the sweeps measured of themselves
(``<sweep>.json``, ``measured``):

1. per worker, its cases' wall time (chunks included, its first case excluded) over their steps' time,
   and the first case apart;
2. the sweep's throughput (its whole wall time, the cluster's start included) against what its cases'
   steps alone would allow on the same number of cores; 2 workers against 1; each worker's resident
   memory after its first and its last chunk; the projection for 10^4 cases.

``--parquet N`` (default 10^4) also writes a table of N rows and the series of N lane changes as the
sweep writes them (``cosim.sweep.report``: N copies of one case's 1001 rows, each with its case number)
and times ``pandas.read_parquet`` of both.

For the record; no test asserts timings.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the figures before (2 cores): a case 125 ms, of which its 1000 steps 19 ms; 3.7 cases/s with 1
# worker, no more with 2; 10^4 lane changes in about an hour
BEFORE = {"case_s": 0.125, "steps_s": 0.019, "cases_per_s": 3.7}


def sweep_file(folder: Path, speeds: int, gains: int) -> Path:
    """The sweep: lane changes over speed x the rider's roll weight."""
    path = folder / "bench.toml"
    path.write_text('scenario = "lane-change"\n[axes]\n'
                    f'"bicycle.speed_start" = {{from = 3.0, to = 7.0, num = {speeds}}}\n'
                    f'"rider.lqrRollScale" = {{from = 0.05, to = 0.2, num = {gains}}}\n'
                    '[ties]\n"rider.targetSpeed" = "bicycle.speed_start"\n', encoding="utf-8")
    return path


def run(path: Path, ssp: Path, out: Path, workers: int | None) -> tuple[float, dict]:
    """Wall time of ``python -m cosim sweep`` and its summary."""
    command = [sys.executable, "-m", "cosim", "sweep", str(path), "--ssp", str(ssp), "--out", str(out)]
    if workers is not None:
        command += ["--workers", str(workers)]
    t0 = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    return wall, json.loads((out / f"{path.stem}.json").read_text())


def report(label: str, wall: float, summary: dict, cores: int) -> float:
    """Print one sweep's figures; its cases per second."""
    measured = summary["measured"]
    workers = measured["workers"]
    cases = summary["finished"]
    steps = sum(w["steps"] + (w["first"][1] if w["first"] else 0.0) for w in workers.values())
    rate = cases / wall
    floor = cores / (steps / cases)  # cases per second if only the steps cost, on `cores` cores
    print(f"\n{label}: {cases} cases in {wall:.1f} s (the command, end to end), {rate:.1f} cases/s; "
          f"statuses {summary['statuses']}")
    print(f"   local cluster started in {measured['cluster_start_s']:.2f} s; {measured['chunks']} chunks")
    for pid, w in sorted(workers.items()):
        first = w["first"] or [float("nan"), float("nan")]
        ratio = w["wall"] / w["steps"] if w["steps"] else float("nan")
        n = w["cases"] - (w["first"] is not None)
        print(f"   worker {pid}: {w['cases']} cases; without its first: {w['wall'] / n * 1e3:.2f} ms a case, "
              f"its steps {w['steps'] / n * 1e3:.2f} ms: case / steps = {ratio:.2f} (goal 1: <= 1.3; before "
              f"{BEFORE['case_s'] / BEFORE['steps_s']:.1f}); first case {first[0]:.2f} s (steps "
              f"{first[1] * 1e3:.1f} ms); memory {w['rss_first_mib']:.1f} -> {w['rss_last_mib']:.1f} MiB "
              f"({w['rss_last_mib'] - w['rss_first_mib']:+.1f}, goal: <= 10 MB)")
    inner = cases / summary["wall_time"]
    print(f"   throughput / steps alone on {cores} core{'s' if cores > 1 else ''} = {rate / floor:.2f} "
          f"(goal 2: >= 0.75; steps alone {floor:.1f} cases/s); counting the sweep's own wall time "
          f"({summary['wall_time']:.1f} s: no interpreter start or imports) {inner / floor:.2f}")
    return rate


def parquet_figures(folder: Path, ssp: Path, n: int) -> None:
    """Write a table and the series of ``n`` cases as a sweep does, and time reading them with pandas."""
    import numpy as np

    from cosim.results.files import csv_text
    from cosim.sweep.cases import run_case, series_result
    from cosim.sweep.file import Case, parse_sweep
    from cosim.sweep.report import SeriesParts, write_table_parquet

    axis = {"from": 3.0, "to": 7.0, "num": n}
    sweep = parse_sweep({"scenario": "lane-change", "axes": {"bicycle.speed_start": axis}}, "big", "big")
    first = Case(0, {"bicycle.speed_start": 3.0})
    row = run_case(sweep, first, ssp.read_bytes(), "parquet", keep_series=True)
    series = row.pop("series")
    assert csv_text(series_result(series))  # the real case's series
    rows = [{**row, "case": i, "bicycle.speed_start": float(3.0 + 4.0 * i / max(1, n - 1))} for i in range(n)]
    t0 = time.perf_counter()
    write_table_parquet(sweep, rows, folder / "big.parquet", {"bicycle.speed_start": "m/s"})
    parts = SeriesParts(folder / "big", {})
    for r in rows:
        parts.add({**r, "series": {**series, "values": np.array(series["values"])}})
    parts.flush()
    written = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in (folder / "big").iterdir()) / 2**20
    try:
        import pandas as pd
    except ImportError:
        print("\nParquet: pandas is not installed (pip install pandas)")
        return
    t0 = time.perf_counter()
    table = pd.read_parquet(folder / "big.parquet")
    t1 = time.perf_counter()
    frame = pd.read_parquet(folder / "big")
    t2 = time.perf_counter()
    print(f"\nParquet, {n} cases: written in {written:.1f} s ({len(parts.files)} series parts, "
          f"{size:.0f} MiB); pandas reads the table ({len(table)} rows) in {t1 - t0:.2f} s and the series "
          f"({len(frame)} rows x {frame.shape[1]} columns) in {t2 - t1:.1f} s")


def main() -> None:
    """Run both sweeps, print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=50)
    parser.add_argument("--gains", type=int, default=40)
    parser.add_argument("--ssp", type=Path, default=ROOT / "dist" / "BicycleRider.ssp")
    parser.add_argument("--parquet", type=int, default=10_000, help="cases of the Parquet figures (0: none)")
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    print(f"{cores} cores; Python {sys.version.split()[0]}; {args.speeds * args.gains} lane changes of 10 s "
          "at 10 ms")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = sweep_file(folder, args.speeds, args.gains)
        wall, summary = run(path, args.ssp, folder / "default", None)
        rate = report(f"default local cluster ({cores} workers)", wall, summary, cores)
        wall1, summary1 = run(path, args.ssp, folder / "one", 1)
        rate1 = report("--workers 1", wall1, summary1, 1)
    print(f"\n{cores} workers / 1 worker = {rate / rate1:.2f} (goal 2: >= 1.7; before: no gain from a second "
          f"worker, {BEFORE['cases_per_s']} cases/s)")
    print(f"projection for 10^4 lane changes at {rate:.1f} cases/s: {1e4 / rate / 60:.1f} min on {cores} "
          f"cores (before: about {1e4 / BEFORE['cases_per_s'] / 3600:.1f} h)")
    if args.parquet:
        with tempfile.TemporaryDirectory() as tmp:
            parquet_figures(Path(tmp), args.ssp, args.parquet)


if __name__ == "__main__":
    main()
