"""The run's page in a real browser: headless Chromium (Debian's), driven by playwright, offline.

What is checked (skipped, saying why, where Chromium or playwright is missing):

* the lane change's page opens from the file system with the network off: no request leaves the page,
  no console error, no page error;
* the slider, clicked as a user clicks it, moves the bicycle: at t = 2 s the roll the browser draws
  (computed from the drawn rear wheel and contacts) equals the CSV's to 1e-9 rad, and the title shows
  t = 2.000 s; screenshots at t = 0, 2 and 4 s are pictures of the page and differ;
* play runs the frames on, pause stops them;
* a fall's page (slow-balance without the rider) ends at the fall: the last frame says so and draws
  the fall's roll.
"""

from __future__ import annotations

import csv
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli as cli
from support.ride_page_data import drawn_roll

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "scripts"))
import ride_page_screenshots as browser  # noqa: E402

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(browser.missing() is not None, reason=str(browser.missing()))]


def _csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[j]) for r in rows[1:]]) for j, name in enumerate(rows[0])}


def _traces(page) -> dict:
    return {name: {axis: np.array(values, dtype=float) for axis, values in trace.items()}
            for name, trace in browser.drawn_traces(page).items()}


@pytest.fixture(scope="module")
def pages(workdir):
    for args, out in ((("lane-change",), "lane"), (("slow-balance", "--without", "rider"), "fall")):
        done = cli("run", *args, "--html", "--out", out, cwd=workdir)
        assert done.returncode == 0, done.stderr
    return {"lane": workdir / "lane" / "lane-change.html", "fall": workdir / "fall" / "slow-balance.html"}


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_the_slider_moves_the_bicycle_offline(pages, tmp_path):
    table = _csv(pages["lane"].with_suffix(".csv"))
    shots = []
    with browser.open_page(pages["lane"]) as visit:
        page = visit.page
        assert browser.active_frame(page) == 0
        at_start = drawn_roll(_traces(page))
        assert abs(at_start - table["bicycle.roll"][0]) < 1e-9
        for t in (0.0, 2.0, 4.0):
            frame, shown = browser.show_time(page, t)
            assert shown == t and browser.active_frame(page) == frame
            title = page.evaluate("() => document.getElementById('ride').layout.title.text")
            assert title.startswith(f"t = {t:.3f} s")
            row = int(np.flatnonzero(table["time"] == t)[0])
            assert abs(drawn_roll(_traces(page)) - table["bicycle.roll"][row]) < 1e-9, f"t = {t}"
            shot = tmp_path / f"t{t:g}.png"
            page.screenshot(path=str(shot), full_page=True)
            shots.append(shot)
        assert abs(table["bicycle.roll"][200]) > 0.05, "at t = 2 s the bicycle leans: the test can tell"
        assert visit.errors == [], visit.errors
        assert visit.outside() == [], "no request leaves the page"
        assert any(url.startswith("file:") for url in visit.requests), "the recorder saw the page itself"
    for shot in shots:
        width, height = _png_size(shot)
        assert width >= 1200 and height >= 1000
    assert len({shot.read_bytes() for shot in shots}) == 3, "three different pictures"


def test_play_runs_on_and_pause_stops(pages):
    with browser.open_page(pages["lane"]) as visit:
        page = visit.page
        page.locator(".updatemenu-item-text", has_text="play").click()
        page.wait_for_function("() => document.getElementById('ride')._fullLayout.sliders[0].active >= 5",
                               timeout=60_000)
        page.locator(".updatemenu-item-text", has_text="pause").click()
        page.wait_for_timeout(500)
        paused = browser.active_frame(page)
        page.wait_for_timeout(1000)
        assert browser.active_frame(page) == paused < 250
        assert visit.errors == [] and visit.outside() == []


def test_a_fall_ends_at_the_fall(pages):
    table = _csv(pages["fall"].with_suffix(".csv"))
    with browser.open_page(pages["fall"]) as visit:
        page = visit.page
        _, shown = browser.show_time(page, table["time"][-1])
        assert abs(shown - table["time"][-1]) < 5e-4
        title = page.evaluate("() => document.getElementById('ride').layout.title.text")
        assert "the bicycle fell here" in title
        assert abs(drawn_roll(_traces(page)) - table["bicycle.roll"][-1]) < 1e-9
        assert visit.errors == [] and visit.outside() == []
