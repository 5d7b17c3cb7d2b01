"""Pictures of a run: time histories, a top view of the path, an animated GIF.

Everything is drawn from the recorded FMU outputs (``bicycle.*``,
``rider.*``), so it works for any run of the system.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.results.files import write_whole

from .caption import DESCRIPTION_LINES, Caption, wrap
from .roles import roles as find_roles
from .units import Shown

# matplotlib (about a second) and PIL are imported when the first picture is drawn (start-up time: pyplot)

if TYPE_CHECKING:
    import matplotlib.pyplot as plt

    from cosim.engine.result import RunResult

__all__ = ["DRAWN", "PICTURES", "Recorded", "Stopped", "animate", "plot_path", "plot_time_histories"]


class Stopped(Exception):  # noqa: N818 - not an error: a stop was asked for
    """Drawing stopped at a stop request (the picture in progress is not written)."""


def pyplot() -> Any:
    """The pyplot module of matplotlib on the Agg backend, imported when the first picture is drawn.

    (Importing matplotlib takes about a second; a run that stops at bad input never draws.)  The
    pictures are always drawn on Agg, so a ``MPLBACKEND`` of the user's environment (even one
    matplotlib refuses) does not apply.  Every text of every picture (titles, labels, legends, ticks)
    is drawn as given: matplotlib's mathtext (``$...$``) and TeX are off (a description with ``$$``
    would otherwise stop the drawing), whatever the user's matplotlibrc says.
    """
    if "matplotlib" not in sys.modules:
        os.environ["MPLBACKEND"] = "Agg"
    import matplotlib as mpl

    mpl.use("Agg")
    mpl.rcParams["text.parse_math"] = False
    mpl.rcParams["text.usetex"] = False
    import matplotlib.pyplot as plt

    return plt


# What the last pictures drawn look like, by file name: their size and axes (see ``describe``).
DRAWN: dict[str, dict[str, Any]] = {}


def describe(fig: Any, dpi: float) -> dict[str, Any]:
    """A figure's size in pixels, its title and its axes (title, labels, limits to 2 significant digits)."""
    def rounded(limits: tuple[float, float]) -> list[float]:
        return [float(f"{v:.2g}") for v in limits]
    width, height = fig.get_size_inches() * dpi
    return {"size": [round(width), round(height)], "title": fig.get_suptitle(),
            "axes": [{"title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
                      "xlim": rounded(ax.get_xlim()), "ylim": rounded(ax.get_ylim())} for ax in fig.axes]}


def save(fig: Any, path: Path, dpi: float) -> Path:
    """Save a figure as PNG, whole or not at all (``results.files.write_whole``); note it in ``DRAWN``."""
    write_whole(Path(path), lambda file: fig.savefig(file, dpi=dpi, format="png"))
    DRAWN[Path(path).name] = describe(fig, dpi)
    return path


def _get(result: RunResult, column: str | None) -> np.ndarray | None:
    return result.series(column) if column is not None and column in result.columns else None


def _mark_fall(ax: plt.Axes, result: RunResult) -> None:
    if result.fell and result.fall_time is not None:
        ax.axvline(result.fall_time, color="tab:red", linestyle=":", label="fall")


TITLE_SIZE = 10.0  # points, of a picture's title


def _title(title: str | Caption, width_inches: float, size: float = TITLE_SIZE) -> str:
    """A title wrapped to a picture ``width_inches`` wide at ``size`` points: every word kept.

    A :class:`~cosim.pictures.caption.Caption` gives the scenario and its description, then what ran (speed,
    parameter set, values set).  A character of DejaVu Sans is at most about 0.62 of the size wide
    on average over a line of text; the lines are made to fit at that.
    """
    width = max(20, int(width_inches * 72 / (0.62 * size)))
    return title.wrapped(width) if isinstance(title, Caption) else wrap(title, width, DESCRIPTION_LINES)


def _lines(text: str) -> int:
    return text.count("\n") + 1


def _shown(units: Mapping[str, Shown] | None, column: str | None, default: str) -> Shown:
    """How a column is drawn (:mod:`cosim.pictures.units`: an angle in deg), else in ``default``."""
    found = (units or {}).get(column or "")
    return found if found is not None else Shown(default.replace(".", " "))


LEGEND_ROW = 0.26  # in, above a panel: its legend, outside the data


def plot_time_histories(result: RunResult, path: Path, title: str | Caption = "",
                        roles: dict[str, str] | None = None,
                        units: Mapping[str, Shown] | None = None) -> Path:
    """Roll, steer, speed and torques against time; returns ``path``.

    ``roles``: the columns of the controller's outputs (:func:`cosim.pictures.roles.roles`; None: found by
    their names among the recorded columns); ``units``: ``component.variable`` -> how it is drawn
    (:func:`cosim.pictures.units.shown_units`: angles in deg; None: rad and SI units, as recorded).
    Each panel's legend is above it, right, outside the data.
    """
    t = result.t
    roles = roles if roles is not None else find_roles(result.columns)
    steer, drive = roles.get("steer_torque"), roles.get("drive_torque")
    reference = roles.get("roll_reference")
    panels = [
        ("roll", _shown(units, "bicycle.roll", "rad"),
         [("bicycle.roll", "roll"), (reference, "roll reference")]),
        ("steer", _shown(units, "bicycle.steer", "rad"), [("bicycle.steer", "steer")]),
        ("speed", _shown(units, "bicycle.speed", "m/s"), [("bicycle.speed", "speed")]),
        ("torque", _shown(units, steer or drive, "N.m"),
         [(steer, f"steer torque ({steer})"), (drive, f"drive torque ({drive})")]),
    ]
    plt = pyplot()
    width, height = 8.0, 9.0
    fig, axes = plt.subplots(len(panels), 1, figsize=(width, height), sharex=True)
    for ax, (quantity, shown, curves) in zip(axes, panels):
        drawn = False
        for column, name in curves:
            y = _get(result, column)
            if y is not None:
                own = _shown(units, column, shown.unit)  # a curve in its own unit, if it is the panel's
                ax.plot(t, own(y) if own.unit == shown.unit else shown(y), label=name,
                        linestyle="--" if "reference" in name else "-")
                drawn = True
        if not drawn:
            ax.text(0.5, 0.5, "not in this run", transform=ax.transAxes, ha="center", color="grey")
        _mark_fall(ax, result)
        ax.set_ylabel(f"{quantity} [{shown.unit}]")
        ax.grid(alpha=0.3)
        if drawn:  # above the panel, right: it hides no curve
            ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=3, fontsize="small", frameon=False,
                      borderaxespad=0.1, handlelength=1.8, columnspacing=1.2)
    axes[-1].set_xlabel("time [s]")
    text = _title(title or result.name, width)
    # the title's lines above the panels: fixed margins, the top one made for the title and a legend row
    top = 1.0 - (0.12 + _lines(text) * TITLE_SIZE * 1.3 / 72 + LEGEND_ROW) / height
    fig.suptitle(text, fontsize=TITLE_SIZE, y=1.0 - 0.06 / height, va="top")
    panel = (top - 0.06) * height / len(panels)  # in, a panel and its share of the gaps
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.06, top=top, hspace=LEGEND_ROW / (panel - LEGEND_ROW))
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path, dpi=110)
    plt.close(fig)
    return path


def _frame(xs: list[np.ndarray], ys: list[np.ndarray], aspect: float | None = None
           ) -> tuple[tuple[float, float], tuple[float, float]]:
    """Limits that hold every point with a margin (and have ``aspect``, height / width, at equal scales)."""
    x = np.concatenate([v[np.isfinite(v)] for v in xs]) if xs else np.zeros(1)
    y = np.concatenate([v[np.isfinite(v)] for v in ys]) if ys else np.zeros(1)
    x, y = (x, y) if len(x) and len(y) else (np.zeros(1), np.zeros(1))
    margin = 0.05 * max(np.ptp(x), np.ptp(y)) + 0.5  # m
    x0, x1 = x.min() - margin, x.max() + margin
    y0, y1 = y.min() - margin, y.max() + margin
    if aspect is None:
        return (x0, x1), (y0, y1)
    if (y1 - y0) < aspect * (x1 - x0):  # widen the short side about its middle
        mid, half = (y0 + y1) / 2, aspect * (x1 - x0) / 2
        y0, y1 = mid - half, mid + half
    else:
        mid, half = (x0 + x1) / 2, (y1 - y0) / aspect / 2
        x0, x1 = mid - half, mid + half
    return (x0, x1), (y0, y1)


def plot_path(result: RunResult, path: Path, title: str | Caption = "",
              roles: dict[str, str] | None = None, units: Mapping[str, Shown] | None = None) -> Path:
    """Top view: rear and front contact tracks and the rider's reference path, at equal scales.

    The picture's height follows the path: a lane change 50 m long and 3.5 m wide is a wide, low
    picture (the plot at least 1.6 in high), a fall's curve a squarer one.
    """
    del units  # the top view is in metres
    roles = roles if roles is not None else find_roles(result.columns)
    ref_x, ref_y = _get(result, roles.get("path_x")), _get(result, roles.get("path_y"))
    x, y = _get(result, "bicycle.x"), _get(result, "bicycle.y")
    fx, fy = _get(result, "bicycle.frontContactX"), _get(result, "bicycle.frontContactY")
    pairs = [(a, b) for a, b in ((ref_x, ref_y), (x, y), (fx, fy)) if a is not None and b is not None]
    xs, ys = [a for a, _ in pairs], [b for _, b in pairs]
    width, left, right = 8.0, 0.8, 0.2  # in
    plot_width = width - left - right
    probe_x, probe_y = _frame(xs, ys)  # the data's own extent with margins
    natural = plot_width * (probe_y[1] - probe_y[0]) / (probe_x[1] - probe_x[0])
    plot_height = min(max(natural, 1.6), 5.0)
    xlim, ylim = _frame(xs, ys, plot_height / plot_width)
    text = _title(title or f"{result.name}: top view", width)
    head = 0.15 + _lines(text) * TITLE_SIZE * 1.3 / 72  # in, the title
    foot = 0.95  # in, the x label and the legend below it
    height = math.ceil((head + plot_height + foot) * 110) / 110  # whole pixels (savefig cuts a part)
    plt = pyplot()
    fig = plt.figure(figsize=(width, height))
    ax = fig.add_axes((left / width, foot / height, plot_width / width, plot_height / height))
    if ref_x is not None and ref_y is not None:
        ax.plot(ref_x, ref_y, color="grey", linestyle="--", linewidth=2, label="reference path")
    if x is not None and y is not None:
        ax.plot(x, y, color="tab:blue", label="rear contact")
        colour = "tab:red" if result.fell else "tab:blue"
        end = (f"fell at t = {result.fall_time:.2f} s" if result.fell and result.fall_time is not None
               else f"end, t = {result.t[-1]:.2f} s")
        ax.plot(x[-1], y[-1], "o", color=colour, label=end)
    if fx is not None and fy is not None:
        ax.plot(fx, fy, color="tab:orange", linewidth=0.8, label="front contact")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m] (left)")
    ax.grid(alpha=0.3)
    if pairs:  # below the plot, where it hides nothing ("best" searches every place: slow)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.45 / plot_height), ncol=4, fontsize="small",
                  frameon=False)
    fig.suptitle(text, fontsize=TITLE_SIZE, y=1.0 - 0.08 / height, va="top")
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path, dpi=110)
    plt.close(fig)
    return path


def frame_count(result: RunResult, fps: int = 15, max_frames: int = 240) -> int:
    """How many frames :func:`animate` draws of ``result``."""
    t = result.t
    duration = max(t[-1] - t[0], 1e-9) if len(t) else 0.0
    return int(min(max_frames, max(2, duration * fps)))


def signed(value: float, digits: int = 1) -> str:
    """``value`` with its sign, ``digits`` decimals, and no "-0.0" (a value that rounds to zero is +0.0)."""
    text = f"{value:+.{digits}f}"
    return text.replace("-", "+") if float(text) == 0.0 else text


def animate(result: RunResult, path: Path, fps: int = 15, max_frames: int = 240,
            stop: Callable[[], Any] | None = None, roles: dict[str, str] | None = None,
            title: str | Caption = "") -> Path:
    """Animated GIF: the bicycle seen from behind (lean, steer) and from above.

    ``stop`` is asked after each frame: a true answer ends the drawing
    (:class:`Stopped`), and no GIF is written.  ``roles``: where the
    rider's reference path is (:func:`cosim.pictures.roles.roles`; None: by name).
    ``title``: what ran (a :class:`~cosim.pictures.caption.Caption`), above the
    time, roll and steer of each frame.
    """
    t = result.t
    roll, steer = _get(result, "bicycle.roll"), _get(result, "bicycle.steer")
    x, y = _get(result, "bicycle.x"), _get(result, "bicycle.y")
    fx, fy = _get(result, "bicycle.frontContactX"), _get(result, "bicycle.frontContactY")
    if roll is None or steer is None or x is None or y is None or fx is None or fy is None:
        msg = "the run did not record the bicycle's pose"
        raise ValueError(msg)
    n = frame_count(result, fps, max_frames)
    frames = np.searchsorted(t, np.linspace(t[0], t[-1], n))
    frames = np.clip(frames, 0, len(t) - 1)

    plt = pyplot()
    roles = roles if roles is not None else find_roles(result.columns)
    ref_x, ref_y = _get(result, roles.get("path_x")), _get(result, roles.get("path_y"))
    # the view from behind on the left (3.3 in wide), the view from above on the right, as high as its
    # path at equal scales (at least 1.6 in, at most as high as the other), the time, roll and steer above
    width, size = 9.0, 10
    text = _title(title, width, size - 1) if title else ""
    back_width, bottom = 3.3, 0.6  # in
    head = 0.85 + (_lines(text) * (size - 1) * 1.3 / 72 if text else 0.0)
    back_height = back_width * 1.4 / 2.4  # the view's limits below, at equal scales
    height = math.ceil((bottom + back_height + head) * 100) / 100  # whole pixels
    fig = plt.figure(figsize=(width, height), dpi=100)
    back = fig.add_axes((0.75 / width, bottom / height, back_width / width, back_height / height))
    pairs = [(x, y)] + ([(ref_x, ref_y)] if ref_x is not None and ref_y is not None else [])
    top_left = 0.75 + back_width + 0.85
    top_width = width - top_left - 0.25
    probe_x, probe_y = _frame([a for a, _ in pairs], [b for _, b in pairs])
    natural = top_width * (probe_y[1] - probe_y[0]) / (probe_x[1] - probe_x[0])
    top_height = min(max(natural, 1.6), back_height)
    xlim, ylim = _frame([a for a, _ in pairs], [b for _, b in pairs], top_height / top_width)
    top = fig.add_axes((top_left / width, (bottom + (back_height - top_height) / 2) / height,
                        top_width / width, top_height / height))
    mast = 1.1  # m, drawn height of the rider's shoulders above the contact line
    back.set_xlim(-1.2, 1.2)
    back.set_ylim(-0.05, 1.35)
    back.set_aspect("equal", adjustable="box")
    back.axhline(0.0, color="k", linewidth=1)
    back.set_title("from behind: lean, and steer (the bar)", fontsize=size)
    back.set_xlabel("\u2190 left     lateral [m]     right \u2192", fontsize=size - 1)
    back.set_ylabel("height [m]", fontsize=size - 1)
    (frame_line,) = back.plot([], [], color="tab:blue", linewidth=4)
    (bar_line,) = back.plot([], [], color="tab:orange", linewidth=3)
    if text:
        fig.text(0.5, 1.0 - 0.1 / height, text, fontsize=size - 1, ha="center", va="top")
    label = fig.text(0.5, (bottom + back_height + 0.62) / height, "", fontsize=size + 1, family="monospace",
                     ha="center", va="top")
    top.plot(x, y, color="lightgrey")
    if ref_x is not None and ref_y is not None:
        top.plot(ref_x, ref_y, color="grey", linestyle="--", label="reference path")
    top.set_xlim(*xlim)
    top.set_ylim(*ylim)
    top.set_aspect("equal", adjustable="box")
    top.set_title("from above: rear to front contact", fontsize=size)
    top.set_xlabel("X [m]", fontsize=size - 1)
    top.set_ylabel("Y [m] (left)", fontsize=size - 1)
    for ax in (back, top):
        ax.tick_params(labelsize=size - 2)
    (body,) = top.plot([], [], color="tab:blue", linewidth=3)
    (trace,) = top.plot([], [], color="tab:blue", linewidth=1)

    def draw(i: int) -> tuple:
        k = frames[i]
        # from behind: the viewer looks forward, so leaning left (positive roll) goes to the left
        top_x, top_y = -mast * math.sin(roll[k]), mast * math.cos(roll[k])
        frame_line.set_data([0.0, top_x], [0.0, top_y])
        half = 0.3 * math.cos(steer[k])
        bar_line.set_data([top_x - half * math.cos(roll[k]), top_x + half * math.cos(roll[k])],
                          [top_y - half * math.sin(roll[k]), top_y + half * math.sin(roll[k])])
        label.set_text(f"t = {t[k]:5.2f} s    roll {signed(math.degrees(roll[k])):>5} deg    "
                       f"steer {signed(math.degrees(steer[k])):>5} deg")
        body.set_data([x[k], fx[k]], [y[k], fy[k]])
        trace.set_data(x[: k + 1], y[: k + 1])
        return frame_line, bar_line, label, body, trace

    # Each frame: the figure without the moving artists drawn once, restored, the five artists drawn
    # over it (as an animation blits on screen), the pixels taken in one palette of 255 colours made from
    # three frames, and Pillow writes the GIF. (Matplotlib's FuncAnimation redraws the whole figure for
    # every frame it saves, and Pillow finds a palette for each frame: 27 s for the lane change.)
    from PIL import Image

    for artist in (frame_line, bar_line, label, body, trace):
        artist.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    size = fig.canvas.get_width_height()

    def frame(i: int) -> Any:
        fig.canvas.restore_region(background)
        for artist in draw(i):
            fig.draw_artist(artist)
        pixels = bytes(fig.canvas.buffer_rgba())
        return Image.frombuffer("RGBA", size, pixels, "raw", "RGBA", 0, 1).convert("RGB")

    samples = [frame(i) for i in sorted({0, n // 2, n - 1})]
    mosaic = Image.new("RGB", (size[0], size[1] * len(samples)))
    for j, sample in enumerate(samples):
        mosaic.paste(sample, (0, j * size[1]))
    palette = mosaic.quantize(colors=255)
    images = []
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        for i in range(n):
            images.append(frame(i).quantize(palette=palette, dither=Image.Dither.NONE))
            if stop is not None and stop():
                raise Stopped
        write_whole(Path(path), lambda file: images[0].save(
            file, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps),
            loop=0, optimize=False))
        DRAWN[Path(path).name] = {**describe(fig, fig.dpi), "title": text, "frames": n}
    finally:
        plt.close(fig)
    return path


# -- the pictures drawn by a process of their own (cosim.pictures.painter) --------------------------------
PICTURES = {"time_histories": plot_time_histories, "top_view": plot_path}  # by the painter's keys


class Recorded:
    """What the pictures read of a :class:`~cosim.engine.result.RunResult`, as the painter is sent it."""

    def __init__(self, name: str, times: list[float], columns: list[str], values: np.ndarray, fell: bool,
                 fall_time: float | None) -> None:
        self.name, self.times, self.columns, self.values = name, times, columns, values
        self.fell, self.fall_time = fell, fall_time

    @property
    def t(self) -> np.ndarray:
        """Recorded times."""
        return np.array(self.times, dtype=float)

    def series(self, column: str) -> np.ndarray:
        """One recorded variable over time."""
        return np.array(self.values[:, self.columns.index(column)], dtype=float)
