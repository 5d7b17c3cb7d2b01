r"""Every text that reaches a page, escaped once for the place it goes.

A run's page (:mod:`cosim.pictures.ride_page`) and a sweep's (:mod:`cosim.sweep.page`) show texts of the
user's: scenario and sweep names (file names), descriptions, the values set, parameter files, the FMUs'
messages.  Each goes into the page through one of these, by where it goes:

* :func:`html_text`: HTML text and attribute values (``&``, ``<``, ``>``, ``"`` and ``'`` as entities);
* :func:`link`: a link to a file beside the page or below it: each part of the path percent-encoded
  (so that no name becomes a scheme such as ``javascript:``, and ``#``, ``?`` and ``%`` stay part of
  the name), ``./`` first (a relative link), then escaped as an attribute value;
* :func:`plotly_text`: a text plotly draws (titles, axis titles, hover, legends, labels).  plotly reads
  its texts as a small HTML of its own (``<br>``, ``<b>``, links) and decodes a few entities only
  (``&amp;``, ``&lt;``, ``&gt;``, numeric ones), so ``&``, ``<`` and ``>`` are written as those
  and nothing else is (``html_text``'s ``&quot;`` would be shown as written), and ``%{`` as
  ``%&#123;`` (kept out of its hover templates);
* JSON inside ``<script>``: the figure goes into the page through ``plotly.io.to_html``, whose JSON
  writes ``<``, ``>`` and ``/`` as ``\u`` escapes (no ``</script>`` can end the script early) and
  every character beyond ASCII escaped (U+2028 and U+2029 included): ``tests/test_page_text.py``
  checks it with the rest, on a list of payloads in headless Chromium.
"""

from __future__ import annotations

import html
from urllib.parse import quote

__all__ = ["html_text", "link", "plotly_text"]


def html_text(text: object) -> str:
    """``text`` as HTML text or an attribute's value (quoted with ``"``)."""
    return html.escape(str(text), quote=True)


def link(path: str) -> str:
    """A relative link (an ``href`` or ``src`` value, escaped) to ``path``, relative to the page's folder.

    ``path``: the file's path from the page's folder, its parts separated by ``/``
    (``"rider-envelope/case-3.html"``); each part is percent-encoded whole.
    """
    parts = [quote(part, safe="") for part in path.split("/")]
    return html_text("./" + "/".join(parts))


def plotly_text(text: object) -> str:
    """``text`` as plotly shows it as given (see the module docstring)."""
    return (str(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace("%{", "%&#123;"))
