"""The run's page (``cosim run ... --html``, cosim.pictures.ride_page): what its figure data draws.

What is checked, from the page's own figure data (tests/support/ride_page_data.py reads it back):

* the time histories' angles in degrees (the FMUs' display unit of rad), the CSV's values;
* the geometry drawn is the parameters' (the benchmark bicycle, Table 1 of Meijaard et al. 2007, and
  Moore's Browser from its .ssv file): wheel radii, wheelbase, trail, head angle to 1e-9, the wheels
  round at every frame;
* each frame is the CSV's: its time, the roll the drawing shows (from the drawn wheel and contact
  alone), the spoke turned by the recorded wheel angle, the title's values with units;
* the header says scenario, parameter set, every override, status and wall time; the lane change's
  page is at most 10 MB; nothing in it loads from the network; a long run's page is decimated, says
  so, and stays under 10 MB;
* a fall (slow-balance without the rider): the fall instant marked on every time history and on the
  path, the last frame at the fall showing the fall's roll;
* a run that recorded no pitch or wheel angle: pitch from the holonomic constraint (the same drawing),
  the spokes left out, the page saying both.
"""

from __future__ import annotations

import csv
import json
import html
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli as cli
from support.ride_page_data import decode, drawn_roll, figure, frame_traces, points, rear_wheel

from bicycle import BenchmarkParameters
from bicycle import kinematics as kin
from cosim.pictures import ride_page
from cosim.engine.result import RunResult
from cosim.system.ssp import read_ssv

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
MB = 1_000_000


def _csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[j]) for r in rows[1:]]) for j, name in enumerate(rows[0])}


def _result(path: Path, name: str, drop: tuple[str, ...] = ()) -> RunResult:
    """A RunResult from a CSV the run wrote (columns in ``drop`` left out)."""
    table = _csv(path)
    columns = [c for c in table if c != "time" and c not in drop]
    rows = np.stack([table[c] for c in columns], axis=1).tolist()
    return RunResult(name=name, algorithm="gauss-seidel", step=0.01, times=table["time"].tolist(), rows=rows,
                     columns=columns)


@pytest.fixture(scope="module")
def lane_change(workdir):
    """The bundled lane change, run with --html: its page's text, figure and CSV."""
    done = cli("run", "lane-change", "--html", "--out", "lane", cwd=workdir)
    assert done.returncode == 0, done.stderr
    assert f"page: lane{'/'}lane-change.html" in done.stdout
    page = (workdir / "lane" / "lane-change.html").read_text(encoding="utf-8")
    return {"page": page, "figure": figure(page), "csv": _csv(workdir / "lane" / "lane-change.csv"),
            "csv_path": workdir / "lane" / "lane-change.csv",
            "summary": json.loads((workdir / "lane" / "lane-change.json").read_text())}


def _steer_axis_line(traces):
    axis = points(traces["steer axis"])
    return axis[0], axis[-1]


@pytest.mark.parametrize("bicycle", ["benchmark", "browser"])
def test_the_drawn_geometry_is_the_parameters(workdir, bicycle):
    """Wheel radii, wheelbase, trail and head angle drawn at t = 0 (upright, straight) are the parameters."""
    if bicycle == "benchmark":  # the system binds Meijaard's Table 1
        p = BenchmarkParameters.benchmark().to_dict()
        extra = ()
    else:  # the values of the bundled file, read here from the file
        p = {("lam" if k == "lambda" else k): float(v)
             for k, v in read_ssv(ROOT / "cosim" / "parameters" / "browser.ssv").items()}
        extra = ("--parameters", "browser")
    out = f"geometry-{bicycle}"
    done = cli("run", "lane-change", "--stop-time", "0.5", "--html", *extra, "--out", out, cwd=workdir)
    assert done.returncode == 0, done.stderr
    fig = figure((workdir / out / "lane-change.html").read_text(encoding="utf-8"))
    traces = frame_traces(fig, 0)
    rim, hub = rear_wheel(traces)
    assert np.abs(np.linalg.norm(rim - hub, axis=1) - p["rR"]).max() < 1e-9
    assert abs(hub[2] - p["rR"]) < 1e-9, "upright: the rear hub rR above the ground"
    front = points(traces["front wheel"])
    front_rim = front[: np.flatnonzero(np.isnan(front[:, 0]))[0]]
    front_hub = front[np.flatnonzero(np.isnan(front[:, 0]))[0] + 1]
    assert np.abs(np.linalg.norm(front_rim - front_hub, axis=1) - p["rF"]).max() < 1e-9
    contacts = points(traces["contacts"])
    rear, front_contact = contacts
    assert abs(np.linalg.norm(front_contact - rear) - p["w"]) < 1e-9, "wheelbase"
    low, high = _steer_axis_line(traces)
    direction = (high - low) / np.linalg.norm(high - low)
    base = low - low[2] / direction[2] * direction  # where the axis meets the ground
    heading = (front_contact - rear) / np.linalg.norm(front_contact - rear)
    assert abs(np.dot(base - front_contact, heading) - p["c"]) < 1e-9, "trail: the contact behind the axis"
    head_angle = math.atan2(direction[2], math.hypot(direction[0], direction[1]))
    assert abs(head_angle - (math.pi / 2 - p["lam"])) < 1e-9, "head angle"
    assert np.dot(high - low, heading) < 0, "the axis leans back"
    for k in range(len(fig["frames"])):  # round wheels at every frame
        rim, hub = rear_wheel(frame_traces(fig, k))
        assert np.abs(np.linalg.norm(rim - hub, axis=1) - p["rR"]).max() < 1e-9
    page = (workdir / out / "lane-change.html").read_text(encoding="utf-8")
    label = "the system's bindings: the benchmark bicycle of Meijaard et al. (2007)" if bicycle == "benchmark" \
        else "--parameters browser: Batavus Browser, no rider (Moore 2012)"
    assert html.escape(label) in page


def test_each_frame_is_the_csvs(lane_change):
    fig, table = lane_change["figure"], lane_change["csv"]
    frames = fig["frames"]
    assert 200 <= len(frames) <= ride_page.MAX_FRAMES
    steps = fig["layout"]["sliders"][0]["steps"]
    assert len(steps) == len(frames) and steps[0]["label"] == "0.000" and steps[-1]["label"] == "10.000"
    times = [float(s["label"]) for s in steps]
    assert min(np.diff(times)) >= ride_page.FRAME_INTERVAL - 1e-9
    t = table["time"]
    p = BenchmarkParameters.benchmark()
    for k in range(0, len(frames), 10):
        row = int(np.argmin(np.abs(t - times[k])))
        traces = frame_traces(fig, k)
        assert abs(drawn_roll(traces) - table["bicycle.roll"][row]) < 1e-9, f"frame {k}"
        rear = points(traces["contacts"])[0]
        assert np.allclose(rear[:2], [table["bicycle.x"][row], table["bicycle.y"][row]], rtol=0, atol=1e-12)
        wheel = points(traces["rear wheel"])
        gap = np.flatnonzero(np.isnan(wheel[:, 0]))[0]
        hub, tip = wheel[gap + 1], wheel[gap + 2]
        spoke = (tip - hub) / np.linalg.norm(tip - hub)
        # the spoke: the rear frame's up axis turned about the axle by the wheel's angle (from the CSV)
        frame = kin.rear_frame_rotation(table["bicycle.yaw"][row], table["bicycle.roll"][row],
                                        table["bicycle.pitch"][row])
        angle = table["bicycle.rearWheelAngle"][row]
        expected = math.cos(angle) * frame[2] + math.sin(angle) * frame[0]
        assert np.allclose(spoke, expected, atol=1e-9), f"frame {k}"
        assert abs(np.linalg.norm(tip - hub) - p.rR) < 1e-9
        title = frames[k]["layout"]["title"]["text"]
        assert title.startswith(f"t = {times[k]:.3f} s")
        roll = table["bicycle.roll"][row]
        shown = float(re.search(r"roll ([+-][0-9.]+) rad", title).group(1))
        assert abs(shown - roll) <= 5e-5 + 1e-12
        for unit in ("rad", "\u00b0", "m/s", "N m"):
            assert unit in title


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.text = [], []

    def handle_starttag(self, tag, attrs):
        self.links += [v for k, v in attrs if k in ("src", "href")]

    def handle_data(self, data):
        self.text.append(data)


def test_the_header_and_the_page_size(lane_change):
    page, summary = lane_change["page"], lane_change["summary"]
    assert len(page.encode("utf-8")) <= 10 * MB
    parser = _Links()
    parser.feed(page)
    assert parser.links == [], "everything inline: plotly.js too"
    assert "<script src" not in page and "cdn.plot.ly" not in page.split("Plotly.newPlot")[1]
    text = " ".join(parser.text)
    assert "lane-change: Lane change of 3.5 m" in text
    assert "completed at t = 10 s" in text
    assert f"{summary['wall_time']:.2f} s" in text
    for override in ("bicycle.speed_start = 5.0 (scenario lane-change.toml)",
                     "rider.laneOffset = 3.5 (scenario lane-change.toml)"):
        assert override in text
    assert "the system's bindings: the benchmark bicycle of Meijaard et al. (2007)" in text
    assert "251 frames of the 1001 recorded points" in text
    layout = lane_change["figure"]["layout"]
    titles = [layout[f"yaxis{n}"]["title"]["text"] for n in range(2, 7)]
    assert titles == ["roll [deg]", "steer [deg]", "speed [m/s]", "torque [N m]", "lateral error [m]"]
    table = lane_change["csv"]
    drawn = {t["name"]: decode(t["y"]) for t in lane_change["figure"]["data"] if t.get("yaxis") in ("y2", "y3")}
    for name, column in (("roll", "bicycle.roll"), ("roll reference", "rider.rollReference"),
                         ("steer", "bicycle.steer")):  # in the FMUs' display unit of rad: deg
        np.testing.assert_allclose(drawn[name], np.degrees(table[column]), rtol=1e-15, atol=0, err_msg=name)
    assert layout["xaxis6"]["title"]["text"] == "time [s]"
    for n in range(2, 7):  # each history's legend beside its panel, off its data
        legend = layout[f"legend{n + 1}"]
        assert legend["xanchor"] == "left" and legend["x"] > layout[f"xaxis{n}"]["domain"][1]
    assert all(layout[f"xaxis{n}"]["ticksuffix"] == " s" for n in range(2, 6)), "a unit on every time axis"
    assert layout["xaxis"]["title"]["text"] == "X [m]" and layout["yaxis"]["title"]["text"] == "Y [m] (left)"
    assert [layout["scene"][a]["title"]["text"] for a in ("xaxis", "yaxis", "zaxis")] == \
        ["X [m]", "Y [m] (left)", "Z [m]"]
    names = {trace["name"] for trace in lane_change["figure"]["data"]}
    assert {"roll", "roll reference", "steer", "speed", "steer torque", "drive torque", "lateral error",
            "reference path", "rear contact", "front contact", "rear wheel", "front wheel", "rear frame",
            "front frame", "steer axis", "contacts", "rear contact trace", "front contact trace"} <= names
    buttons = [b["label"] for b in layout["updatemenus"][0]["buttons"]]
    assert any("play" in b for b in buttons) and any("pause" in b for b in buttons)


def test_a_fall_shows_its_instant_and_its_last_frame(workdir):
    done = cli("run", "slow-balance", "--without", "rider", "--html", "--out", "fall", cwd=workdir)
    assert done.returncode == 0, done.stderr
    summary = json.loads((workdir / "fall" / "slow-balance.json").read_text())
    assert summary["fell"] is True
    fall = summary["fall_time"]
    page = (workdir / "fall" / "slow-balance.html").read_text(encoding="utf-8")
    fig, table = figure(page), _csv(workdir / "fall" / "slow-balance.csv")
    assert f"fell at t = {fall:.6f} s" in page
    last = fig["frames"][-1]
    assert float(fig["layout"]["sliders"][0]["steps"][-1]["label"]) == pytest.approx(fall, abs=5e-4)
    assert table["time"][-1] == fall
    assert "the bicycle fell here" in last["layout"]["title"]["text"]
    assert "fell here" not in fig["frames"][-2]["layout"]["title"]["text"]
    traces = frame_traces(fig, len(fig["frames"]) - 1)
    assert abs(drawn_roll(traces) - table["bicycle.roll"][-1]) < 1e-9
    assert abs(abs(table["bicycle.roll"][-1]) - 1.2) < 1e-6, "the fall: |roll| at the roll limit"
    lines = [s for s in fig["layout"]["shapes"] if s["type"] == "line"]
    assert {s["xref"] for s in lines} == {f"x{n}" for n in range(2, 7)}, "on every time history"
    assert all(s["x0"] == fall == s["x1"] for s in lines)
    marker = next(trace for trace in fig["data"] if trace["name"] == "fall")
    assert decode(marker["x"])[0] == table["bicycle.x"][-1]
    assert "not in this run" in json.dumps(fig["layout"]["annotations"]), "the rider's panels, empty"


def test_a_long_run_is_decimated_and_says_so(workdir):
    done = cli("run", "steady-turn", "--stop-time", "120", "--html", "--out", "long", cwd=workdir)
    assert done.returncode == 0, done.stderr
    page = (workdir / "long" / "steady-turn.html").read_text(encoding="utf-8")
    assert len(page.encode("utf-8")) <= 10 * MB
    fig = figure(page)
    assert len(fig["frames"]) == ride_page.MAX_FRAMES
    assert "300 frames of the 12001 recorded points (decimated: one every 0.4 s)" in page
    assert "the time histories show" in page
    roll = next(trace for trace in fig["data"] if trace["name"] == "roll")
    assert len(decode(roll["x"])) <= ride_page.MAX_POINTS + 1 and decode(roll["x"])[-1] == 120.0


def test_frame_rows_keep_the_first_and_the_last_point():
    t = np.round(np.arange(0, 100001) * 0.001, 12)
    rows = ride_page.frame_rows(t)
    assert len(rows) == ride_page.MAX_FRAMES and rows[0] == 0 and rows[-1] == len(t) - 1
    assert np.all(np.diff(rows) > 0)
    short = np.array([0.0, 0.1, 0.2, 0.25])  # steps coarser than the frames: every point, the last too
    assert ride_page.frame_rows(short).tolist() == [0, 1, 2, 3]
    assert ride_page.frame_rows(np.array([0.0])).tolist() == [0]


def test_what_the_run_did_not_record_is_computed_or_said(lane_change):
    """Without pitch: solved from the holonomic constraint (the same drawing); without wheel angles: no spoke."""
    full = _result(lane_change["csv_path"], "lane-change")
    bare = _result(lane_change["csv_path"], "lane-change",
                   drop=("bicycle.pitch", "bicycle.rearWheelAngle", "bicycle.frontWheelAngle"))
    p = BenchmarkParameters.benchmark()
    with_pitch, _ = ride_page.figure(full, p)
    without, notes = ride_page.figure(bare, p)
    assert any("pitch is not among the recorded outputs: computed from the holonomic constraint" in n
               for n in notes)
    assert any("rear wheel's angle is not among the recorded outputs" in n for n in notes)
    for k in (0, 50, 120, 250):
        a, b = frame_traces(with_pitch, k), frame_traces(without, k)
        assert np.allclose(points(a["front frame"]), points(b["front frame"]), atol=1e-12, equal_nan=True)
        assert not np.isnan(points(b["rear wheel"])[:, 0]).any(), "a rim, no spoke"
    page = ride_page.page_html(bare, p, ride_page.PageHeader("lane-change"))
    assert "computed from the holonomic constraint" in page


def test_an_interrupted_run_says_so():
    result = RunResult(name="x", algorithm="jacobi", step=0.1, times=[0.0, 0.1], rows=[[0.0], [0.1]],
                       columns=["bicycle.roll"], status="interrupted",
                       message="interrupted by SIGINT at t = 0.1 s")
    page = ride_page.page_html(result, None, ride_page.PageHeader("x", options=["without rider"]))
    assert "interrupted (interrupted by SIGINT at t = 0.1 s)" in page
    assert "no 3D view" in page and "jacobi, step 0.1 s, without rider" in page
