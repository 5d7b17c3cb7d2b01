"""Draw the README's pictures into docs/images/ (the lane change, the stability plot, the animation).

Usage: ``python docs/scripts/readme_images.py [--out docs/images] [--ssp dist/BicycleRider.ssp]``
(``make images``).  Runs the bundled lane change with the project's master and
the stability plot of the benchmark bicycle, as ``make demo`` does, and writes
``lane-change_time.png``, ``lane-change_path.png``, ``lane-change.gif`` and
``stability.png``, and ``readme_images.json``: each picture's size in pixels
and its axes (titles, labels, limits).  ``tests/test_readme_images.py`` draws
them again and compares that description with the committed one (not the
pixels), so that the README's pictures stay those the scripts draw.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from bicycle import BenchmarkParameters

from cosim.pictures import plots
from cosim.run import run_scenario

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PICTURES = ("lane-change_time.png", "lane-change_path.png", "lane-change.gif", "stability.png")


def draw(out: Path, ssp: Path | None = None) -> dict[str, dict]:
    """Write the pictures and their description into ``out``; the description."""
    sys.path.insert(0, str(HERE))
    try:
        import stability_plot
    finally:
        sys.path.remove(str(HERE))
    out.mkdir(parents=True, exist_ok=True)
    plots.DRAWN.clear()
    with tempfile.TemporaryDirectory() as tmp:
        _, files = run_scenario("lane-change", out=tmp, animate=True, ssp=ssp)
        for path in (files.time_histories, files.top_view, files.animation):
            shutil.copyfile(path, out / Path(path).name)
    fig, _, _ = stability_plot.draw(BenchmarkParameters.benchmark())
    plots.save(fig, out / "stability.png", dpi=stability_plot.DPI)
    description = {name: plots.DRAWN[name] for name in PICTURES}
    (out / "readme_images.json").write_text(json.dumps(description, indent=1) + "\n", encoding="utf-8")
    return description


def main() -> None:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    parser.add_argument("--ssp", type=Path, help="system package (default: found as for cosim run)")
    args = parser.parse_args()
    draw(args.out, args.ssp)
    for name in PICTURES:
        print(args.out / name)


if __name__ == "__main__":
    main()
