"""The FMUs' interface as Markdown tables, for docs/interface.md.

Usage::

    python docs/scripts/interface_table.py dist/Bicycle.fmu [dist/Rider.fmu ...] [--update docs/interface.md]

prints one table per FMU (name, causality, unit, meaning, default) and, for
an FMU with Model Exchange, the table of its continuous states (state,
derivative, units, nominal, what the derivative depends on), or with
``--update`` rewrites the file's blocks between ``<!-- interface:NAME -->``
and ``<!-- /interface:NAME -->`` (and ``<!-- states:NAME -->`` ...).
``tests/test_readme.py`` checks that docs/interface.md holds exactly what
this writes for freshly built FMUs.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from fmpy import read_model_description

ORDER = {"parameter": 0, "input": 1, "output": 2}


def markdown_table(fmu: Path) -> str:
    """The table for one FMU."""
    md = read_model_description(str(fmu))
    rows = ["| name | causality | unit | meaning | default |", "|---|---|---|---|---|"]
    variables = sorted(md.modelVariables, key=lambda v: ORDER.get(v.causality, 3))
    for v in variables:
        if v.causality not in ORDER:
            continue
        start = "" if v.start is None else str(v.start)
        if v.type == "Boolean" and start:
            start = start.lower()
        unit = v.unit or ""
        text = (v.description or "").replace("|", "\\|")
        rows.append(f"| `{v.name}` | {v.causality} | {unit} | {text} | {start} |")
    return "\n".join(rows) + "\n"


def states_table(fmu: Path) -> str | None:
    """The table of the continuous states of Model Exchange (None: the FMU has no Model Exchange)."""
    md = read_model_description(str(fmu))
    if md.modelExchange is None:
        return None
    rows = ["| # | state | unit | derivative | unit | nominal | the derivative depends on |",
            "|---|---|---|---|---|---|---|"]
    for i, unknown in enumerate(md.derivatives, start=1):
        derivative, state = unknown.variable, unknown.variable.derivative
        depends = ", ".join(f"`{d.name}`" for d in unknown.dependencies)
        rows.append(f"| {i} | `{state.name}` | {state.unit or ''} | `{derivative.name}` | "
                    f"{derivative.unit or ''} | {state.nominal or 1.0} | {depends} |")
    return "\n".join(rows) + "\n"


def blocks(fmu: Path) -> dict[str, str]:
    """The marked blocks for one FMU: ``interface`` and, with Model Exchange, ``states``."""
    states = states_table(fmu)
    return {"interface": markdown_table(fmu), **({"states": states} if states is not None else {})}


def update(readme: Path, fmus: list[Path]) -> None:
    """Rewrite the marked blocks of the Markdown file ``readme``."""
    text = readme.read_text(encoding="utf-8")
    for fmu in fmus:
        name = read_model_description(str(fmu)).modelName
        for kind, table in blocks(fmu).items():
            pattern = re.compile(rf"(<!-- {kind}:{name} -->\n).*?(<!-- /{kind}:{name} -->)", re.DOTALL)
            if not pattern.search(text):
                msg = f"{readme}: no block <!-- {kind}:{name} --> ... <!-- /{kind}:{name} -->"
                raise SystemExit(msg)
            text = pattern.sub(lambda m, table=table: m.group(1) + table + m.group(2), text)
    readme.write_text(text, encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Print or update."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmus", nargs="+", type=Path)
    parser.add_argument("--update", type=Path, help="the Markdown file to rewrite (docs/interface.md)")
    args = parser.parse_args(argv)
    if args.update:
        update(args.update, args.fmus)
    else:
        for fmu in args.fmus:
            print("\n".join(blocks(fmu).values()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
