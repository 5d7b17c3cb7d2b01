"""What the FMUs carry besides the model: documentation, icon, metadata; and that the build is reproducible.

What is checked:

* ``documentation/index.html`` in each FMU lists every variable of the model
  description, with the same causality, unit and default (start); it loads
  nothing from the network; a headless Chromium renders it (when installed);
* ``model.png`` is a PNG of at least 100 x 100 pixels;
* the model description names author, version (pyproject's), copyright,
  licence, generation tool and time, and ``fmpy info`` shows them;
* two builds from the same sources (``SOURCE_DATE_EPOCH`` fixed) are
  byte-identical, FMUs and system package; the GUID follows the content.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tomllib
import zipfile
from html.parser import HTMLParser
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.util import fmu_info

ROOT = Path(__file__).resolve().parents[1]
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]

pytestmark = pytest.mark.integration


class _Table(HTMLParser):
    """The interface table: variable name -> {cell class: text}."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: dict[str, dict[str, str]] = {}
        self.links: list[str] = []
        self._row: str | None = None
        self._cell: str | None = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("src", "href"):
            if key in attrs:
                self.links.append(attrs[key])
        if tag == "tr" and (attrs.get("id") or "").startswith("var-"):
            self._row = attrs["id"][4:]
            self.rows[self._row] = {}
        elif tag == "td" and self._row is not None:
            self._cell = attrs.get("class", "name")
            self.rows[self._row][self._cell] = ""
            if "data-value" in attrs:
                self.rows[self._row][self._cell + "-exact"] = attrs["data-value"]

    def handle_endtag(self, tag):
        if tag == "td":
            self._cell = None
        elif tag == "tr":
            self._row = None

    def handle_data(self, data):
        if self._row is not None and self._cell is not None:
            self.rows[self._row][self._cell] += data


def _page(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read("documentation/index.html").decode("utf-8")


@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_documentation_table_is_the_model_description(fmus, name):
    fmu = fmus[name]
    md = read_model_description(str(fmu))
    table = _Table()
    table.feed(_page(fmu))
    assert [v.name for v in md.modelVariables] == list(table.rows), "every variable, in order"
    for v in md.modelVariables:
        row = table.rows[v.name]
        assert row["causality"] == v.causality, v.name
        assert row["unit"] == (v.unit or (v.declaredType.unit if v.declaredType else None) or ""), v.name
        for field in ("min", "max", "start"):
            declared = getattr(v, field)
            if v.type == "Boolean" or declared is None:
                assert row[field] == (declared or ""), (v.name, field)
                continue
            assert row[f"{field}-exact"] == declared, (v.name, field)
            assert _shown_value(row[field], float(declared)), (v.name, field, row[field], declared)
        assert row["description"] == (v.description or ""), v.name


def _shown_value(text: str, exact: float) -> bool:
    """Whether a readable cell stands for ``exact``: 6 significant digits, k pi/n, '> 0', '< pi/2'."""
    text = text.strip()
    if text == "> 0":
        return exact == sys.float_info.min
    if text == "< 0":
        return exact == -sys.float_info.min
    open_bound = text[:2] in ("< ", "> ")
    body = text[2:] if open_bound else text
    match = re.fullmatch(r"(-?)(\d*)\u03c0(?:/(\d+))?", body)
    if match:
        value = (-1 if match[1] else 1) * int(match[2] or 1) * math.pi / int(match[3] or 1)
        if not open_bound:
            return exact == value
        toward_zero = math.nextafter(value, 0.0)
        return exact == toward_zero and (text[0] == "<") == (value > 0)
    if open_bound or not re.fullmatch(r"-?[\d.]+(e[-+]\d+)?", body):
        return False
    shown = float(body)
    if re.fullmatch(r"-?\d+", body):  # an integer, shown whole
        return shown == exact
    if exact == 0.0:
        return shown == 0.0
    return abs(shown - exact) <= 5e-6 * abs(exact) and len(re.sub(r"\D", "", body.split("e")[0]).lstrip("0")) <= 6


def test_readable_numbers_stand_for_the_values_the_model_description_declares():
    """The formatter against values whose readable form is known by hand."""
    from bicycle_fmi.builder.documentation import readable

    cases = {"2.2250738585072014e-308": "> 0", repr(math.pi / 2): "\u03c0/2",
             repr(math.nextafter(math.pi / 2, 0.0)): "< \u03c0/2",
             repr(-math.nextafter(math.pi / 2, 0.0)): "> -\u03c0/2", repr(math.pi / 10): "\u03c0/10",
             "9.81": "9.81", "1000.0": "1000", "-1000.0": "-1000", "3.4567891234": "3.45679",
             "1e-06": "1e-06", "0.0": "0", "8": "8"}
    for exact, shown in cases.items():
        assert readable(exact) == shown, exact
        assert _shown_value(shown, float(exact)), exact


@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_documentation_renders_offline_and_says_what_it_must(fmus, name):
    page = _page(fmus[name])
    table = _Table()
    table.feed(page)
    assert all(not re.match(r"[a-z]+://", link) for link in table.links), table.links
    assert "url(http" not in page and "@import" not in page
    for needed in ("Meijaard", "Basu-Mandal", "Moore", "Frosali", "Linux x86-64", "CPython 3.9&ndash;3.13", "numpy",
                   "python -m pytest", "fmi2Error", "Conventions"):
        assert needed in page, needed
    if name == "Bicycle":
        assert "<svg" in page and "pitch" in page and "fallen" in page


@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_icon_is_a_png_of_at_least_100_pixels(fmus, name):
    with zipfile.ZipFile(fmus[name]) as z:
        png = z.read("model.png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[12:16] == b"IHDR"
    width, height = struct.unpack(">II", png[16:24])
    assert width >= 100 and height >= 100


@pytest.mark.parametrize("name", ["Bicycle", "Rider"])
def test_metadata_in_the_model_description_and_fmpy_info(fmus, name):
    md = read_model_description(str(fmus[name]))
    assert md.author == "bicycle-fmu developers"
    assert md.version == VERSION
    assert md.license == "BSD-3-Clause"
    assert "Copyright" in md.copyright
    assert md.generationTool.startswith(f"bicycle-fmu {VERSION}") and "PythonFMU 0.7.0" in md.generationTool
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", md.generationDateAndTime)
    assert re.fullmatch(r"[0-9a-f-]{36}", md.guid)
    info = fmu_info(str(fmus[name]))  # what `fmpy info` prints: of the metadata, tool and date
    assert f"Generation Tool    {md.generationTool}" in info
    assert f"Generation Date    {md.generationDateAndTime}" in info


def test_guid_follows_the_content():
    from bicycle_fmi.builder import reproducible
    xml = (b'<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="2.0" guid="x" '
           b'generationDateAndTime="now"><ModelVariables unit="m"/></fmiModelDescription>')
    stamp = {"version": "1", "tool": "t", "epoch": 0}
    first = reproducible.stamp_model_description(xml, **stamp)
    assert first == reproducible.stamp_model_description(xml, **stamp)
    assert b'generationDateAndTime="1970-01-01T00:00:00Z"' in first
    later = reproducible.stamp_model_description(xml, **{**stamp, "epoch": 86400})
    guid = re.compile(rb'guid="([^"]*)"')
    assert guid.search(first).group(1) == guid.search(later).group(1), "the time is not the interface"
    changed = reproducible.stamp_model_description(xml.replace(b'"m"', b'"s"'), **stamp)
    assert guid.search(first).group(1) != guid.search(changed).group(1)


@pytest.mark.slow
def test_the_build_is_reproducible_byte_for_byte(tmp_path):
    env = {**os.environ, "SOURCE_DATE_EPOCH": "1700000000"}
    for folder in ("a", "b"):
        subprocess.run([sys.executable, "-m", "bicycle_fmi.builder", "--dist", str(tmp_path / folder)],
                       check=True, env=env, capture_output=True, cwd=tmp_path)
    for name in ("Bicycle.fmu", "Rider.fmu", "BicycleRider.ssp"):
        a, b = ((tmp_path / folder / name).read_bytes() for folder in ("a", "b"))
        assert a == b, f"{name} differs between two builds"
    md = read_model_description(str(tmp_path / "a" / "Bicycle.fmu"))
    assert md.generationDateAndTime == "2023-11-14T22:13:20Z"


@pytest.mark.skipif(not (shutil.which("chromium") or shutil.which("chromium-browser")),
                    reason="no headless Chromium (docs/scripts/screenshot_fmu_docs.py takes the screenshot)")
def test_chromium_renders_the_documentation(fmus, tmp_path):
    script = ROOT / "docs" / "scripts" / "screenshot_fmu_docs.py"
    shot = tmp_path / "bicycle.png"
    subprocess.run([sys.executable, str(script), str(fmus["Bicycle"]), "--out", str(shot)],
                   check=True, capture_output=True, timeout=180)
    png = shot.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", png[16:24])
    assert width >= 800 and height >= 800
    assert len(png) > 50_000, "a page with text, a drawing and a table, not a blank one"
