"""Reading a run's page (cosim.pictures.ride_page) back: its figure, each frame's traces, what the drawing shows.

Shared by tests/test_pictures_ride_page.py (the page's data) and tests/test_pictures_ride_page_browser.py
(what Chromium holds after the slider moved).  The drawn roll is computed from the drawn points alone (the rear wheel's
circle, its hub and the rear contact), never from numbers the page's code wrote for the purpose.
"""

from __future__ import annotations

import base64
import json
import re

import numpy as np


def decode(value):
    """A plotly array (a list, or a typed array {dtype, bdata}) as a numpy array of floats."""
    if isinstance(value, dict) and "bdata" in value:
        assert value["dtype"] == "f8", value["dtype"]
        return np.frombuffer(base64.b64decode(value["bdata"]), dtype="<f8")
    return np.array([np.nan if v is None else v for v in value], dtype=float)


def figure(page: str) -> dict:
    """The figure of a page written by plotly's to_html: data, layout, config and frames."""
    decoder = json.JSONDecoder()
    start = re.search(r"Plotly\.newPlot\(\s*\"ride\",\s*", page).end()
    data, end = decoder.raw_decode(page, start)
    start = re.compile(r"\s*,\s*").match(page, end).end()
    layout, end = decoder.raw_decode(page, start)
    start = re.search(r"Plotly\.addFrames\('ride',\s*", page).end()
    frames, _ = decoder.raw_decode(page, start)
    return {"data": data, "layout": layout, "frames": frames}


def frame_traces(fig: dict, k: int) -> dict[str, dict]:
    """The traces of frame ``k`` by name (the figure's traces with the frame's updates), arrays decoded."""
    traces = [dict(trace) for trace in fig["data"]]
    frame = fig["frames"][k]
    for index, update in zip(frame["traces"], frame["data"]):
        traces[index].update(update)
    named = {}
    for trace in traces:
        if trace.get("type") == "scatter3d":
            named[trace["name"]] = {axis: decode(trace[axis]) for axis in "xyz"}
    return named


def points(trace: dict) -> np.ndarray:
    """(n, 3) points of a 3D trace (gaps included, as NaN rows)."""
    return np.stack([trace["x"], trace["y"], trace["z"]], axis=1)


def rear_wheel(traces: dict) -> tuple[np.ndarray, np.ndarray]:
    """The drawn rear wheel: its rim points and its hub (the spoke's first point, after the rim's gap)."""
    wheel = points(traces["rear wheel"])
    gap = np.flatnonzero(np.isnan(wheel[:, 0]))
    rim = wheel[: gap[0]] if len(gap) else wheel
    hub = wheel[gap[0] + 1] if len(gap) else rim.mean(axis=0)
    return rim, hub


def drawn_roll(traces: dict) -> float:
    """The roll the drawing shows: the rear wheel's lean, from its circle, its hub and the rear contact.

    The wheel's plane has the normal n (the axle); the heading is the horizontal direction in the
    plane, n x Z, taken towards the front contact; roll is the angle from the vertical to the
    contact-to-hub line, positive leaning left (to the heading's left).
    """
    rim, hub = rear_wheel(traces)
    contacts = points(traces["contacts"])
    rear, front = contacts[0], contacts[1]
    quarter = len(rim) // 4
    axle = np.cross(rim[0] - hub, rim[quarter] - hub)
    heading = np.cross(axle, [0.0, 0.0, 1.0])
    heading /= np.linalg.norm(heading)
    if np.dot(heading, front - rear) < 0:
        heading = -heading
    left = np.cross([0.0, 0.0, 1.0], heading)
    up = hub - rear
    return float(np.arctan2(np.dot(up, left), up[2]))
