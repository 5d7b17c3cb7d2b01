"""Screenshot an FMU's ``documentation/index.html`` in headless Chromium, to look at it.

Usage::

    python docs/scripts/screenshot_fmu_docs.py dist/Bicycle.fmu [--out bicycle-docs.png] [--height 4000]

extracts the FMU into a temporary folder (the page refers to ``../model.png``,
so the whole FMU is extracted) and runs ``chromium --headless --screenshot``
on the file, with no network.  Debian: ``apt-get install chromium``.
``tests/test_fmu_docs.py`` runs it when Chromium is installed.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path


def browser() -> str:
    """The Chromium executable on PATH."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    msg = "no chromium, chromium-browser or google-chrome on PATH (Debian: apt-get install chromium)"
    raise SystemExit(msg)


def screenshot(fmu: Path, out: Path, width: int = 1100, height: int = 4000) -> Path:
    """Render ``fmu``'s documentation page into the PNG ``out``."""
    with tempfile.TemporaryDirectory(prefix="fmu_docs_") as tmp:
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(tmp)
        page = Path(tmp) / "documentation" / "index.html"
        command = [browser(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                   f"--user-data-dir={tmp}/profile", f"--screenshot={out.resolve()}",
                   f"--window-size={width},{height}", "--proxy-server=127.0.0.1:9",  # no network
                   page.as_uri()]
        subprocess.run(command, check=True, capture_output=True, timeout=120)  # noqa: S603
    return out


def main(argv: list[str] | None = None) -> int:
    """Take the screenshot and print its path."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu", type=Path)
    parser.add_argument("--out", type=Path, default=Path("fmu-docs.png"))
    parser.add_argument("--height", type=int, default=4000)
    args = parser.parse_args(argv)
    print(screenshot(args.fmu, args.out, height=args.height))
    return 0


if __name__ == "__main__":
    sys.exit(main())
