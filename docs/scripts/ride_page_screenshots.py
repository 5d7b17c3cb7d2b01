"""Screenshots of a run's page (``cosim run ... --html``) in headless Chromium, at given times, offline.

Usage::

    python docs/scripts/ride_page_screenshots.py [--page results/lane-change.html] [--out docs/images]
                                                 [--times 0 2 4]

Without ``--page`` it runs the bundled lane change with ``--html`` into a temporary folder, as
``make demo`` does, and writes ``lane-change_page_t0.png``, ``_t2.png`` and ``_t4.png`` into ``--out``
(``make images`` puts them into ``docs/images/`` for the README).  The page is opened from the file
with the network off (Chromium offline, every request that is not a file refused and recorded); the
time is set by clicking the page's slider, as a user would.

Needs Debian's ``chromium`` (``apt-get install chromium``) and ``playwright`` from PyPI (a dev
dependency; its own browsers are never installed: it drives ``/usr/bin/chromium``).
``tests/test_pictures_ride_page_browser.py`` uses :func:`open_page` and :func:`show_time`.
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--proxy-server=127.0.0.1:9"]  # and no network: a proxy that is not there
LOCAL = ("file:", "data:", "blob:", "about:")


def chromium() -> str | None:
    """Debian's Chromium, or another on PATH; None if there is none."""
    for name in ("/usr/bin/chromium", "chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


def missing() -> str | None:
    """Why the pages cannot be opened in a browser here (None: they can)."""
    if chromium() is None:
        return "no headless Chromium (Debian: apt-get install chromium; make test installs it as root)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "no playwright (pip install playwright: a dev dependency)"
    return None


@dataclass
class Visit:
    """A page open in Chromium, and what it did: every request, every console error and page error."""

    page: Any
    requests: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    def outside(self) -> list[str]:
        """The requests that would have left the machine (none is answered)."""
        return [url for url in self.requests if not url.startswith(LOCAL)]


@contextlib.contextmanager
def open_page(path: Path, width: int = 1500, height: int = 1250, div: str = "ride",
              calls: list[str] | None = None) -> Iterator[Visit]:
    """Open the page ``path`` in headless Chromium, offline, with a fresh profile; wait for its figure.

    ``div``: the figure's element (``ride`` on a run's page, ``sweep`` on a sweep's).  ``calls``: where
    every call of ``__hit(x)`` by a script of any page of the visit, and every dialog it opens
    (``alert``, ...), is recorded (a test's payloads call it, so that a script run is seen).
    """
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="ride-page-") as profile, sync_playwright() as driver:
        context = driver.chromium.launch_persistent_context(
            profile, executable_path=chromium(), args=FLAGS, headless=True, offline=True,
            viewport={"width": width, "height": height})
        try:
            if calls is not None:
                context.expose_binding("__hit",
                                       lambda _source, *args: calls.append(" ".join(map(str, args))))
            page = context.new_page()
            visit = Visit(page)
            if calls is not None:
                page.on("dialog",
                        lambda dialog: (calls.append(f"dialog: {dialog.message}"), dialog.dismiss()))
            page.on("request", lambda request: visit.requests.append(request.url))
            page.on("console", lambda message: visit.errors.append(f"console: {message.text}")
                    if message.type == "error" else None)
            page.on("pageerror", lambda error: visit.errors.append(f"page error: {error}"))
            context.route("**/*", lambda route: route.continue_() if route.request.url.startswith(LOCAL)
                          else route.abort())
            page.goto(Path(path).resolve().as_uri())
            page.wait_for_function("d => { const g = document.getElementById(d);"
                                   " return g && g._fullLayout && g._fullData && g._fullData.length > 0; }",
                                   arg=div, timeout=60_000)
            _rendered(page)
            yield visit
        finally:
            context.close()


def _rendered(page: Any) -> None:
    """Wait for two animation frames: what was drawn is on the screen."""
    page.evaluate("() => new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))")


def active_frame(page: Any) -> int:
    """The slider's active step (the frame shown)."""
    return int(page.evaluate("() => document.getElementById('ride')._fullLayout.sliders[0].active"))


def show_time(page: Any, t: float) -> tuple[int, float]:
    """Click the slider until it shows the frame nearest ``t``; that frame's index and time."""
    labels = page.evaluate("() => document.getElementById('ride')._fullLayout.sliders[0].steps"
                           ".map(s => s.label)")
    times = [float(label) for label in labels]
    target = min(range(len(times)), key=lambda k: abs(times[k] - t))
    rail = page.locator(".slider-rail-rect").bounding_box()
    per_step = rail["width"] / max(len(times) - 1, 1)
    x, y = rail["x"] + per_step * target, rail["y"] + rail["height"] / 2
    for _ in range(8):
        page.mouse.click(x, y)
        _rendered(page)
        active = active_frame(page)
        if active == target:
            break
        x += 0.9 * (target - active) * per_step
    else:
        msg = f"the slider did not reach step {target} (t = {times[target]} s)"
        raise RuntimeError(msg)
    prefix = f"t = {times[target]:.3f} s"
    page.wait_for_function("p => document.getElementById('ride').layout.title.text.startsWith(p)", arg=prefix)
    _rendered(page)
    return target, times[target]


def drawn_traces(page: Any) -> dict[str, dict[str, list[float]]]:
    """What the browser draws now: each 3D trace's points, by name (NaN where a line has a gap)."""
    return page.evaluate("""() => Object.fromEntries(document.getElementById('ride')._fullData
        .filter(t => t.type === 'scatter3d')
        .map(t => [t.name, {x: Array.from(t.x, Number), y: Array.from(t.y, Number),
                            z: Array.from(t.z, Number)}]))""")


def screenshots(page_file: Path, out: Path, times: list[float], stem: str) -> list[Path]:
    """Screenshots of the page at each time: ``<stem>_t<time>.png`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    with open_page(page_file) as visit:
        for t in times:
            show_time(visit.page, t)
            path = out / f"{stem}_t{t:g}.png"
            visit.page.screenshot(path=str(path), full_page=True)
            written.append(path)
        if visit.errors or visit.outside():
            msg = f"the page logged {visit.errors} and asked for {visit.outside()}"
            raise RuntimeError(msg)
    return written


def main(argv: list[str] | None = None) -> int:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--page", type=Path, help="a run's page (default: run the lane change)")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    parser.add_argument("--times", type=float, nargs="+", default=[0.0, 2.0, 4.0])
    parser.add_argument("--ssp", type=Path, help="system package (default: found as for cosim run)")
    args = parser.parse_args(argv)
    reason = missing()
    if reason:
        raise SystemExit(reason)
    with tempfile.TemporaryDirectory() as tmp:
        page = args.page
        if page is None:
            from cosim.run import run_scenario

            _, files = run_scenario("lane-change", out=tmp, plot=False, html=True, ssp=args.ssp)
            page = files.page
        for path in screenshots(page, args.out, args.times, page.stem + "_page"):
            print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
