"""Texts of the user's on the pages (cosim.pictures.page_text): never a script, always shown as given.

A list of payloads (a sweep file named ``javascript:__hit('name')%0A%2F%2F.toml``, one named ``run #2.toml``,
names and descriptions holding markup, a closing ``</script>``, entities, plotly's ``%{`` templates) goes
through a sweep (``--html --keep-series``) and a run (``--html``, with a parameter file of such a name).
In headless Chromium (skipped, saying why, without it), with ``__hit`` bound to a recorder for every page
of the visit: loading each page, hovering its plot and clicking each of its links runs no script of
theirs (no call, no dialog), every plot is drawn, every link opens the file it names, and the headings
and plotly's title show each text as written.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest
from conftest import run_cli as cli

from cosim.pictures.page_text import html_text, link, plotly_text

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "scripts"))
import ride_page_screenshots as browser  # noqa: E402

DESCRIPTION = ("\"><img src=x onerror=__hit('img')></script><script>__hit('script')</script> <b>bold</b> "
               "& %{x} &quot; 'q' <a href=\"javascript:__hit('a')\">a</a> \u2028 end")
NAMES = ("javascript:__hit('name')%0A%2F%2F", "run #2", "\"><img src=x onerror=__hit('file')>")
SWEEP = """description = {description}
scenario = "lane-change"
stop_time = 0.3
metric = "max_abs_roll"

[axes]
"bicycle.speed_start" = [4.0, 5.0]
"rider.maxRollReference" = [0.1, 0.2]
"""


def _toml(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\u2028", "\\u2028") + '"'


def test_links_are_relative_and_percent_encoded():
    assert link("javascript:alert(1)/case-0.html") == "./javascript%3Aalert%281%29/case-0.html"
    assert link("run #2/case-1.html") == "./run%20%232/case-1.html"
    assert link("a%2F?b/plotly.min.js") == "./a%252F%3Fb/plotly.min.js"
    assert link('x"><img>') == "./x%22%3E%3Cimg%3E"
    assert html_text("\"'<>&") == "&quot;&#x27;&lt;&gt;&amp;"
    assert plotly_text("<b>&quot;</b> %{x}") == "&lt;b&gt;&amp;quot;&lt;/b&gt; %&#123;x}"


@pytest.fixture(scope="module")
def pages(workdir):
    """The sweeps' pages and their first case's page, and a run's page, of the payloads."""
    made = []
    for name in NAMES[:2]:
        (workdir / f"{name}.toml").write_text(SWEEP.format(description=_toml(DESCRIPTION)), encoding="utf-8")
        done = cli("sweep", f"{name}.toml", "--workers", "1", "--html", "--keep-series", "--out", "payloads",
                   cwd=workdir)
        assert done.returncode == 0, done.stderr
        made.append(("sweep", name, workdir / "payloads" / f"{name}.html"))
    scenario = (ROOT / "cosim" / "scenarios" / "lane-change.toml").read_text()
    scenario = scenario.replace(scenario.splitlines()[0], f"description = {_toml(DESCRIPTION)}")
    (workdir / f"{NAMES[2]}.toml").write_text(scenario, encoding="utf-8")
    shutil.copy(ROOT / "cosim" / "parameters" / "benchmark.ssv", workdir / "\"><b>ssv & 'q'.ssv")
    done = cli("run", f"{NAMES[2]}.toml", "--stop-time", "0.5", "--no-plots", "--html", "--out", "payloads",
               "--parameters", "\"><b>ssv & 'q'.ssv", cwd=workdir)
    assert done.returncode == 0, done.stderr
    made.append(("run", NAMES[2], workdir / "payloads" / f"{NAMES[2]}.html"))
    return made


def _file_of(url: str) -> Path:
    parsed = urlparse(url)
    assert parsed.scheme == "file", url
    return Path(unquote(parsed.path))


def _shown(page, selector: str) -> str:
    return page.evaluate("s => document.querySelector(s).textContent", selector)


def _hover_the_plot(page, div: str) -> None:
    box = page.locator(f"#{div} .nsewdrag").first.bounding_box()
    for fx, fy in ((0.25, 0.75), (0.75, 0.25), (0.5, 0.5)):
        page.mouse.move(box["x"] + fx * box["width"], box["y"] + fy * box["height"])
        page.wait_for_timeout(100)


@pytest.mark.integration
@pytest.mark.skipif(browser.missing() is not None, reason=str(browser.missing()))
def test_the_payloads_never_run_a_script_and_are_shown_as_given(pages):
    calls: list[str] = []
    for kind, name, path in pages:
        div = "sweep" if kind == "sweep" else "ride"
        with browser.open_page(path, div=div, calls=calls) as visit:
            page = visit.page
            assert _shown(page, "h1") == f"{name}: {DESCRIPTION}", kind
            if kind == "sweep":
                assert _shown(page, f"#{div} .gtitle") == DESCRIPTION  # plotly's title, as given
            else:
                assert "\"><b>ssv & 'q'.ssv" in _shown(page, "table.run")
            _hover_the_plot(page, div)
            hrefs = page.evaluate("() => Array.from(document.querySelectorAll('a'), a => a.href)")
            assert (len(hrefs) == 8) if kind == "sweep" else not hrefs
            for href in hrefs:  # each names a file of the sweep's (a relative link, percent-encoded)
                assert _file_of(href).is_file(), href
            for k in range(len(hrefs)):
                anchor = page.locator("a").nth(k)
                if anchor.text_content() != "page":
                    continue
                anchor.click()
                page.wait_for_function("() => { const g = document.getElementById('ride');"
                                       " return g && g._fullData && g._fullData.length > 0; }", timeout=60_000)
                assert _shown(page, "h1").startswith(f"{name}, case ")
                assert _shown(page, "h1").endswith(f": {DESCRIPTION}")
                page.go_back()
                page.wait_for_function("() => document.getElementById('sweep')._fullData.length > 0")
            assert visit.outside() == []
            assert [e for e in visit.errors if "ERR_FILE_NOT_FOUND" not in e] == [], visit.errors
    assert calls == [], calls
