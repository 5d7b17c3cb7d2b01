"""The README tells the truth: its interface tables match the built FMUs, its commands exist."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

sys.path.insert(0, str(ROOT / "docs" / "scripts"))
from interface_table import markdown_table  # noqa: E402


@pytest.mark.integration
def test_interface_tables_match_the_fmus(fmus):
    interface = (ROOT / "docs" / "interface.md").read_text(encoding="utf-8")
    for name, fmu in fmus.items():
        block = re.search(rf"<!-- interface:{name} -->\n(.*?)<!-- /interface:{name} -->", interface, re.S)
        assert block, f"docs/interface.md has no interface table for {name}"
        assert block.group(1) == markdown_table(fmu), (
            f"docs/interface.md's {name} table is stale: python docs/scripts/interface_table.py "
            f"dist/{name}.fmu --update docs/interface.md")
        assert "docs/interface.md" in README


def test_setup_commands():
    assert "make demo" in README and "make test" in README
    ci = (ROOT / ".ci" / "run").read_text()
    assert re.search(r"^make test$", ci, re.M)
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^demo:", makefile, re.M) and re.search(r"^test:", makefile, re.M)


def test_the_sweep_format_reference_names_every_key_metric_and_option():
    """docs/sweeps.md documents what the parser reads and the command takes (a new key must be added)."""
    import argparse

    from cosim import cli
    from cosim.sweep import _KEYS, METRICS

    doc = (ROOT / "docs" / "sweeps.md").read_text(encoding="utf-8")
    for key in _KEYS:
        assert f"`{key}`" in doc or f"`[{key}]`" in doc, key
    for metric in METRICS:
        assert f"| `{metric}` |" in doc, metric
    parser = argparse.ArgumentParser()
    cli.create_command_parser(parser)
    sweep = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices["sweep"]
    for action in sweep._actions:
        for option in action.option_strings:
            if option.startswith("--") and option != "--help":
                assert f"`{option}" in doc, option
    assert "docs/sweeps.md" in README


def test_the_results_reference_names_every_run_option_about_results():
    doc = (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
    for option in ("--format", "--outputs", "--input-file", "--fmi-logging"):
        assert f"## `{option}" in doc or f"`{option}`" in doc, option
    assert "docs/results.md" in README
