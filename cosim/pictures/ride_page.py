"""The run's page: one self-contained HTML file with the bicycle in 3D, its path and its time histories.

``python -m cosim run SCENARIO --html`` writes ``<scenario>.html`` (:func:`write_page`): a short
header (scenario, parameter set, every override, status, wall time), then one plotly figure:

* the bicycle in 3D, to scale, from the model's own kinematics
  (:func:`bicycle.kinematics.body_points`) with the run's parameters and the
  coordinates the run recorded at each frame (x, y, yaw, roll, pitch, steer and
  the wheel angles): both wheels as circles with a spoke that turns with the
  wheel's angle, the rear frame and the fork drawn through the model's points
  (hubs, mass centres B and H, the steer axis), the steer axis, the contact
  points and their traces on the ground; the view follows the bicycle;
* the path from above (rear and front contact, the rider's reference path);
* the time histories (roll with its reference, steer, speed, torques, lateral
  error), every axis with its unit (angles in deg, the FMUs' display unit), the fall marked;
* a time slider and play/pause; the figure's title gives the current time and
  roll, steer, speed and torques with their units.

The page is plotly's (``plotly.io.to_html``, plotly.js inline: it opens offline, from the file); the
only JavaScript besides plotly.js is the few lines of :data:`BUTTONS` (play and pause through
``Plotly.animate``).  Arrays go into the page as plotly's typed arrays (``{"dtype": "f8",
"bdata": ...}``, every bit of each double), so that what is drawn is the model's numbers.

The frames are the recorded points, decimated to at most :data:`MAX_FRAMES` (at least
:data:`FRAME_INTERVAL` apart; the first and the last point always among them, so a fall's last frame
is the fall); the time histories keep every point up to :data:`MAX_POINTS` per series.  The header
says how many frames there are, and what is not drawn (a coordinate the run did not record).
"""

from __future__ import annotations

import base64
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from bicycle import BenchmarkParameters
from fmpy import read_model_description

from cosim.engine.result import RunResult
from cosim.results.files import write_text_whole
from cosim.system.parameters import bicycle_parameter_names

from .page_text import html_text, link
from .units import Shown

# plotly and the model's kinematics (bicycle.kinematics) are imported where a page is drawn (start-up
# time: a run without --html needs neither)

__all__ = ["FRAME_INTERVAL", "MAX_FRAMES", "MAX_POINTS", "PageHeader", "bicycle_parameters", "figure",
           "frame_rows", "page_html", "parameter_values", "write_page"]

MAX_FRAMES = 300  # frames of the 3D view, at most
FRAME_INTERVAL = 0.04  # s between frames, at least (25 frames a second, played in real time)
MAX_POINTS = 5_000  # points of each time history, at most (a panel is about a thousand pixels wide)
RIM_POINTS = 40  # segments of a wheel's circle
TRACE_POINTS = 100  # points of a contact's trace so far, at most (then the current point)
DIV_ID = "ride"
HISTORIES = (0.58, 0.905)  # the time histories' part of the width; their legends beside them, off the data
# The only JavaScript of the page besides plotly.js: play and pause call Plotly.animate (plotly's API);
# an animation interrupted (by pause, the slider, another play) rejects its promise, which is caught here.
BUTTONS = """var gd = document.getElementById('{plot_id}');
gd.on('plotly_buttonclicked', function (event) {
  var args = event.button.args;
  Plotly.animate(gd, args[0], args[1]).catch(function () {});
});"""

_COLOURS = {"rear": "#1f5fa6", "front": "#d9730d", "wheel": "#333333", "axis": "#6a7fa8",
            "contact": "#c0392b", "centre": "#111111", "reference": "#999999", "fall": "#c0392b"}


@dataclass(frozen=True)
class PageHeader:
    """What the page's header says of the run besides its results.

    ``parameter_set`` names the bicycle's parameters (a bundled set's name, a
    file); ``overrides`` lists every value set over the system's (``"bicycle.speed_start = 5.0
    (scenario)"``); ``options`` the run's other choices (stop time, step, ordering, left out).
    """

    scenario: str
    description: str = ""
    parameter_set: str = ""
    overrides: Sequence[str] = field(default_factory=tuple)
    options: Sequence[str] = field(default_factory=tuple)


# -- the run's values ------------------------------------------------------------------------------------
def parameter_values(fmu: Path, values: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters of the FMU as a run sets them: the model description's start values, then ``values``."""
    start = {v.name: v.start for v in read_model_description(str(fmu)).modelVariables
             if v.causality == "parameter" and v.start is not None}
    out: dict[str, Any] = {}
    for name, text in start.items():
        try:
            out[name] = float(text)
        except ValueError:
            out[name] = text
    return out | dict(values)


def bicycle_parameters(values: Mapping[str, Any]) -> Any:
    """The bicycle's 26 benchmark parameters (:class:`bicycle.BenchmarkParameters`) from the FMU's values."""
    return BenchmarkParameters.from_dict({n: float(values[n]) for n in bicycle_parameter_names()})


def _column(result: RunResult, name: str) -> np.ndarray | None:
    return result.series(name) if name in result.columns and result.rows else None


def _typed(values: Any) -> dict[str, str]:
    """An array as plotly's typed array: little-endian doubles, base64 (exact, and a third of the text)."""
    data = np.ascontiguousarray(np.asarray(values, dtype="<f8"))
    return {"dtype": "f8", "bdata": base64.b64encode(data.tobytes()).decode("ascii")}


def frame_rows(t: np.ndarray, max_frames: int = MAX_FRAMES, interval: float = FRAME_INTERVAL) -> np.ndarray:
    """Indices of the recorded points drawn as frames: at least ``interval`` apart, at most ``max_frames``.

    The first and the last point are always frames (the last is where a fall ends the run).
    """
    n = len(t)
    if n <= 1:
        return np.arange(n)
    duration = float(t[-1] - t[0])
    spacing = max(interval, duration / max(max_frames - 1, 1))
    count = min(max_frames, math.floor(duration / spacing * (1 + 1e-12)) + 1)
    wanted = t[0] + spacing * np.arange(count)
    rows = np.clip(np.searchsorted(t, wanted - 1e-9 * max(spacing, 1.0)), 0, n - 1)
    rows = np.unique(np.append(rows, n - 1))
    return rows if len(rows) <= max_frames else np.append(rows[:max_frames - 1], n - 1)


# -- the bicycle in 3D -----------------------------------------------------------------------------------
@dataclass
class _Pose:
    """The run's coordinates at the frames, and what could not be drawn."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    steer: np.ndarray
    rear_angle: np.ndarray | None
    front_angle: np.ndarray | None
    notes: list[str]


def _pose(result: RunResult, rows: np.ndarray, params: Any) -> _Pose | None:
    """The coordinates at the frames' rows (None: the run did not record the bicycle's pose)."""
    get = {name: _column(result, f"bicycle.{name}") for name in
           ("x", "y", "yaw", "roll", "pitch", "steer", "rearWheelAngle", "frontWheelAngle")}
    if any(get[n] is None for n in ("x", "y", "yaw", "roll", "steer")):
        return None
    notes = []
    roll, steer = get["roll"][rows], get["steer"][rows]
    if get["pitch"] is not None:
        pitch = get["pitch"][rows]
    else:  # from the holonomic constraint, as the model solves it
        from bicycle import kinematics

        pitch = np.atleast_1d(kinematics.pitch(params, roll, steer))
        notes.append("pitch is not among the recorded outputs: computed from the holonomic constraint")
    angles = []
    for name, label in (("rearWheelAngle", "rear"), ("frontWheelAngle", "front")):
        if get[name] is None:
            notes.append(f"the {label} wheel's angle is not among the recorded outputs: its spoke is not "
                         "drawn")
            angles.append(None)
        else:
            angles.append(get[name][rows])
    return _Pose(t=result.t[rows], x=get["x"][rows], y=get["y"][rows], yaw=get["yaw"][rows], roll=roll,
                 pitch=pitch, steer=steer, rear_angle=angles[0], front_angle=angles[1], notes=notes)


def _polyline(*pieces: np.ndarray) -> np.ndarray:
    """Pieces of shape (..., k, 3) joined along k, with a gap (NaN) between pieces: one line trace."""
    gap = np.full((*pieces[0].shape[:-2], 1, 3), np.nan)
    parts: list[np.ndarray] = []
    for piece in pieces:
        if parts:
            parts.append(gap)
        parts.append(piece)
    return np.concatenate(parts, axis=-2)


def _bicycle_lines(params: Any, pose: _Pose) -> dict[str, np.ndarray]:
    """The drawn lines and points at every frame: name -> array (frames, points, 3)."""
    from bicycle import kinematics

    b = kinematics.body_points(params, pose.x, pose.y, pose.yaw, pose.roll, pose.pitch, pose.steer)
    phi = np.linspace(0.0, 2.0 * np.pi, RIM_POINTS + 1)

    def wheel(hub: np.ndarray, frame: np.ndarray, radius: float, angle: np.ndarray | None) -> np.ndarray:
        fx, fz = frame[:, None, 0, :], frame[:, None, 2, :]  # the wheel's plane: its frame's x and z
        rim = hub[:, None, :] + radius * (np.cos(phi)[None, :, None] * fx + np.sin(phi)[None, :, None] * fz)
        if angle is None:
            return rim
        spoke_dir = kinematics.rotation_y(angle) @ frame  # the wheel's own axes: turned about the axle
        spoke = np.stack([hub, hub + radius * spoke_dir[:, 2, :]], axis=1)
        return _polyline(rim, spoke)

    axis = b.steer_axis
    crown_s = np.sum((b.front_hub - b.steer_axis_base) * axis, axis=-1)[:, None]  # the hub's foot on the axis
    crown = b.steer_axis_base + crown_s * axis
    head_low = crown + 0.25 * params.rF * axis
    head_high = crown + params.rF * axis
    bar = 0.25 * b.front_frame[:, 1, :]  # the handlebar, along the front frame's lateral axis
    top = head_high + 0.12 * axis
    stack = np.stack
    return {
        "rear wheel": wheel(b.rear_hub, b.rear_frame, params.rR, pose.rear_angle),
        "front wheel": wheel(b.front_hub, b.front_frame, params.rF, pose.front_angle),
        "rear frame": stack([b.rear_hub, head_low, head_high, b.rear_frame_centre, b.rear_hub], axis=1),
        "front frame": _polyline(stack([top, crown, b.front_hub], axis=1),
                                 stack([top - bar, top + bar], axis=1)),
        "steer axis": stack([b.steer_axis_base, top + 0.1 * axis], axis=1),
        "contacts": stack([b.rear_contact, b.front_contact], axis=1),
        "mass centres": stack([b.rear_frame_centre, b.front_frame_centre], axis=1),
    }


_STYLE: dict[str, dict[str, Any]] = {
    "rear wheel": {"mode": "lines", "line": {"color": _COLOURS["wheel"], "width": 5}},
    "front wheel": {"mode": "lines", "line": {"color": _COLOURS["wheel"], "width": 5}},
    "rear frame": {"mode": "lines", "line": {"color": _COLOURS["rear"], "width": 7}},
    "front frame": {"mode": "lines", "line": {"color": _COLOURS["front"], "width": 7}},
    "steer axis": {"mode": "lines", "line": {"color": _COLOURS["axis"], "width": 2, "dash": "dash"}},
    "contacts": {"mode": "markers", "marker": {"color": _COLOURS["contact"], "size": 5}},
    "mass centres": {"mode": "markers", "marker": {"color": _COLOURS["centre"], "size": 4,
                                                   "symbol": "circle-open"}},
    "rear contact trace": {"mode": "lines", "line": {"color": _COLOURS["rear"], "width": 3}},
    "front contact trace": {"mode": "lines", "line": {"color": _COLOURS["front"], "width": 2}},
}

_HOVER = {"contacts": ["rear contact", "front contact"],
          "mass centres": ["B: rear frame (and rider) mass centre", "H: front frame mass centre"]}


def _xyz(points: np.ndarray) -> dict[str, Any]:
    return {"x": _typed(points[..., 0]), "y": _typed(points[..., 1]), "z": _typed(points[..., 2])}


def _traces_so_far(contacts: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The rear and front contacts' traces up to frame ``k``: at most TRACE_POINTS earlier frames, then k."""
    stride = max(1, math.ceil(len(contacts) / TRACE_POINTS))
    earlier = np.arange(0, k, stride)
    picked = np.append(earlier, k)
    return contacts[picked, 0, :], contacts[picked, 1, :]


# -- the figure -----------------------------------------------------------------------------------------
_PANELS = (  # (quantity, its unit where the FMUs declare none, [(column, legend name, colour)]); a reference
    # is dashed; each panel in the unit the pictures show its first column in (cosim.pictures.units: deg)
    ("roll", "rad", [("bicycle.roll", "roll", "#1f5fa6"),
                     ("rider.rollReference", "roll reference", "#888888")]),
    ("steer", "rad", [("bicycle.steer", "steer", "#d9730d")]),
    ("speed", "m/s", [("bicycle.speed", "speed", "#2e8b57")]),
    ("torque", "N m", [("rider.steerTorque", "steer torque", "#7b3fa0"),
                       ("rider.driveTorque", "drive torque", "#8c564b")]),
    ("lateral error", "m", [("rider.lateralError", "lateral error", "#17868a")]),
)
_NOW = (("roll", "bicycle.roll", "rad"), ("steer", "bicycle.steer", "rad"), ("speed", "bicycle.speed", "m/s"),
        ("steer torque", "rider.steerTorque", "N m"), ("drive torque", "rider.driveTorque", "N m"))


def _signed(value: float, digits: int) -> str:
    """``value`` with its sign and ``digits`` decimals; what rounds to zero is +0 (never -0.00)."""
    text = f"{value:+.{digits}f}"
    return f"{0.0:+.{digits}f}" if float(text) == 0.0 else text


def _now_text(result: RunResult, row: int, fell_here: bool) -> str:
    """The figure's title at one frame: the time and the values, with units (angles also in degrees)."""
    parts = [f"t = {result.times[row]:.3f} s"]
    for label, column, unit in _NOW:
        if column in result.columns:
            value = result.rows[row][result.columns.index(column)]
            text = f"{label} {_signed(value, 4)} {unit}"
            if unit == "rad":
                text += f" ({_signed(math.degrees(value), 2)}\u00b0)"
            parts.append(text)
    title = " \u00b7 ".join(parts)
    return title + ("<br><b>the bicycle fell here</b>" if fell_here else "")


def _status(result: RunResult) -> str:
    if result.fell and result.fall_time is not None:
        return f"fell at t = {result.fall_time:.6f} s"
    if result.status == "completed":
        end = f" at t = {result.times[-1]:g} s" if result.times else ""
        return f"completed{end}"
    if result.status == "interrupted":
        return f"interrupted ({result.message})" if result.message else "interrupted"
    return f"{result.status} ({result.message})" if result.message else result.status


def _stride(n: int) -> np.ndarray:
    """Rows of the time histories: every point, or every k-th (and the last) beyond MAX_POINTS."""
    if n <= MAX_POINTS:
        return np.arange(n)
    return np.unique(np.append(np.arange(0, n, math.ceil(n / MAX_POINTS)), n - 1))


class _Figure:
    """The figure as it is built: traces, the traces each frame updates and their values, the layout."""

    def __init__(self, result: RunResult, rows: np.ndarray, height_px: int,
                 units: Mapping[str, Shown] | None = None) -> None:
        self.result, self.rows, self.t = result, rows, result.t
        self.units = units or {}
        self.rows_2d = _stride(len(self.t))
        self.fell = result.fell and result.fall_time is not None
        self.data: list[dict[str, Any]] = []
        self.moving: list[int] = []  # the traces each frame updates, in order
        self.per_frame: list[list[dict[str, Any]]] = [[] for _ in rows]
        self.frame_layout: list[dict[str, Any]] = [
            {"title": {"text": _now_text(result, int(row), self.fell and k == len(rows) - 1)}}
            for k, row in enumerate(rows)]
        self.notes: list[str] = []
        self.layout: dict[str, Any] = {
            "height": height_px, "margin": {"l": 60, "r": 20, "t": 70, "b": 40},
            "paper_bgcolor": "white", "plot_bgcolor": "white", "font": {"family": "sans-serif", "size": 12},
            "title": {"text": self.frame_layout[0]["title"]["text"], "x": 0.01, "xanchor": "left",
                      "font": {"size": 14}},
            "hovermode": "closest", "shapes": [], "annotations": [],
        }

    def add(self, trace: dict[str, Any], frames: list[dict[str, Any]] | None = None) -> None:
        """A trace; with ``frames`` (one update per frame) a trace the slider moves."""
        if frames is not None:
            self.moving.append(len(self.data))
            for k, update in enumerate(frames):
                self.per_frame[k].append(update)
        self.data.append(trace)

    # the bicycle, in 3D
    def bicycle(self, params: Any, pose: _Pose) -> None:
        """The 3D view: the bicycle at every frame, its contacts' traces, a view that follows it."""
        self.notes += pose.notes
        lines = _bicycle_lines(params, pose)
        contacts = lines["contacts"]
        so_far = [_traces_so_far(contacts, k) for k in range(len(self.rows))]
        for name, style in _STYLE.items():
            trace = {"type": "scatter3d", "name": name, **style, "legend": "legend"}
            if name.endswith("trace"):
                which = 0 if name.startswith("rear") else 1
                points = [_xyz(pair[which]) for pair in so_far]
            else:
                points = [_xyz(lines[name][k]) for k in range(len(self.rows))]
            if name in _HOVER:
                trace |= {"text": _HOVER[name], "hovertemplate": "%{text}<br>X %{x:.3f} m, Y %{y:.3f} m, "
                          "Z %{z:.3f} m<extra></extra>"}
            else:
                trace["hoverinfo"] = "skip"
            self.add(trace | points[0], points)
        half = 0.55 * max(params.w + params.rR + params.rF, 1.0) + 0.15
        top = 1.15 * max(float(np.nanmax(lines[n][..., 2]))
                         for n in ("rear frame", "front frame", "steer axis"))
        centres = contacts.mean(axis=1)
        for k, update in enumerate(self.frame_layout):
            update["scene"] = {"xaxis": {"range": [centres[k, 0] - half, centres[k, 0] + half]},
                               "yaxis": {"range": [centres[k, 1] - half, centres[k, 1] + half]}}
        self.layout["scene"] = {
            "domain": {"x": [0.0, 0.5], "y": [0.40, 1.0]},
            "aspectmode": "manual", "aspectratio": {"x": 1.0, "y": 1.0, "z": top / (2 * half)},
            "xaxis": {"title": {"text": "X [m]"}, "autorange": False,
                      **self.frame_layout[0]["scene"]["xaxis"]},
            "yaxis": {"title": {"text": "Y [m] (left)"}, "autorange": False,
                      **self.frame_layout[0]["scene"]["yaxis"]},
            "zaxis": {"title": {"text": "Z [m]"}, "autorange": False, "range": [0.0, top]},
            "camera": {"eye": {"x": -0.7, "y": -1.1, "z": 0.4}, "up": {"x": 0, "y": 0, "z": 1}},
        }
        self.layout["legend"] = {"x": 0.5, "xanchor": "right", "y": 1.0, "yanchor": "top",
                                 "bgcolor": "rgba(255,255,255,0.7)", "font": {"size": 10}}
        self.notes.append(
            f"drawn to scale from the model's geometry: rear wheel radius rR = {params.rR:g} m, front wheel "
            f"radius rF = {params.rF:g} m, wheelbase w = {params.w:g} m, trail c = {params.c:g} m, "
            f"steer-axis tilt \u03bb = {params.lam:g} rad (head angle "
            f"{90 - math.degrees(params.lam):.2f}\u00b0); the "
            "head tube's length and the handlebar are not parameters of the model, drawn only to show the "
            "fork's turn")

    # the path from above
    def path(self, top: float) -> None:
        """Rear and front contact and the reference path from above, to scale; the point now; the fall."""
        result, rows_2d = self.result, self.rows_2d
        curves = [("reference path", "rider.pathX", "rider.pathY", _COLOURS["reference"], "dash", 2.0),
                  ("rear contact", "bicycle.x", "bicycle.y", _COLOURS["rear"], "solid", 1.5),
                  ("front contact", "bicycle.frontContactX", "bicycle.frontContactY", _COLOURS["front"],
                   "solid", 1.5)]
        common = {"type": "scatter", "xaxis": "x", "yaxis": "y", "legend": "legend2"}
        for name, cx, cy, colour, dash, width in curves:
            px, py = _column(result, cx), _column(result, cy)
            if px is not None and py is not None:
                self.add(common | {"mode": "lines", "name": name, "x": _typed(px[rows_2d]),
                                   "y": _typed(py[rows_2d]), "line": {"color": colour, "dash": dash,
                                                                      "width": width},
                                   "hovertemplate": f"{name}<br>X %{{x:.3f}} m<br>Y %{{y:.3f}} m"
                                                    "<extra></extra>"})
        x, y = _column(result, "bicycle.x"), _column(result, "bicycle.y")
        if x is not None and y is not None:
            self.add(common | {"mode": "markers", "name": "now", "x": _typed(x[self.rows[:1]]),
                               "y": _typed(y[self.rows[:1]]),
                               "marker": {"color": _COLOURS["rear"], "size": 9},
                               "hovertemplate": "rear contact now<br>X %{x:.3f} m<br>Y %{y:.3f} m"
                                                "<extra></extra>"},
                     [{"x": _typed(x[[row]]), "y": _typed(y[[row]])} for row in self.rows])
            if self.fell:
                self.add(common | {"mode": "markers+text", "name": "fall", "x": _typed(x[-1:]),
                                   "y": _typed(y[-1:]), "text": [f"fell at t = {result.fall_time:.3f} s"],
                                   "textposition": "top center",
                                   "marker": {"color": _COLOURS["fall"], "size": 12, "symbol": "x"},
                                   "hovertemplate": f"fell at t = {result.fall_time:.6f} s<extra></extra>"})
        grid = {"showgrid": True, "gridcolor": "#eee", "zeroline": False}
        self.layout["xaxis"] = {"domain": [0.06, 0.48], "anchor": "y", "title": {"text": "X [m]"}, **grid}
        self.layout["yaxis"] = {"domain": [0.05, top], "anchor": "x", "title": {"text": "Y [m] (left)"},
                                "scaleanchor": "x", "scaleratio": 1, **grid}
        self.layout["legend2"] = {"x": 0.48, "xanchor": "right", "y": top, "yanchor": "top",
                                  "bgcolor": "rgba(255,255,255,0.7)", "font": {"size": 10}}

    # the time histories
    def histories(self) -> None:
        """One panel per quantity, with its unit, a cursor at the frame's time and the fall marked."""
        gap, bottom = 0.025, 0.05
        size = (1.0 - bottom - gap * (len(_PANELS) - 1)) / len(_PANELS)
        for i, (quantity, unit, curves) in enumerate(_PANELS):
            xa, ya = f"x{i + 2}", f"y{i + 2}"
            top = 1.0 - i * (size + gap)
            shown = self.units.get(curves[0][0]) or Shown(unit)
            self._panel(i, (quantity, shown), curves, (xa, ya, f"legend{i + 3}"), (top - size, top))

    def _panel(self, i: int, quantity: tuple[str, Shown], curves: list[tuple[str, str, str]],
               names: tuple[str, str, str], domain: tuple[float, float]) -> None:
        xa, ya, legend = names
        t, rows_2d = self.t, self.rows_2d
        last = i == len(_PANELS) - 1
        self.layout[f"xaxis{xa[1:]}"] = {"domain": list(HISTORIES), "anchor": ya, "showgrid": True,
                                         "gridcolor": "#eee", "ticksuffix": "" if last else " s",
                                         "title": {"text": "time [s]" if last else ""}}
        if i:  # zoom one, zoom all
            self.layout[f"xaxis{xa[1:]}"]["matches"] = "x2"
        self.layout[f"yaxis{ya[1:]}"] = {"domain": list(domain), "anchor": xa, "showgrid": True,
                                         "gridcolor": "#eee", "zerolinecolor": "#ccc",
                                         "title": {"text": f"{quantity[0]} [{quantity[1].unit}]",
                                                   "font": {"size": 11}}}
        self.layout[legend] = {"x": HISTORIES[1] + 0.005, "xanchor": "left", "y": domain[1], "yanchor": "top",
                               "font": {"size": 10}, "bgcolor": "rgba(0,0,0,0)", "itemwidth": 30}  # beside it
        if self.fell:
            fall = self.result.fall_time
            self.layout["shapes"].append({"type": "line", "xref": xa, "yref": f"{ya} domain", "x0": fall,
                                          "x1": fall, "y0": 0, "y1": 1,
                                          "line": {"color": _COLOURS["fall"], "dash": "dot", "width": 2}})
            if i == 0:
                self.layout["annotations"].append({
                    "text": f"fell at t = {fall:.3f} s", "xref": xa, "yref": f"{ya} domain", "x": fall,
                    "y": 0.0, "xanchor": "right", "yanchor": "bottom", "showarrow": False,
                    "font": {"color": _COLOURS["fall"]}})
        shown = quantity[1]
        unit = shown.unit
        values = []
        for column, name, colour in curves:
            series = _column(self.result, column)
            if series is None:
                continue
            series = shown(series)
            values.append(series)
            self.add({"type": "scatter", "mode": "lines", "name": name, "xaxis": xa, "yaxis": ya,
                      "legend": legend, "x": _typed(t[rows_2d]), "y": _typed(series[rows_2d]),
                      "line": {"color": colour, "width": 1.5,
                               "dash": "dash" if "reference" in name else "solid"},
                      "hovertemplate": f"{name} %{{y:.4g}} {unit}<br>t = %{{x:.3f}} s<extra></extra>"})
        if not values:  # the panel stays, empty (a trace without points keeps its axes drawn)
            self.add({"type": "scatter", "mode": "none", "xaxis": xa, "yaxis": ya, "showlegend": False,
                      "hoverinfo": "skip", "x": _typed(t[[0, -1]]), "y": _typed([np.nan, np.nan])})
            self.layout[f"yaxis{ya[1:]}"]["range"] = [-1.0, 1.0]
            self.layout["annotations"].append({"text": "not in this run", "xref": f"{xa} domain",
                                               "yref": f"{ya} domain", "x": 0.5, "y": 0.5, "showarrow": False,
                                               "font": {"color": "grey"}})
            return
        finite = np.concatenate(values)
        finite = finite[np.isfinite(finite)]
        lo, hi = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
        pad = 0.05 * (hi - lo) if hi > lo else 0.5
        self.add({"type": "scatter", "mode": "lines", "name": "now", "xaxis": xa, "yaxis": ya,
                  "showlegend": False, "hoverinfo": "skip", "x": _typed([t[self.rows[0]]] * 2),
                  "y": _typed([lo - pad, hi + pad]),
                  "line": {"color": "#888", "width": 1}},
                 [{"x": _typed([t[row]] * 2)} for row in self.rows])

    # the slider, play and pause
    def controls(self, has_3d: bool) -> None:
        """A slider over the frames, play and pause; the frames; a note of how many and how fast."""
        t, rows = self.t, self.rows
        spacing = float(np.median(np.diff(t[rows]))) if len(rows) > 1 else FRAME_INTERVAL
        duration_ms = round(1000 * min(max(spacing, FRAME_INTERVAL), 0.1))
        still = {"mode": "immediate", "frame": {"duration": 0, "redraw": True}, "transition": {"duration": 0}}
        self.layout["sliders"] = [{
            "active": 0, "x": 0.12, "len": 0.38, "y": 0.385 if has_3d else -0.02, "yanchor": "top",
            "pad": {"t": 0, "b": 0}, "ticklen": 0, "minorticklen": 0, "font": {"color": "rgba(0,0,0,0)"},
            "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"size": 12, "color": "#222"}},
            "steps": [{"method": "animate", "label": f"{t[row]:.3f}", "args": [[str(k)], still]}
                      for k, row in enumerate(rows)],
        }]
        play = {"mode": "immediate", "fromcurrent": True, "frame": {"duration": duration_ms, "redraw": True},
                "transition": {"duration": 0}}
        pause = {"mode": "immediate", "frame": {"duration": 0, "redraw": False},
                 "transition": {"duration": 0}}
        self.layout["updatemenus"] = [{
            "type": "buttons", "direction": "down", "x": 0.0, "xanchor": "left",
            "y": 0.395 if has_3d else -0.01, "yanchor": "top", "showactive": False, "pad": {"r": 0, "t": 0},
            # "skip": the page's glue (BUTTONS) makes the animate call, and catches what plotly's own
            # call leaves uncaught: the promise of an animation that pause interrupts
            "buttons": [{"label": "\u25b6 play", "method": "skip", "args": [None, play]},
                        {"label": "\u275a\u275a pause", "method": "skip", "args": [[None], pause]}],
        }]
        shown = (f" of the {len(t)} recorded points (decimated: one every {spacing:.3g} s)"
                 if len(rows) < len(t) else " (every recorded point)")
        note = f"{len(rows)} frames{shown}; play shows {1000 * spacing / duration_ms:.3g}\u00d7 real time"
        if len(self.rows_2d) < len(t):
            note += f"; the time histories show {len(self.rows_2d)} of the {len(t)} points"
        self.notes.insert(0, note)

    def done(self) -> dict[str, Any]:
        """The figure as plotly takes it."""
        frames = [{"name": str(k), "data": self.per_frame[k], "traces": self.moving,
                   "layout": self.frame_layout[k]} for k in range(len(self.rows))]
        return {"data": self.data, "layout": self.layout, "frames": frames}


def figure(result: RunResult, params: Any, *, max_frames: int = MAX_FRAMES,
           height_px: int = 980,
           units: Mapping[str, Shown] | None = None) -> tuple[dict[str, Any], list[str]]:
    """The page's plotly figure (a plain dict) and the notes for the header (frames, what is not drawn).

    Parameters
    ----------
    result : RunResult
        The run (at least one recorded point).
    params : bicycle.BenchmarkParameters or None
        The run's bicycle (None: no bicycle drawn).
    max_frames : int
        Frames of the 3D view, at most.
    height_px : int
        The figure's height in pixels.
    units : mapping, optional
        ``component.variable`` -> how the time histories show it (:func:`cosim.pictures.units.shown_units`:
        angles in deg; None: as recorded).
    """
    rows = frame_rows(result.t, max_frames)
    fig = _Figure(result, rows, height_px, units)
    pose = _pose(result, rows, params) if params is not None else None
    if pose is None:
        fig.notes.append("the run did not record the bicycle's pose (bicycle.x, y, yaw, roll, steer), or "
                         "its parameters are unknown: no 3D view")
    else:
        fig.bicycle(params, pose)
    fig.path(0.32 if pose is not None else 1.0)
    fig.histories()
    fig.controls(pose is not None)
    return fig.done(), fig.notes


# -- the page ---------------------------------------------------------------------------------------------
_CSS = """body{font-family:sans-serif;margin:0.6em 1em;color:#222}
h1{font-size:1.25em;margin:0.2em 0}
table.run{border-collapse:collapse;font-size:0.85em;margin:0.3em 0 0.4em}
table.run th{text-align:left;padding:0.1em 1em 0.1em 0;vertical-align:top;color:#555;font-weight:normal}
table.run td{padding:0.1em 0}
.status-fell{color:#c0392b;font-weight:bold}
.status-completed{color:#1e7b34;font-weight:bold}
.status-other{color:#a35b00;font-weight:bold}
ul.notes{font-size:0.8em;color:#555;margin:0.2em 0;padding-left:1.2em}"""


def _header_html(result: RunResult, header: PageHeader, notes: list[str]) -> str:
    status = _status(result)
    css = ("status-fell" if result.fell else "status-completed" if result.status == "completed"
           else "status-other")
    rows = [("status", f'<span class="{css}">{html_text(status)}</span>'),
            ("parameter set", html_text(header.parameter_set or "the system's")),
            ("overrides", "<br>".join(html_text(o) for o in header.overrides) or "none"),
            ("run", html_text(", ".join([f"{result.algorithm}", f"step {result.step:g} s",
                                         *header.options]))),
            ("wall time", f"{result.wall_time:.2f} s")]
    title = html_text(header.scenario) + (f": {html_text(header.description)}" if header.description
                                          else "")
    table = "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows)
    items = "".join(f"<li>{html_text(n)}</li>" for n in notes)
    return f'<h1>{title}</h1>\n<table class="run">{table}</table>\n<ul class="notes">{items}</ul>'


def page_html(result: RunResult, params: Any, header: PageHeader, *, max_frames: int = MAX_FRAMES,
              plotlyjs: str | bool = True, units: Mapping[str, Shown] | None = None) -> str:
    """The whole page as text.

    ``plotlyjs``: True puts plotly.js into the page (self-contained); a file name
    (``"plotly.min.js"``) refers to a copy beside the page instead (a sweep's
    pages share one).  ``units``: as for :func:`figure`.
    """
    import plotly.io as pio

    fig, notes = figure(result, params, max_frames=max_frames, units=units)
    include: str | bool = plotlyjs if plotlyjs is True else "directory"
    div = pio.to_html(fig, include_plotlyjs=include, full_html=False, auto_play=False, validate=False,
                      div_id=DIV_ID, post_script=BUTTONS, default_height=f"{fig['layout']['height']}px",
                      config={"displaylogo": False, "responsive": True})
    if isinstance(plotlyjs, str) and plotlyjs != "plotly.min.js":
        div = div.replace('src="plotly.min.js"', f'src="{link(plotlyjs)}"')
    title = html_text(f"{header.scenario}: {_status(result)}")
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{title}</title>\n'
            f"<style>{_CSS}</style>\n</head>\n<body>\n{_header_html(result, header, notes)}\n{div}\n"
            "</body>\n</html>\n")


def write_page(result: RunResult, path: Path, params: Any, header: PageHeader, *,
               max_frames: int = MAX_FRAMES, plotlyjs: str | bool = True,
               units: Mapping[str, Shown] | None = None) -> Path:
    """Write the run's page (:func:`page_html`), whole or not at all; returns ``path``."""
    return write_text_whole(Path(path), page_html(result, params, header, max_frames=max_frames,
                                                  plotlyjs=plotlyjs, units=units))
