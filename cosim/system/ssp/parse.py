"""Parsing the XML of an SSP package: files, values of parameter sets, references to files inside it."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from urllib.parse import unquote, urlsplit

from bicycle_fmi.system.ssp import PREFIX, SSP_TYPES, SSV_NS, Value, q, schema_problems
from lxml import etree

__all__ = ["local_file", "number", "parameter_entries", "parse_xml", "prefix_problems", "ssv_entries",
           "typed_child"]


def prefix_problems(tree: etree._ElementTree, where: str) -> list[str]:
    """Elements of the SSP and OSP namespaces under other prefixes than libcosim reads."""
    wrong: dict[str, str] = {}
    for element in tree.iter(etree.Element):
        uri = etree.QName(element).namespace
        if uri in PREFIX and element.prefix != PREFIX[uri]:
            wrong.setdefault(uri, element.prefix or "(none)")
    return [f"{where}: namespace {uri} has the prefix {prefix}, but libcosim reads only "
            f"{PREFIX[uri]!r}" for uri, prefix in wrong.items()]


def parse_xml(path: Path, where: str) -> tuple[etree._ElementTree | None, str | None]:
    """Parse an XML file (no network, no entities); the tree or a one-line problem."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    try:
        return etree.parse(str(path), parser), None
    except etree.XMLSyntaxError as err:
        return None, f"{where}: malformed XML: {' '.join(str(err).split())}"
    except OSError as err:
        return None, f"{where}: cannot read: {err}"


def number(text: str | None) -> float | None:
    """The finite number ``text`` spells, else None."""
    try:
        value = float(text) if text is not None else None
    except ValueError:
        return None
    return value if value is not None and math.isfinite(value) else None



def local_file(base: Path, uri: str) -> Path | None:
    """The file a relative URI reference names under ``base`` (None: not a relative reference)."""
    parts = urlsplit(uri)
    if parts.scheme or parts.netloc or parts.query or parts.fragment or not parts.path:
        return None
    if parts.path.startswith("/"):
        return None
    target = (base / unquote(parts.path)).resolve()
    return target if target.is_relative_to(base.resolve()) else None


def typed_child(element: etree._Element, namespace: str) -> etree._Element | None:
    """The first child that is one of the SSP types (Real, Integer, ...) in ``namespace``."""
    for child in element:
        qname = etree.QName(child)
        if qname.namespace == namespace and qname.localname in SSP_TYPES:
            return child
    return None


def ssv_parameter(element: etree._Element) -> tuple[str, Value] | str:
    """(SSP type, value) of an ``ssv:Parameter``, or the problem with it."""
    typed = typed_child(element, SSV_NS)
    if typed is None:
        return "no value"
    kind, text = etree.QName(typed).localname, typed.get("value")
    if text is None:
        return f"no value attribute on {kind}"
    if kind == "Real":
        value = number(text)
        return (kind, value) if value is not None else f"value {text!r} is not a finite number"
    if kind == "Integer":
        try:
            return kind, int(text.strip())
        except ValueError:
            return f"value {text!r} is not an integer"
    if kind == "Boolean":
        flag = text.strip()
        if flag in ("true", "1", "false", "0"):
            return kind, flag in ("true", "1")
        return f"value {text!r} is not a boolean"
    if kind in ("String", "Enumeration"):
        return kind, text
    return f"{kind} values are not supported"


def ssv_entries(path: Path, where: str) -> tuple[list[tuple[str, str, Value | None]] | None, list[str]]:
    """The parameters of an ``.ssv`` file, and its problems (one line each).

    The parameters are (name, SSP type, value), value None after a problem;
    None where the file is no parameter set.
    """
    tree, problem = parse_xml(path, where)
    if tree is None:
        return None, [problem or f"{where}: cannot read"]
    problems = schema_problems(tree, "SystemStructureParameterValues.xsd", where)
    problems += prefix_problems(tree, where)
    root = tree.getroot()
    if root.tag != q("ssv", "ParameterSet"):
        if not problems:
            problems.append(f"{where}: the root element is not ssv:ParameterSet")
        return None, problems
    return parameter_entries(root, where, problems), problems


def parameter_entries(parameter_set: etree._Element, where: str,
                       problems: list[str]) -> list[tuple[str, str, Value | None]]:
    """(name, SSP type, value) of every parameter of an ``ssv:ParameterSet``.

    The value is None after a problem, which is appended to ``problems``.
    A name given twice is a problem (which value would count is not for a
    reader to guess); its entries have no value.  Every parameter set goes
    through here: a stand-alone ``.ssv``, one inside a package, an inline
    ``ParameterValues``.
    """
    out: list[tuple[str, str, Value | None]] = []
    container = parameter_set.find(q("ssv", "Parameters"))
    for parameter in () if container is None else container.iterfind(q("ssv", "Parameter")):
        name = parameter.get("name", "")
        parsed = ssv_parameter(parameter)
        if isinstance(parsed, str):
            problems.append(f"{where}, parameter {name!r}: {parsed}")
            out.append((name, "", None))
        else:
            out.append((name, *parsed))
    twice = {name for name, count in Counter(name for name, _, _ in out).items() if count > 1}
    problems += [f"{where}: parameter {name!r} is given twice" for name in sorted(twice)]
    return [(name, kind, None if name in twice else value) for name, kind, value in out]

