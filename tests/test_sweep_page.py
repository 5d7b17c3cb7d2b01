"""The sweep's page (``cosim sweep ... --html``, cosim.sweep.page): the map, each case's command and metrics.

What is checked: the page holds the map (a heat map of the sweep's metric over its two grid axes, each
cell knowing its case) and one row per case with its values, status, metrics and the command that runs it
alone; with --keep-series each row links its series and its own page, and that page draws the case's
CSV (the drawn roll at each frame); it loads nothing from the network.  In headless Chromium (skipped,
saying why, without it): offline, no console error, and a click on a cell of the map goes to that case's
row.
"""

from __future__ import annotations

import csv
import json
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import run_cli as cli
from support.ride_page_data import drawn_roll, figure, frame_traces

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "scripts"))
import ride_page_screenshots as browser  # noqa: E402

pytestmark = pytest.mark.integration

SWEEP = """description = "Four releases of the bicycle alone"
scenario = "slow-balance"
without = ["rider"]
stop_time = 3.0
metric = "fell"

[axes]
"bicycle.speed_start" = [2.0, 5.0]
"bicycle.rollRate_start" = [0.0, 1.0]
"""


class _Rows(HTMLParser):
    def __init__(self):
        super().__init__()
        self.rows, self.links, self._row = {}, [], None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tr" and (attrs.get("id") or "").startswith("case-"):
            self._row = int(attrs["id"][5:])
            self.rows[self._row] = {"text": "", "links": []}
        if tag in ("a", "script", "link", "img") and ("href" in attrs or "src" in attrs):
            link = attrs.get("href") or attrs.get("src")
            self.links.append(link)
            if self._row is not None:
                self.rows[self._row]["links"].append(link)

    def handle_endtag(self, tag):
        if tag == "tr":
            self._row = None

    def handle_data(self, data):
        if self._row is not None:
            self.rows[self._row]["text"] += data + " "


@pytest.fixture(scope="module")
def swept(workdir):
    (workdir / "four.toml").write_text(SWEEP)
    done = cli("sweep", "four.toml", "--workers", "2", "--keep-series", "--html", "--out", "swept", cwd=workdir)
    assert done.returncode == 0, done.stderr
    assert "page: swept/four.html" in done.stdout
    with (workdir / "swept" / "four.csv").open() as f:
        table = list(csv.DictReader(f))
    return workdir / "swept", table


def test_the_map_and_every_case(swept):
    folder, table = swept
    page = (folder / "four.html").read_text(encoding="utf-8")
    parsed = _Rows()
    parsed.feed(page)
    assert sorted(parsed.rows) == [0, 1, 2, 3]
    assert all(not link.startswith(("http:", "https:", "//")) for link in parsed.links), parsed.links
    for row in table:
        case = int(row["case"])
        listed = parsed.rows[case]
        assert row["command"] in listed["text"]
        assert row["status"] in listed["text"]
        page_link, series_link = listed["links"]
        assert page_link == f"./four/case-{case}.html" and (folder / page_link).is_file()
        assert case in set(pq.read_table(folder / series_link, columns=["case"]).column("case").to_pylist())
    start = page.index("Plotly.newPlot(")
    decoder = json.JSONDecoder()
    data, _ = decoder.raw_decode(page, page.index("[", start))
    heat = data[0]
    assert heat["type"] == "heatmap" and heat["x"] == [2.0, 5.0] and heat["y"] == [0.0, 1.0]
    by_case = {int(r["case"]): r for r in table}
    for i, line in enumerate(heat["customdata"]):
        for j, (case, x, y) in enumerate(line):
            row = by_case[case]
            assert (float(row["bicycle.speed_start"]), float(row["bicycle.rollRate_start"])) == (x, y)
            assert heat["z"][i][j] == (1.0 if row["fell"] == "true" else 0.0)


def test_a_cases_page_draws_its_series(swept):
    folder, table = swept
    fallen = next(r for r in table if r["fell"] == "true")
    case = int(fallen["case"])
    page = (folder / "four" / f"case-{case}.html").read_text(encoding="utf-8")
    assert 'src="plotly.min.js"' in page and (folder / "four" / "plotly.min.js").is_file()
    assert f"four, case {case}" in page and "fell at t = " in page
    fig = figure(page)
    parts = [pq.read_table(part).to_pydict() for part in sorted((folder / "four").glob("series-*.parquet"))]
    mine = [(t, r) for part in parts for c, t, r in zip(part["case"], part["time"], part["bicycle.roll"])
            if c == case]
    times, roll = np.array([t for t, _ in mine]), np.array([r for _, r in mine])
    assert len(times) > 10
    for k, step in enumerate(fig["layout"]["sliders"][0]["steps"]):
        row = int(np.argmin(np.abs(times - float(step["label"]))))
        assert abs(drawn_roll(frame_traces(fig, k)) - roll[row]) < 1e-9
    assert "the bicycle fell here" in fig["frames"][-1]["layout"]["title"]["text"]


@pytest.mark.skipif(browser.missing() is not None, reason=str(browser.missing()))
def test_a_click_on_the_map_goes_to_the_case(swept):
    folder, table = swept
    with browser.open_page(folder / "four.html", div="sweep", height=900) as visit:
        page = visit.page
        box = page.locator("#sweep .nsewdrag").first.bounding_box()
        page.mouse.click(box["x"] + 0.75 * box["width"], box["y"] + 0.25 * box["height"])  # speed 5, rate 1
        page.wait_for_function("() => window.location.hash.startsWith('#case-')")
        case = int(page.evaluate("() => window.location.hash").removeprefix("#case-"))
        row = next(r for r in table if int(r["case"]) == case)
        assert (float(row["bicycle.speed_start"]), float(row["bicycle.rollRate_start"])) == (5.0, 1.0)
        assert visit.errors == [] and visit.outside() == []
    with browser.open_page(folder / "four" / f"case-{case}.html") as visit:
        assert visit.errors == [] and visit.outside() == []
        assert any(url.endswith("/plotly.min.js") for url in visit.requests)
