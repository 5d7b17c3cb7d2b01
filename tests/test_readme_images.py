"""The README's pictures (docs/images/) are those the scripts draw: same size and axes (not pixels).

``docs/scripts/readme_images.py`` drew them with ``readme_images.json``, their
description.  Here the lane change and the stability plot are drawn again on
the fresh FMUs and described the same way; the animation is drawn by the run
with three frames only (its figure is the same whatever the number of frames) and its
committed frame count is the run's 10 s at 15 frames per second.
"""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import pytest
from PIL import Image

from cosim.pictures import plots
from cosim.run import run_scenario

ROOT = Path(__file__).resolve().parents[1]
IMAGES = ROOT / "docs" / "images"

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def committed() -> dict:
    return json.loads((IMAGES / "readme_images.json").read_text())


@pytest.fixture(scope="module")
def drawn(system, tmp_path_factory) -> dict:
    sys.path.insert(0, str(ROOT / "docs" / "scripts"))
    try:
        import stability_plot
    finally:
        sys.path.remove(str(ROOT / "docs" / "scripts"))
    out = tmp_path_factory.mktemp("images")
    plots.DRAWN.clear()
    with pytest.MonkeyPatch.context() as patch:  # the run's own animation (its title), of three frames
        patch.setattr(plots, "animate", functools.partial(plots.animate, max_frames=3))
        run_scenario("lane-change", out=out, ssp=system, animate=True)
    fig, _, _ = stability_plot.draw(stability_plot.BenchmarkParameters.benchmark())
    plots.save(fig, out / "stability.png", dpi=stability_plot.DPI)
    return dict(plots.DRAWN)


@pytest.mark.parametrize("name", ["lane-change_time.png", "lane-change_path.png", "stability.png"])
def test_each_picture_has_the_size_and_axes_the_script_draws(name, committed, drawn):
    assert drawn[name] == committed[name]
    with Image.open(IMAGES / name) as image:
        assert list(image.size) == committed[name]["size"]


def test_the_animation_has_the_figure_and_frames_the_script_draws(committed, drawn):
    gif = committed["lane-change.gif"]
    assert drawn["lane-change.gif"]["size"] == gif["size"]
    assert drawn["lane-change.gif"]["axes"] == gif["axes"]
    assert drawn["lane-change.gif"]["title"] == gif["title"]
    with Image.open(IMAGES / "lane-change.gif") as image:
        assert list(image.size) == gif["size"]
        assert image.n_frames == gif["frames"] == 150  # 10 s at 15 frames per second


def test_the_readme_shows_them():
    text = (ROOT / "README.md").read_text()
    for name in ("lane-change_time.png", "lane-change_path.png", "lane-change.gif", "stability.png",
                 "self-stability.png"):
        assert f"(docs/images/{name})" in text, name
