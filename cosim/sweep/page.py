"""A sweep's page: the map and every case's command and key metrics (``cosim sweep ... --html``).

``<sweep>.html`` (:func:`write_page`), one self-contained plotly page: a header (the sweep, its
scenario, the cases and how they ended, wall time), the map as the PNG draws it (a heat map for two
grid axes, a scatter for random ones, a line for one axis; the linear weave and capsize speeds where
the sweep asks for them), interactive: hovering a case shows its values and metric, clicking it goes
to its row in the list below.  The list gives each case's values, status, key metrics and the command
that runs it alone; with ``--keep-series`` a link to the Parquet part holding the case's series
(``<sweep>/series-<n>.parquet``), and to its own page
(``<sweep>/case-<n>.html``, :func:`cosim.pictures.ride_page.write_page`: the bicycle in 3D, the path and the
time histories; the case pages share one ``plotly.min.js`` in that folder).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from cosim.pictures.page_text import html_text, link, plotly_text
from cosim.results.files import write_text_whole

from .file import Sweep
from .report import numbers, speed_lines

# plotly is imported where the page is written (start-up time: a sweep without --html needs none)

__all__ = ["CASE_FRAMES", "MAX_LISTED", "write_page"]

MAX_LISTED = 5_000  # cases in the page's list, at most (the table has them all)
CASE_FRAMES = 150  # frames of a case's own page, at most (a sweep may have many)
DIV_ID = "sweep"
_METRICS = (("fell", ""), ("fall_time", "s"), ("max_abs_roll", "rad"), ("recovered", ""),
            ("final_lateral_error", "m"), ("settling_time", "s"), ("steer_torque_peak", "N m"))
# The page's only JavaScript besides plotly.js: a click on a case goes to its row (plotly's click event).
CLICK = """document.getElementById('{plot_id}').on('plotly_click', function (event) {
  var point = event.points[0], data = point && point.customdata;
  var c = Array.isArray(data) ? data[0] : data;
  if (c !== undefined && c !== null) { window.location.hash = 'case-' + c; }
});"""
_CSS = """body{font-family:sans-serif;margin:0.6em 1em;color:#222}
h1{font-size:1.25em;margin:0.2em 0}
table{border-collapse:collapse;font-size:0.8em}
table.run th{text-align:left;padding:0.1em 1em 0.1em 0;color:#555;font-weight:normal}
table.cases th,table.cases td{border-bottom:1px solid #ddd;padding:0.15em 0.5em;text-align:right}
table.cases td.command{text-align:left;font-family:monospace;font-size:0.95em}
table.cases tr:target{background:#fff3b0}
.fell{color:#c0392b}"""


def _hover(sweep: Sweep) -> str:
    parts = [f"{plotly_text(axis)} %{{customdata[{i + 1}]}}" for i, axis in enumerate(sweep.axes)]
    return ("case %{customdata[0]}<br>" + "<br>".join(parts) + f"<br>{plotly_text(sweep.metric)} %{{z}}"
            "<extra></extra>")


def _map(sweep: Sweep, rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The map as a plotly figure (a dict), or None (no rows, or more than two axes)."""
    axes = list(sweep.axes)
    if not rows or len(axes) > 2:
        return None
    metric = sweep.metric
    values = numbers(rows, metric)
    cases = [row["case"] for row in rows]
    data: list[dict[str, Any]] = []
    shapes: list[dict[str, Any]] = []
    layout: dict[str, Any] = {"height": 520, "margin": {"l": 70, "r": 20, "t": 40, "b": 60},
                              "title": {"text": plotly_text(sweep.description or sweep.name)},
                              "xaxis": {"title": {"text": plotly_text(axes[0])}}, "hovermode": "closest",
                              "paper_bgcolor": "white", "plot_bgcolor": "white"}
    if len(axes) == 1:
        x = numbers(rows, axes[0])
        data.append({"type": "scatter", "mode": "lines+markers", "name": metric, "x": x.tolist(),
                     "y": values.tolist(), "customdata": cases,
                     "hovertemplate": f"case %{{customdata}}<br>{plotly_text(axes[0])} %{{x}}<br>"
                                      f"{plotly_text(metric)} %{{y}}<extra></extra>"})
        layout["yaxis"] = {"title": {"text": plotly_text(metric)}}
    else:
        x, y = numbers(rows, axes[0]), numbers(rows, axes[1])
        layout["yaxis"] = {"title": {"text": plotly_text(axes[1])}}
        label = "fell (1) or stayed up (0)" if metric == "fell" else metric
        colours = "RdYlGn_r" if metric == "fell" else "Viridis"
        if all(v is not None for v in sweep.axes.values()):
            xs, ys = np.unique(x), np.unique(y)
            grid = np.full((len(ys), len(xs)), math.nan)
            which: list[list[Any]] = [[None] * len(xs) for _ in ys]
            for xi, yi, vi, case in zip(x, y, values, cases):
                i, j = int(np.searchsorted(ys, yi)), int(np.searchsorted(xs, xi))
                grid[i, j] = vi
                which[i][j] = [case, float(xi), float(yi)]
            data.append({"type": "heatmap", "x": xs.tolist(), "y": ys.tolist(),
                         "z": [[None if math.isnan(v) else v for v in line] for line in grid],
                         "customdata": which, "colorscale": colours,
                         "colorbar": {"title": {"text": plotly_text(label)}},
                         "hovertemplate": _hover(sweep)})
        else:
            data.append({"type": "scatter", "mode": "markers", "x": x.tolist(), "y": y.tolist(),
                         "customdata": [[c, float(a), float(b)] for c, a, b in zip(cases, x, y)],
                         "marker": {"color": values.tolist(), "colorscale": colours, "size": 9,
                                    "colorbar": {"title": {"text": plotly_text(label)}}},
                         "hovertemplate": _hover(sweep).replace("%{z}", "%{marker.color}")})
    if sweep.lines:
        vertical = axes[0].endswith("speed_start")
        if vertical or (len(axes) == 2 and axes[1].endswith("speed_start")):
            for (text, speed), dash in zip(speed_lines(), ("dash", "dot")):
                ref = ({"xref": "x", "yref": "y domain", "x0": speed, "x1": speed, "y0": 0, "y1": 1}
                       if vertical else
                       {"xref": "x domain", "yref": "y", "x0": 0, "x1": 1, "y0": speed, "y1": speed})
                shapes.append({"type": "line", **ref, "line": {"color": "black", "dash": dash, "width": 1.5},
                               "label": {"text": text, "font": {"size": 10}}})
    layout["shapes"] = shapes
    return {"data": data, "layout": layout}


def _cell(value: Any, unit: str = "") -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}" + (f" {unit}" if unit else "")
    return html_text(value)


def _list(sweep: Sweep, rows: list[dict[str, Any]], pages: dict[int, str], series: dict[int, str]) -> str:
    """The cases as an HTML table (at most MAX_LISTED rows), each row anchored ``case-<n>``."""
    names = [*sweep.axes, *sweep.ties]
    head = "".join(f"<th>{html_text(n)}</th>" for n in ["case", *names, "status"])
    head += "".join(f"<th>{n}{f' [{u}]' if u else ''}</th>" for n, u in _METRICS) + "<th>command</th>"
    if pages or series:
        head += "<th>series</th>"
    body = []
    for row in rows[:MAX_LISTED]:
        case = row["case"]
        cells = [str(case), *(_cell(row.get(n)) for n in names), _cell(row.get("status"))]
        cells += [_cell(row.get(n)) for n, _ in _METRICS]
        tds = "".join(f"<td>{c}</td>" for c in cells)
        tds += f'<td class="command">{html_text(row.get("command", ""))}</td>'
        if pages or series:
            links = []
            if case in pages:
                links.append(f'<a href="{link(pages[case])}">page</a>')
            if case in series:
                links.append(f'<a href="{link(series[case])}">parquet</a>')
            tds += f"<td>{' '.join(links)}</td>"
        css = ' class="fell"' if row.get("fell") else ""
        body.append(f'<tr id="case-{case}"{css}>{tds}</tr>')
    more = (f"<p>The first {MAX_LISTED} of {len(rows)} cases; the table has them all.</p>"
            if len(rows) > MAX_LISTED else "")
    return f'<table class="cases"><tr>{head}</tr>\n' + "\n".join(body) + "</table>" + more


def write_page(sweep: Sweep, rows: list[dict[str, Any]], path: Path, summary: dict[str, Any],
               pages: dict[int, str] | None = None, series: dict[int, str] | None = None) -> Path:
    """Write the sweep's page, whole or not at all; returns ``path``.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    rows : list of dict
        The cases' rows, in case order.
    path : Path
        The page.
    summary : dict
        The sweep's summary (what ``<sweep>.json`` holds): statuses, wall time, scheduler.
    pages, series : dict, optional
        Case -> the case's own page and the Parquet part holding its series, relative to ``path``'s folder.
    """
    import plotly.io as pio

    fig = _map(sweep, rows)
    if fig is None:
        plot = "<p>No map: " + ("no case finished." if not rows else "more than two axes.") + "</p>"
        script = ""
    else:
        plot = pio.to_html(fig, include_plotlyjs=True, full_html=False, validate=False, div_id=DIV_ID,
                           post_script=CLICK, config={"displaylogo": False, "responsive": True},
                           default_height="520px")
        script = "<p>Hover a case for its values; click it for its row below.</p>"
    statuses = ", ".join(f"{n} {s}" for s, n in sorted(summary.get("statuses", {}).items()))
    facts = [("scenario", html_text(sweep.scenario_ref)),
             ("cases", f"{summary.get('finished', len(rows))} of {summary.get('cases', len(rows))} finished "
                       f"({html_text(statuses or 'none')}); {summary.get('fell', 0)} fell"),
             ("status", html_text(summary.get("status", ""))),
             ("wall time", f"{float(summary.get('wall_time') or 0.0):.1f} s on "
                           f"{html_text(summary.get('scheduler', ''))}")]
    table = "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in facts)
    title = html_text(sweep.name) + (f": {html_text(sweep.description)}" if sweep.description else "")
    text = (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>'
            f"{html_text(sweep.name)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n<h1>{title}</h1>\n"
            f'<table class="run">{table}</table>\n{script}\n{plot}\n<h2>Cases</h2>\n'
            f"{_list(sweep, rows, pages or {}, series or {})}\n</body>\n</html>\n")
    return write_text_whole(Path(path), text)
