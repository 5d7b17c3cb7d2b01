"""Pictures of a run: time histories, a top view of the path, an animated GIF.

Everything is drawn from the recorded FMU outputs (``bicycle.*``,
``rider.*``), so it works for any run of the system.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .results import write_whole

if TYPE_CHECKING:
    import matplotlib.pyplot as plt

    from .master import RunResult

__all__ = ["Stopped", "animate", "plot_path", "plot_time_histories"]


class Stopped(Exception):  # noqa: N818 - not an error: a stop was asked for
    """Drawing stopped at a stop request (the picture in progress is not written)."""


def pyplot() -> Any:
    """The pyplot module of matplotlib on the Agg backend, imported when the first picture is drawn.

    (Importing matplotlib takes about a second; a run that stops at bad input never draws.)  The
    pictures are always drawn on Agg, so a ``MPLBACKEND`` of the user's environment (even one
    matplotlib refuses) does not apply.
    """
    if "matplotlib" not in sys.modules:
        os.environ["MPLBACKEND"] = "Agg"
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# What the last pictures drawn look like, by file name: their size and axes (see ``describe``).
DRAWN: dict[str, dict[str, Any]] = {}


def describe(fig: Any, dpi: float) -> dict[str, Any]:
    """A figure's size in pixels and its axes (title, labels, limits to 2 significant digits)."""
    def rounded(limits: tuple[float, float]) -> list[float]:
        return [float(f"{v:.2g}") for v in limits]
    width, height = fig.get_size_inches() * dpi
    return {"size": [round(width), round(height)],
            "axes": [{"title": ax.get_title(), "xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(),
                      "xlim": rounded(ax.get_xlim()), "ylim": rounded(ax.get_ylim())} for ax in fig.axes]}


def save(fig: Any, path: Path, dpi: float) -> Path:
    """Save a figure as PNG, whole or not at all (:func:`cosim.results.write_whole`); note it in ``DRAWN``."""
    write_whole(Path(path), lambda temporary: fig.savefig(temporary, dpi=dpi, format="png"))
    DRAWN[Path(path).name] = describe(fig, dpi)
    return path


def _get(result: RunResult, column: str) -> np.ndarray | None:
    return result.series(column) if column in result.columns else None


def _mark_fall(ax: plt.Axes, result: RunResult) -> None:
    if result.fell and result.fall_time is not None:
        ax.axvline(result.fall_time, color="tab:red", linestyle=":", label="fall")


TITLE_LENGTH = 100  # characters of a plot title; a scenario's description may be any length


def _title(text: str) -> str:
    """One line of at most TITLE_LENGTH characters."""
    line = " ".join(text.split())
    return line if len(line) <= TITLE_LENGTH else line[:TITLE_LENGTH - 1] + "\u2026"


def plot_time_histories(result: RunResult, path: Path, title: str = "") -> Path:
    """Roll, steer, speed and torques against time; returns ``path``."""
    t = result.t
    panels = [
        ("roll [rad]", [("bicycle.roll", "roll"), ("rider.rollReference", "roll reference")]),
        ("steer [rad]", [("bicycle.steer", "steer")]),
        ("speed [m/s]", [("bicycle.speed", "speed")]),
        ("torque [N m]", [("rider.steerTorque", "steer torque"), ("rider.driveTorque", "drive torque")]),
    ]
    plt = pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 9), sharex=True)
    for ax, (label, curves) in zip(axes, panels):
        drawn = False
        for column, name in curves:
            y = _get(result, column)
            if y is not None:
                ax.plot(t, y, label=name, linestyle="--" if "reference" in name else "-")
                drawn = True
        if not drawn:
            ax.text(0.5, 0.5, "not in this run", transform=ax.transAxes, ha="center", color="grey")
        _mark_fall(ax, result)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if drawn:
            ax.legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(_title(title or result.name))
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.06, top=0.94, hspace=0.12)  # tight_layout's, fixed
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path, dpi=110)
    plt.close(fig)
    return path


def plot_path(result: RunResult, path: Path, title: str = "") -> Path:
    """Top view: rear and front contact tracks and the rider's reference path."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 6))
    ref_x, ref_y = _get(result, "rider.pathX"), _get(result, "rider.pathY")
    if ref_x is not None and ref_y is not None:
        ax.plot(ref_x, ref_y, color="grey", linestyle="--", linewidth=2, label="reference path")
    x, y = _get(result, "bicycle.x"), _get(result, "bicycle.y")
    if x is not None and y is not None:
        ax.plot(x, y, color="tab:blue", label="rear contact")
        ax.plot(x[-1], y[-1], "o", color="tab:red" if result.fell else "tab:blue")
    fx, fy = _get(result, "bicycle.frontContactX"), _get(result, "bicycle.frontContactY")
    if fx is not None and fy is not None:
        ax.plot(fx, fy, color="tab:orange", linewidth=0.8, label="front contact")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m] (left)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")  # "best" searches every place: a third of the drawing
    ax.set_title(_title(title or f"{result.name}: top view"))
    fig.tight_layout()  # (the limits of an equal aspect follow the axes' box: the README's picture)
    path.parent.mkdir(parents=True, exist_ok=True)
    save(fig, path, dpi=110)
    plt.close(fig)
    return path


def animate(result: RunResult, path: Path, fps: int = 15, max_frames: int = 240,
            stop: Callable[[], Any] | None = None) -> Path:
    """Animated GIF: the bicycle seen from behind (lean, steer) and from above.

    ``stop`` is asked after each frame: a true answer ends the drawing
    (:class:`Stopped`), and no GIF is written.
    """
    t = result.t
    roll, steer = _get(result, "bicycle.roll"), _get(result, "bicycle.steer")
    x, y = _get(result, "bicycle.x"), _get(result, "bicycle.y")
    fx, fy = _get(result, "bicycle.frontContactX"), _get(result, "bicycle.frontContactY")
    if roll is None or steer is None or x is None or y is None or fx is None or fy is None:
        msg = "the run did not record the bicycle's pose"
        raise ValueError(msg)
    duration = max(t[-1] - t[0], 1e-9)
    n = int(min(max_frames, max(2, duration * fps)))
    frames = np.searchsorted(t, np.linspace(t[0], t[-1], n))
    frames = np.clip(frames, 0, len(t) - 1)

    plt = pyplot()
    fig, (back, top) = plt.subplots(1, 2, figsize=(9, 4.5), dpi=100)
    height = 1.1  # m, drawn height of the rider's shoulders above the contact line
    back.set_xlim(-1.2, 1.2)
    back.set_ylim(-0.05, 1.35)
    back.set_aspect("equal")
    back.axhline(0.0, color="k", linewidth=1)
    back.set_title("from behind")
    back.set_xticks([])
    (frame_line,) = back.plot([], [], color="tab:blue", linewidth=4)
    (bar_line,) = back.plot([], [], color="tab:orange", linewidth=3)
    label = back.text(-1.1, 1.25, "", fontsize=9)
    top.plot(x, y, color="lightgrey")
    ref_x, ref_y = _get(result, "rider.pathX"), _get(result, "rider.pathY")
    if ref_x is not None and ref_y is not None:
        top.plot(ref_x, ref_y, color="grey", linestyle="--")
    span = max(np.ptp(x), np.ptp(y), 2.0)
    top.set_xlim(x.min() - 0.1 * span, x.min() + 1.1 * span)
    top.set_ylim(y.min() - 0.6 * span, y.min() + 0.6 * span)
    top.set_aspect("equal", adjustable="box")
    top.set_title("from above")
    (body,) = top.plot([], [], color="tab:blue", linewidth=3)
    (trace,) = top.plot([], [], color="tab:blue", linewidth=1)

    def draw(i: int) -> tuple:
        k = frames[i]
        # from behind: the viewer looks forward, so leaning left (positive roll) goes to the left
        top_x, top_y = -height * math.sin(roll[k]), height * math.cos(roll[k])
        frame_line.set_data([0.0, top_x], [0.0, top_y])
        half = 0.3 * math.cos(steer[k])
        bar_line.set_data([top_x - half * math.cos(roll[k]), top_x + half * math.cos(roll[k])],
                          [top_y - half * math.sin(roll[k]), top_y + half * math.sin(roll[k])])
        label.set_text(f"t = {t[k]:5.2f} s   roll {math.degrees(roll[k]):+5.1f} deg   "
                       f"steer {math.degrees(steer[k]):+5.1f} deg")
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
            artist.axes.draw_artist(artist)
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
        write_whole(Path(path), lambda temporary: images[0].save(
            temporary, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps),
            loop=0, optimize=False))
        DRAWN[Path(path).name] = {**describe(fig, fig.dpi), "frames": n}
    finally:
        plt.close(fig)
    return path


# -- the pictures drawn by a process of their own --------------------------------------------------------
_DRAW = {"time_histories": plot_time_histories, "top_view": plot_path}


class _Recorded:
    """What the pictures read of a :class:`~cosim.master.RunResult` (the painter imports no master)."""

    def __init__(self, name: str, times: list[float], columns: list[str], values: np.ndarray, fell: bool,
                 fall_time: float | None) -> None:
        self.name, self.times, self.columns, self.values = name, times, columns, values
        self.fell, self.fall_time = fell, fall_time

    @property
    def t(self) -> np.ndarray:
        return np.array(self.times, dtype=float)

    def series(self, column: str) -> np.ndarray:
        return np.array(self.values[:, self.columns.index(column)], dtype=float)


def _paint(conn: Any) -> None:
    """The painter's process: import matplotlib, then draw what comes (all but the last picture in forks).

    Signals are the run's to answer (the run kills this process's group to stop the drawing).  Each
    picture is written whole (``write_whole``) and reported as ``("done", key, path, described)``, a
    failure as ``("failed", key, kind, text)``; ``("end",)`` when every picture is done.
    """
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # the run's to answer: it kills this group
        signal.signal(sig, signal.SIG_IGN)
    plt = pyplot()
    warm, ax = plt.subplots(figsize=(2, 2))  # the fonts and the first drawing's costs, while the run steps
    ax.plot([0.0, 1.0], [0.0, 1.0], label="warm")
    ax.legend()
    warm.canvas.draw()
    plt.close(warm)
    try:
        times, values, columns, name, fell, fall_time, jobs = conn.recv()
    except (EOFError, OSError):
        os._exit(0)
    result = _Recorded(name, times, columns, values, fell, fall_time)
    children = []

    def one(key: str, path: Path, title: str) -> None:
        try:
            _DRAW[key](result, path, title)
            conn.send(("done", key, str(path), DRAWN[path.name]))
        except Exception as err:  # noqa: BLE001 - told to the run, which raises it there
            conn.send(("failed", key, type(err).__name__, str(err)))

    for i, (key, path, title) in enumerate(jobs):
        if i < len(jobs) - 1 and (pid := os.fork()) == 0:  # a child draws this one beside the others
            one(key, path, title)
            os._exit(0)
        elif i < len(jobs) - 1:
            children.append(pid)
        else:
            one(key, path, title)
    for pid in children:
        os.waitpid(pid, 0)
    conn.send(("end",))
    os._exit(0)
