"""A run's pictures and summary say what ran (#21): titles, warnings, the controller by its connections.

The figures are inspected as matplotlib objects (their texts, limits, artists), never as pixels: the
drawing functions are run here with ``cosim.pictures.plots.save`` replaced by one that keeps the figure.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli as cli

from cosim.pictures import plots
from cosim.engine.plan import Connection
from cosim.engine.result import RunResult
from cosim.pictures.roles import roles

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _kept_figures(monkeypatch, module) -> dict:
    """The figures ``module.save`` is given, by file name, kept open (drawn, not written)."""
    kept = {}

    def keep(fig, path, dpi):  # noqa: ANN001, ANN202, ARG001
        fig.canvas.draw()
        kept[Path(path).name] = fig
        return path

    monkeypatch.setattr(module, "save", keep)
    monkeypatch.setattr(plots.pyplot(), "close", lambda fig: None)
    return kept


@pytest.fixture
def figures(monkeypatch):
    """Every figure the pictures save, by file name (drawn in this process: no painter)."""
    kept = _kept_figures(monkeypatch, plots)

    class HerePainter:  # draws in this process, so that the figures can be kept
        def draw(self, result, jobs, stop=None):  # noqa: ANN001, ANN202, ARG002
            return {key: plots.PICTURES[key](result, path, **options) for key, path, options in jobs}

        def close(self) -> None:
            pass

    import cosim.run
    monkeypatch.setattr(cosim.run, "Painter", HerePainter)
    return kept


def title_of(fig) -> str:  # noqa: ANN001
    return fig.get_suptitle()


def inside(fig, text) -> bool:  # noqa: ANN001
    """Whether a drawn text lies wholly inside its figure."""
    box = text.get_window_extent(fig.canvas.get_renderer())
    whole = fig.bbox
    return box.x0 >= whole.x0 and box.x1 <= whole.x1 and box.y0 >= whole.y0 and box.y1 <= whole.y1


def browser_name() -> str:
    """The Browser's name as its bundled parameter file describes it (not as the code under test says)."""
    description = ET.parse(ROOT / "cosim" / "parameters" / "browser.ssv").getroot().get("description")
    return description.split(":")[1].split(",")[0].strip()  # "Batavus Browser"


def test_the_titles_and_summary_name_the_speed_the_parameter_set_and_every_override(system, tmp_path,
                                                                                     figures):
    from cosim.run import run_scenario
    from cosim.engine.scenario import load_scenario

    result, files = run_scenario("lane-change", ssp=system, out=tmp_path, parameters=["browser"],
                                 set=["bicycle.speed_start=3", "rider.targetSpeed=3"], animate=True, html=True)
    assert result.series("bicycle.speed")[0] == 3.0
    assert "{rider.targetSpeed} m/s" in load_scenario("lane-change").description
    description = "Lane change of 3.5 m to the left at 3 m/s, starting at t = 1 s"  # with the run's values
    for name in ("lane-change_time.png", "lane-change_path.png", "lane-change.gif"):
        title = plots.DRAWN[name]["title"] if name.endswith(".gif") else title_of(figures[name])
        flat = " ".join(title.split())
        assert description in flat, "the scenario's description, with the values the run used, whole"
        assert "5 m/s" not in flat and "{" not in flat
        assert re.search(r"\b3(\.0*)? m/s", flat), "the speed the run started at"
        assert browser_name() in flat
        assert "bicycle.speed_start = 3" in flat and "rider.targetSpeed = 3" in flat
        assert "\n" in title
        if name in figures:
            assert inside(figures[name], figures[name]._suptitle), "wrapped, inside the picture"  # noqa: SLF001
    assert f"<h1>lane-change: {description}</h1>" in files.page.read_text(encoding="utf-8")
    summary = json.loads(files.summary.read_text())
    assert summary["description"] == description
    ran = summary["ran"]
    assert ran["speed_start"] == 3.0
    assert browser_name() in ran["parameter_set"]
    assert any("bicycle.speed_start" in o for o in ran["overrides"])
    assert any("rider.targetSpeed" in o for o in ran["overrides"])


def test_a_run_of_the_scenario_as_it_is_names_the_benchmark_and_lists_no_override_of_its_own(system, tmp_path,
                                                                                            figures):
    from cosim.run import run_scenario

    run_scenario("lane-change", ssp=system, out=tmp_path, plot=True)
    title = " ".join(title_of(figures["lane-change_time.png"]).split())
    assert "Meijaard" in title, "the system's own bicycle: the benchmark"
    assert "--set" not in title and "Browser" not in title


def test_a_description_of_its_own_numbers_is_told_which_were_set_over_it(system, tmp_path, figures):
    from cosim.run import run_scenario

    scenario = tmp_path / "fixed.toml"
    text = (ROOT / "cosim" / "scenarios" / "lane-change.toml").read_text()
    scenario.write_text(re.sub(r'description = ".*"', 'description = "Lane change at 5 m/s"', text))
    run_scenario(str(scenario), ssp=system, out=tmp_path / "out", stop_time=1.0,
                 set=["bicycle.speed_start=3", "rider.targetSpeed=3"])
    title = " ".join(title_of(figures["fixed_time.png"]).split())
    assert "Lane change at 5 m/s" in title
    assert "rider.targetSpeed = 3 (--set, over the scenario's 5)" in title
    assert "bicycle.speed_start = 3 (--set, over the scenario's 5)" in title


def test_a_placeholder_naming_nothing_is_one_line_and_list_fills_the_bundled_ones(workdir):
    text = (ROOT / "cosim" / "scenarios" / "lane-change.toml").read_text()
    (workdir / "typo.toml").write_text(re.sub(r'description = ".*"', 'description = "at {rider.targetSped} m/s"',
                                              text))
    done = cli("run", "typo.toml", "--no-plots", "--out", "typo", cwd=workdir)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "{rider.targetSped}" in done.stderr and "typo.toml" in done.stderr
    assert not (workdir / "typo").exists() or not list((workdir / "typo").iterdir())
    listed = cli("list", cwd=workdir).stdout
    assert "Lane change of 3.5 m to the left at 5 m/s, starting at t = 1 s" in listed and "{" not in listed


def test_dollars_and_tex_in_a_description_are_drawn_as_given(workdir, system, tmp_path, figures):
    from cosim.run import run_scenario

    text = (ROOT / "cosim" / "scenarios" / "lane-change.toml").read_text()
    given = "costs $$ and $x^2$ or $a_1^2 at 100%"
    (workdir / "dollars.toml").write_text(re.sub(r'description = ".*"', f'description = "{given}"', text))
    done = cli("run", "dollars.toml", "--stop-time", "0.5", "--animate", "--out", "dollars", cwd=workdir)
    assert done.returncode == 0, done.stderr  # drawn in the painter's process and here (the GIF)
    for name in ("dollars_time.png", "dollars_path.png", "dollars.gif"):
        assert (workdir / "dollars" / name).stat().st_size > 1000
    run_scenario(str(workdir / "dollars.toml"), ssp=system, out=tmp_path, stop_time=0.5)
    fig = figures["dollars_time.png"]
    assert given in " ".join(title_of(fig).split())
    assert not fig._suptitle.get_parse_math()  # noqa: SLF001 - drawn as given, not as mathtext


TOKENS = ("bicycle.speed_start = 3 (--set, over the scenario's 5)", "rider.targetSpeed = 3 (--set, over the "
          "scenario's 5)", "start speed 3 m/s", "3.5 m", "3 m/s", "t = 1 s", "0.05 rad")


def test_titles_break_between_tokens_only(system, tmp_path, figures):
    from cosim.pictures.caption import Caption, wrap

    description = "Lane change of 3.5 m to the left at 3 m/s, starting at t = 1 s; leaning 0.05 rad"
    caption = Caption("lane-change", description, 3.0, "the benchmark bicycle of Meijaard et al. (2007)",
                      tuple(TOKENS[:2]))
    for width in range(20, 101):
        for text in (caption.wrapped(width), wrap(description, width)):
            lines = text.splitlines()
            assert " ".join(" ".join(lines).split()) == " ".join(text.split())
            for token in TOKENS:
                if token in " ".join(text.split()) and len(token) <= width:
                    assert any(token in line for line in lines), (width, token, lines)
    from cosim.run import run_scenario

    run_scenario("lane-change", ssp=system, out=tmp_path, stop_time=1.0,
                 set=["bicycle.speed_start=3", "rider.targetSpeed=3"])
    for name in ("lane-change_time.png", "lane-change_path.png"):
        lines = title_of(figures[name]).splitlines()
        for token in ("bicycle.speed_start = 3", "rider.targetSpeed = 3", "3.5 m", "3 m/s", "t = 1 s"):
            assert any(token in line for line in lines), (token, lines)


@pytest.mark.parametrize(("scenario", "args"), [("lane-change", {"set": ["bicycle.speed_start=3",
                                                                         "rider.targetSpeed=3"]}),
                                                ("slow-balance", {})])
def test_the_legends_lie_outside_the_data_and_angles_are_in_degrees(system, tmp_path, figures, scenario, args):
    from cosim.run import run_scenario

    result, _ = run_scenario(scenario, ssp=system, out=tmp_path, **args)
    fig = figures[f"{scenario}_time.png"]
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        legend = ax.get_legend()
        assert legend is not None, ax.get_ylabel()
        box, data = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert box.y0 >= data.y1 - 1, f"{ax.get_ylabel()}: the legend hides no curve"
        assert inside(fig, legend)
        others = [o.get_window_extent(renderer) for o in fig.axes if o is not ax]
        assert not any(box.overlaps(o) for o in others), "nor another panel"
    roll, steer = fig.axes[0], fig.axes[1]
    assert (roll.get_ylabel(), steer.get_ylabel()) == ("roll [deg]", "steer [deg]")
    lines = {line.get_label(): line.get_ydata() for line in roll.get_lines() + steer.get_lines()}
    np.testing.assert_allclose(lines["roll"], np.degrees(result.series("bicycle.roll")), rtol=1e-15, atol=0)
    np.testing.assert_allclose(lines["steer"], np.degrees(result.series("bicycle.steer")), rtol=1e-15, atol=0)
    header = (tmp_path / f"{scenario}.csv").read_text().splitlines()[1].split(",")
    assert float(header[0]) == 0.0  # the files keep radians: the CSV's first roll is the run's, in rad
    assert result.series("bicycle.roll")[0] == float(header[1 + result.columns.index("bicycle.roll")])


def test_a_long_description_is_wrapped_in_the_titles_never_cut(system, tmp_path, figures):
    from cosim.run import run_scenario

    words = " ".join(f"word{i}" for i in range(40))  # 40 distinct words, some 280 characters
    scenario = tmp_path / "wordy.toml"
    text = (ROOT / "cosim" / "scenarios" / "lane-change.toml").read_text()
    text = re.sub(r'description = ".*"', f'description = "{words}"', text)
    assert "laneOffset = 3.5" in text
    scenario.write_text(text.replace("laneOffset = 3.5", "laneOffset = 2.25"))  # the system's is 3.5
    run_scenario(str(scenario), ssp=system, out=tmp_path / "out", stop_time=1.0)
    for name in ("wordy_time.png", "wordy_path.png"):
        fig = figures[name]
        title = title_of(fig)
        assert all(f"word{i}" in title.split() for i in range(40)), "every word there"
        assert "rider.laneOffset = 2.25" in " ".join(title.split()), "the scenario's value that is not the system's"
        assert "targetSpeed" not in title, "the scenario's values equal to the system's are not overrides"
        assert inside(fig, fig._suptitle), "and inside the picture"  # noqa: SLF001


def test_a_measured_sets_warning_is_one_line_on_stderr_and_quiet_silences_it(workdir):
    done = cli("run", "lane-change", "--parameters", "browser", "--stop-time", "2", "--no-plots", "--out", "loud",
               cwd=workdir)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "triangle inequality" in line]
    assert lines, done.stderr
    assert all(line.startswith("warning: ") for line in lines)
    assert len(lines) == len(set(lines)), "each once"
    # the set goes to the bicycle and to the rider's model of it: the same text, one line naming both
    assert len(lines) == 1 and lines[0].startswith("warning: bicycle, rider: InertiaWarning: "), lines
    summary = json.loads((workdir / "loud" / "lane-change.json").read_text())
    assert any("triangle inequality" in w for w in summary["warnings"]), "the summary keeps them"

    quiet = cli("run", "lane-change", "--parameters", "browser", "--stop-time", "2", "--no-plots", "--quiet",
                "--out", "quiet", cwd=workdir)
    assert quiet.returncode == 0, quiet.stderr
    assert quiet.stderr == ""
    summary = json.loads((workdir / "quiet" / "lane-change.json").read_text())
    assert any("triangle inequality" in w for w in summary["warnings"])


def test_quiet_never_silences_an_error(workdir):
    done = cli("run", "lane-change", "--quiet", "--set", "bicycle.nothing=1", "--out", "bad", cwd=workdir)
    assert done.returncode == 2
    assert done.stderr.startswith("error: ") and "nothing" in done.stderr
    done = cli("sweep", "nonesuch", "--quiet", "--out", "bad", cwd=workdir)
    assert done.returncode == 2 and done.stderr.startswith("error: ")


def test_the_animation_says_it_is_being_drawn_unless_quiet(workdir):
    done = cli("run", "lane-change", "--stop-time", "1", "--animate", "--no-plots", "--out", "gif", cwd=workdir)
    assert done.returncode == 0, done.stderr
    frames = re.findall(r"animation \((\d+) frames\)", done.stderr)
    assert len(frames) == 1
    from PIL import Image
    with Image.open(workdir / "gif" / "lane-change.gif") as gif:
        assert gif.n_frames == int(frames[0]), "the line tells how many frames there are"
    quiet = cli("run", "lane-change", "--stop-time", "1", "--animate", "--no-plots", "--quiet", "--out", "gif2",
                cwd=workdir)
    assert quiet.returncode == 0 and quiet.stderr == ""


# -- the controller found by what it drives ------------------------------------------------------------
def recorded(columns: dict[str, np.ndarray], t: np.ndarray) -> RunResult:
    values = np.column_stack([columns[c] for c in columns])
    return RunResult(name="mine", algorithm="gauss-seidel", step=float(t[1] - t[0]), times=list(t),
                     columns=list(columns), blocks=[values])


def one_ride(controller: str, n: int = 200) -> tuple[RunResult, list[Connection]]:
    t = np.linspace(0.0, 2.0, n)
    columns = {"bicycle.roll": 0.01 * np.sin(t), "bicycle.steer": 0.02 * np.sin(t),
               "bicycle.speed": np.full(n, 4.0), "bicycle.x": 4.0 * t, "bicycle.y": 0.1 * t,
               "bicycle.frontContactX": 4.0 * t + 1.0, "bicycle.frontContactY": 0.1 * t,
               f"{controller}.out1": 0.5 * np.cos(t), f"{controller}.out2": np.full(n, 0.1)}
    connections = [Connection(controller, "out1", "bicycle", "steerTorque"),
                   Connection(controller, "out2", "bicycle", "driveTorque"),
                   Connection("bicycle", "roll", controller, "roll")]
    return recorded(columns, t), connections


def test_the_controllers_torques_are_the_outputs_that_drive_the_bicycles_inputs():
    result, connections = one_ride("controller")
    found = roles(result.columns, connections)
    assert found["steer_torque"] == "controller.out1"
    assert found["drive_torque"] == "controller.out2"
    assert roles(["bicycle.roll", "pilot.steerTorque"]) == {"steer_torque": "pilot.steerTorque"}, "by name"


def test_the_torque_panel_draws_a_controller_of_another_name(tmp_path, figures):
    result, connections = one_ride("controller")
    plots.plot_time_histories(result, tmp_path / "mine_time.png", "mine",
                              roles=roles(result.columns, connections))
    torque = figures["mine_time.png"].axes[-1]
    texts = [t.get_text() for t in torque.texts]
    assert "not in this run" not in texts
    drawn = {tuple(np.round(line.get_ydata()[:3], 12)) for line in torque.get_lines()}
    assert tuple(np.round(result.series("controller.out1")[:3], 12)) in drawn
    assert tuple(np.round(result.series("controller.out2")[:3], 12)) in drawn


def test_a_controller_of_ones_own_gets_its_torque_panel_in_the_runs_picture(fmus, tmp_path, figures):
    from cosim.run import run_scenario

    subprocess.run([sys.executable, str(EXAMPLES / "own_controller" / "make_system.py"), "--bicycle",
                    str(fmus["Bicycle"]), "--out", str(tmp_path / "mine")], cwd=tmp_path, check=True,
                   capture_output=True, timeout=300)
    result, _ = run_scenario(str(tmp_path / "mine" / "my-ride.toml"), out=tmp_path / "results",
                             stop_time=2.0)
    assert "controller.steerTorque" in result.columns and not any(c.startswith("rider.") for c in result.columns)
    torque = figures["my-ride_time.png"].axes[-1]
    assert "not in this run" not in [t.get_text() for t in torque.texts]
    steer = result.series("controller.steerTorque")
    assert any(np.array_equal(line.get_ydata(), steer) for line in torque.get_lines())


def test_sweep_metrics_find_the_controller_by_its_connections():
    from cosim.sweep.cases import case_metrics

    result, connections = one_ride("controller")
    metrics = case_metrics(result, connections)
    torque = result.series("controller.out1")
    assert metrics["steer_torque_peak"] == pytest.approx(np.abs(torque).max(), rel=1e-12)
    assert metrics["steer_torque_rms"] == pytest.approx(np.sqrt(np.mean(torque**2)), rel=1e-12)


# -- the top view and the animation ---------------------------------------------------------------------
def lane_change(n: int = 500) -> RunResult:
    t = np.linspace(0.0, 10.0, n)
    y = 3.5 / (1.0 + np.exp(-(t - 4.0) * 2.0))
    columns = {"bicycle.roll": 0.05 * np.sin(t) - 1e-4, "bicycle.steer": np.full(n, -1e-4),
               "bicycle.speed": np.full(n, 5.0), "bicycle.x": 5.0 * t, "bicycle.y": y,
               "bicycle.frontContactX": 5.0 * t + 1.0, "bicycle.frontContactY": y,
               "rider.pathX": 5.0 * t, "rider.pathY": y}
    return recorded(columns, t)


def test_the_top_view_frames_the_path_at_equal_scales_with_its_end_in_the_legend(tmp_path, figures):
    result = lane_change()
    plots.plot_path(result, tmp_path / "lc_path.png", "a lane change")
    ax = figures["lc_path.png"].axes[0]
    x, y = result.series("bicycle.x"), result.series("bicycle.y")
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < x.min() and x1 > x.max() and y0 < y.min() and y1 > y.max(), "every point inside"
    assert x1 - x0 < 1.3 * np.ptp(x), "margins, not a box of another size"
    assert y1 - y0 < 4.0 * np.ptp(y), "a 3.5 m lane change in at most some 14 m of Y"
    assert ax.get_aspect() == 1.0
    legend = ax.get_legend()
    ends = [h for h in legend.legend_handles if getattr(h, "get_marker", lambda: None)() not in (None, "None")]
    assert ends, "the end marker is in the legend"


def test_the_animation_has_labelled_axes_with_units_and_never_shows_minus_zero(tmp_path, monkeypatch):
    import matplotlib.text

    shown = []
    real = matplotlib.text.Text.set_text

    def record(self, text):  # noqa: ANN001, ANN202
        shown.append(str(text))
        return real(self, text)

    monkeypatch.setattr(matplotlib.text.Text, "set_text", record)
    result = lane_change(60)  # steer -1e-4 rad throughout, roll -1e-4 rad at the start
    plots.animate(result, tmp_path / "lc.gif", fps=5, max_frames=10)
    drawn = plots.DRAWN["lc.gif"]
    for ax in drawn["axes"]:
        assert "[m]" in ax["xlabel"] and "[m]" in ax["ylabel"], ax
    frames = [text for text in shown if "roll" in text and "steer" in text]
    assert len(frames) >= 10
    assert not any(re.search(r"-0\.0\b", text) for text in frames), frames[:3]
    assert all(re.search(r"steer\s+\+?0\.0 deg", text) for text in frames), frames[:3]


# -- sweep maps -----------------------------------------------------------------------------------------
@pytest.fixture
def maps(monkeypatch):
    """Every figure a sweep's picture saves, by file name."""
    from cosim.sweep import report as sweep_report

    return _kept_figures(monkeypatch, sweep_report)


def a_sweep(metric: str, description: str = "a grid", random: bool = False):  # noqa: ANN201
    from cosim.sweep.file import parse_sweep

    axes = ({"bicycle.speed_start": {"low": 1.0, "high": 6.0}, "bicycle.rollRate_start": {"low": 0.0, "high": 1.0}}
            if random else {"bicycle.speed_start": {"from": 1.0, "to": 6.0, "num": 6},
                            "bicycle.rollRate_start": {"from": 0.0, "to": 1.0, "num": 3}})
    data = {"description": description, "scenario": "slow-balance", "metric": metric, "axes": axes}
    if random:
        data["random"] = {"samples": 9, "seed": 1}
    return parse_sweep(data, "grid", "grid.toml")


def some_rows(sweep) -> list[dict]:  # noqa: ANN001
    rng = np.random.default_rng(3)
    rows = []
    for case in sweep.iter_cases():
        speed = case.values["bicycle.speed_start"]
        fell = speed < 3.0
        rows.append({"case": case.index, **case.values, "status": "terminated" if fell else "completed",
                     "fell": fell, "recovered": not fell and speed > 4.5, "max_abs_roll": float(rng.uniform(0, 1)),
                     "final_lateral_error": float(rng.uniform(-0.5, 0.2))})
    return rows


UNITS = {"bicycle.speed_start": "m/s", "bicycle.rollRate_start": "rad/s"}


@pytest.mark.parametrize("metric", ["fell", "recovered"])
def test_a_boolean_map_has_two_colours_and_a_two_entry_colour_bar(tmp_path, maps, metric):
    from cosim.sweep.report import plot_sweep

    sweep = a_sweep(metric)
    plot_sweep(sweep, some_rows(sweep), tmp_path / "grid.png", UNITS)
    fig = maps["grid.png"]
    bar_axes = fig.axes[1]
    mesh = fig.axes[0].collections[0]
    assert mesh.cmap.N == 2, "two colours, not a continuous map"
    assert len(bar_axes.get_yticks()) == 2
    labels = [t.get_text() for t in bar_axes.get_yticklabels()]
    assert len(set(labels)) == 2 and all(labels), labels
    assert mesh.norm(0.0) != mesh.norm(1.0)


def test_a_signed_metric_is_drawn_in_a_diverging_map_centred_on_zero(tmp_path, maps):
    from cosim.sweep.report import plot_sweep

    sweep = a_sweep("final_lateral_error")
    rows = some_rows(sweep)
    plot_sweep(sweep, rows, tmp_path / "grid.png", UNITS)
    mesh = maps["grid.png"].axes[0].collections[0]
    assert mesh.norm(0.0) == pytest.approx(0.5), "0 in the middle of the map"
    low, middle, high = mesh.cmap(0.0), mesh.cmap(0.5), mesh.cmap(1.0)
    assert sum(middle[:3]) > sum(low[:3]) and sum(middle[:3]) > sum(high[:3]), "light in the middle"
    assert high[0] > low[0] and low[2] > high[2], "two hues at the ends (red and blue)"
    assert "[m]" in maps["grid.png"].axes[1].get_ylabel()


@pytest.mark.parametrize("random", [False, True])
def test_fallen_cases_are_marked_on_the_map_of_another_metric(tmp_path, maps, random):
    from cosim.sweep.report import plot_sweep

    sweep = a_sweep("max_abs_roll", random=random)
    rows = some_rows(sweep)
    plot_sweep(sweep, rows, tmp_path / "grid.png", UNITS)
    ax = maps["grid.png"].axes[0]
    fallen = {(r["bicycle.speed_start"], r["bicycle.rollRate_start"]) for r in rows if r["fell"]}
    marks = [c for c in ax.collections if len(c.get_offsets()) == len(fallen)
             and {tuple(p) for p in np.asarray(c.get_offsets())} == fallen]
    assert marks, "a mark at each fallen case, and only there"
    assert "fell" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_a_maps_axes_and_colour_bar_have_units(tmp_path, maps):
    from cosim.sweep.report import plot_sweep

    sweep = a_sweep("max_abs_roll")
    plot_sweep(sweep, some_rows(sweep), tmp_path / "grid.png", UNITS)
    fig = maps["grid.png"]
    assert "[m/s]" in fig.axes[0].get_xlabel() and "[rad/s]" in fig.axes[0].get_ylabel()
    assert "[rad]" in fig.axes[1].get_ylabel()


def test_a_long_sweep_title_is_wrapped_inside_the_picture(tmp_path, maps):
    from cosim.sweep.file import load_sweep
    from cosim.sweep.report import plot_sweep

    envelope = load_sweep("rider-envelope")
    sweep = a_sweep("max_abs_roll", description=envelope.description + " " + envelope.description)
    plot_sweep(sweep, some_rows(sweep), tmp_path / "grid.png", UNITS)
    fig = maps["grid.png"]
    title = fig.axes[0].title
    assert title.get_text().split() == sweep.description.split(), "every word, in order"
    assert inside(fig, title)
