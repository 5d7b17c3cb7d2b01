"""SSP packages: cosim.system.ssp (write, read, validate) and cosim.engine.libcosim (OSP libcosim).

The rider is a stand-in built here from tests/data/ssp/standin_rider (the
rider's variable names, a trivial sample-and-hold law), so that these tests
do not depend on the real Rider.fmu; one test uses the real one once
build_fmu.py builds it.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from bicycle import BenchmarkParameters
from fmpy import read_model_description
from lxml import etree
from bicycle_fmi.builder import copy_slave_package
from pythonfmu import FmuBuilder

from cosim.errors import CosimError, SspError
from cosim.fmi.fmu import Slave
from cosim.system.ssp import SCHEMA_DIR, Connection, read_ssp, write_ssp

if TYPE_CHECKING:
    from collections.abc import Callable

pytestmark = pytest.mark.integration

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
ROOT = Path(__file__).resolve().parents[1]
SENSED = ["x", "y", "yaw", "roll", "rollRate", "steer", "steerRate", "speed"]
ACTUATED = ["steerTorque", "driveTorque"]
CONNECTIONS = ([("bicycle", n, "rider", n) for n in SENSED]
               + [("rider", n, "bicycle", n) for n in ACTUATED])
MEIJAARD = ["w", "c", "lambda", "g", "rR", "mR", "IRxx", "IRyy", "xB", "zB", "mB", "IBxx", "IByy",
            "IBzz", "IBxz", "xH", "zH", "mH", "IHxx", "IHyy", "IHzz", "IHxz", "rF", "mF", "IFxx",
            "IFyy"]


def benchmark(**changes: float) -> dict[str, float]:
    """Meijaard's benchmark parameters under their FMU names, with changes."""
    values = BenchmarkParameters.benchmark().to_dict()
    values["lambda"] = values.pop("lam")
    return {name: changes.get(name, values[name]) for name in MEIJAARD}


# -- fixtures ---------------------------------------------------------------------------------

@pytest.fixture(scope="session")
def ssp_data(data_dir) -> Path:
    return data_dir / "ssp"


@pytest.fixture(scope="session")
def bicycle_fmu(fmus) -> Path:
    return fmus["Bicycle"]


@pytest.fixture(scope="session")
def rider_fmu(ssp_data, tmp_path_factory) -> Path:
    """The stand-in Rider.fmu, built with pythonfmu like build_fmu.py builds the real one."""
    source = ssp_data / "standin_rider"
    out = tmp_path_factory.mktemp("standin")
    with tempfile.TemporaryDirectory() as tmp:
        staging = Path(tmp)
        for name in ("standin_rider.py", "standin_rider_adapter.py"):
            shutil.copy2(source / name, staging / name)
        support = copy_slave_package(staging, "standin_rider_support")
        fmu = FmuBuilder.build_FMU(
            staging / "standin_rider.py", dest=out / "Rider.fmu",
            project_files=[staging / "standin_rider_adapter.py", support],
            needsExecutionTool=False, canInterpolateInputs=False)
    for module in list(sys.modules):
        if module.split(".")[0] in ("standin_rider", "standin_rider_adapter", "standin_rider_support"):
            del sys.modules[module]
    return Path(fmu)


@pytest.fixture(scope="module")
def parameters() -> dict[str, float]:
    return benchmark(mB=80.0, w=1.05)


@pytest.fixture(scope="module")
def pair_ssp(bicycle_fmu, rider_fmu, parameters, tmp_path_factory) -> Path:
    """A valid BicycleRider.ssp: bicycle and stand-in rider, one parameter set bound to both."""
    path = tmp_path_factory.mktemp("ssp") / "BicycleRider.ssp"
    return write_ssp(path, {"bicycle": bicycle_fmu, "rider": rider_fmu}, CONNECTIONS, parameters,
                     ["bicycle", "rider"], 0.0, 5.0, 0.01, "Bicycle with a stand-in rider")


def member(ssp: Path, name: str) -> bytes:
    with zipfile.ZipFile(ssp) as zf:
        return zf.read(name)


def tamper(ssp: Path, dest: Path, ssd: Callable[[etree._Element], None] | None = None,
           ssv: Callable[[etree._Element], None] | None = None, drop: tuple[str, ...] = (),
           replace: dict[str, bytes] | None = None) -> Path:
    """A copy of ``ssp`` with its SSD or SSV edited, members dropped or replaced."""
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(dest, "w") as zout:
        for info in zin.infolist():
            if info.filename in drop:
                continue
            data = (replace or {}).get(info.filename, zin.read(info))
            edit = {"SystemStructure.ssd": ssd, "resources/parameters.ssv": ssv}.get(info.filename)
            if edit is not None:
                root = etree.fromstring(data)
                edit(root)
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            zout.writestr(info, data)
    return dest


def connection(root: etree._Element, number: int) -> etree._Element:
    return root.findall("ssd:System/ssd:Connections/ssd:Connection", NS)[number - 1]


def problems_of(path: Path, tmp_path: Path) -> list[str]:
    with pytest.raises(SspError) as err:
        read_ssp(path, tmp_path / "unzipped")
    return str(err.value).splitlines()


# -- writing and reading --------------------------------------------------------------------

def test_round_trip(pair_ssp, bicycle_fmu, rider_fmu, parameters, tmp_path):
    system = read_ssp(pair_ssp, tmp_path)
    assert system.name == "BicycleRider"
    assert system.description == "Bicycle with a stand-in rider"
    assert (system.start_time, system.stop_time, system.step_size) == (0.0, 5.0, 0.01)
    assert system.connections == [Connection(*c) for c in CONNECTIONS]
    assert list(system.components) == ["bicycle", "rider"]
    for name, fmu in (("bicycle", bicycle_fmu), ("rider", rider_fmu)):
        component = system.components[name]
        assert component.source == f"resources/{fmu.name}"
        assert component.fmu.read_bytes() == fmu.read_bytes()
        assert component.fmu.is_relative_to(tmp_path)
        assert component.parameters == parameters  # exact: floats written with repr
        # every input, output and parameter is a connector, typed and with its unit
        md = read_model_description(str(fmu))
        expected = {v.name: (v.causality, v.type, v.unit) for v in md.modelVariables
                    if v.causality in ("input", "output", "parameter")}
        got = {c.name: (c.kind, c.type, c.unit) for c in component.connectors.values()}
        assert got == expected
    assert system.fmus == {name: c.fmu for name, c in system.components.items()}
    assert system.parameters == {"bicycle": parameters, "rider": parameters}
    assert system.components["bicycle"].connectors["roll"].unit == "rad"
    assert system.components["bicycle"].connectors["fallen"].type == "Boolean"
    assert system.components["rider"].connectors["steerTorque"].unit == "N.m"


def test_package_layout(pair_ssp):
    with zipfile.ZipFile(pair_ssp) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/Bicycle.fmu",
                                         "resources/Rider.fmu", "resources/parameters.ssv"]
    root = etree.fromstring(member(pair_ssp, "SystemStructure.ssd"))
    assert root.get("version") == "1.0"
    assert root.find("ssd:System", NS).get("name") == "BicycleRider"
    for name, fmu in (("bicycle", "Bicycle.fmu"), ("rider", "Rider.fmu")):
        component = root.find(f"ssd:System/ssd:Elements/ssd:Component[@name='{name}']", NS)
        assert component.get("source") == f"resources/{fmu}"
        assert component.get("type") == "application/x-fmu-sharedlibrary"
        bindings = component.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS)
        assert [b.get("source") for b in bindings] == ["resources/parameters.ssv"]
    # the annotation libcosim reads (ssp_parser.cpp: DefaultExperiment/Annotations/
    # Annotation[type=com.opensimulationplatform]/osp:Algorithm/osp:FixedStepAlgorithm)
    step = root.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation"
                     "[@type='com.opensimulationplatform']/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert step.get("baseStepSize") == "0.01"
    assert root.find("ssd:DefaultExperiment", NS).attrib == {"startTime": "0.0", "stopTime": "5.0"}
    units = {u.get("name") for u in root.findall("ssd:Units/ssc:Unit", NS)}
    assert {"m", "rad", "rad/s", "m/s", "N.m", "kg", "kg.m2", "m/s2"} <= units
    newton_metre = root.find("ssd:Units/ssc:Unit[@name='N.m']/ssc:BaseUnit", NS)
    assert newton_metre.attrib == {"kg": "1", "m": "2", "s": "-2"}
    ssv = etree.fromstring(member(pair_ssp, "resources/parameters.ssv"))
    assert [p.get("name") for p in ssv.findall("ssv:Parameters/ssv:Parameter", NS)] == MEIJAARD


@pytest.mark.parametrize(("member_name", "schema"), [
    ("SystemStructure.ssd", "SystemStructureDescription.xsd"),
    ("resources/parameters.ssv", "SystemStructureParameterValues.xsd")])
def test_files_validate_against_the_ssp_schema(pair_ssp, member_name, schema):
    xsd = etree.XMLSchema(etree.parse(str(SCHEMA_DIR / schema)))
    tree = etree.fromstring(member(pair_ssp, member_name))
    assert xsd.validate(tree), xsd.error_log
    # the check can fail: the same file without a required attribute does not validate
    tree.attrib.pop("version")
    assert not xsd.validate(tree)


def test_fmpy_reads_the_package(pair_ssp, parameters):
    from fmpy.ssp.ssd import read_ssd  # noqa: PLC0415 - FMPy's own SSP reader, as a second opinion

    ssd = read_ssd(str(pair_ssp))  # validates against the same schema
    assert [e.name for e in ssd.system.elements] == ["bicycle", "rider"]
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in ssd.system.connections] == CONNECTIONS
    for element in ssd.system.elements:
        (binding,) = element.parameterBindings
        (parameter_set,) = binding.parameterValues
        assert {p.name: float(p.value) for p in parameter_set.parameters} == parameters


def test_written_file_reads_back_without_parameter_set(bicycle_fmu, tmp_path):
    path = write_ssp(tmp_path / "Alone.ssp", {"bicycle": bicycle_fmu}, [], stop_time=2.0, step_size=0.02)
    system = read_ssp(path, tmp_path / "x")
    assert system.components["bicycle"].parameters == {}
    assert system.connections == []
    assert system.step_size == 0.02
    assert "resources/parameters.ssv" not in zipfile.ZipFile(path).namelist()


def test_write_lists_every_problem_and_writes_nothing(bicycle_fmu, rider_fmu, tmp_path):
    target = tmp_path / "Bad.ssp"
    connections = [*CONNECTIONS, ("bicycle", "rol", "rider", "roll"), ("rider", "x", "bicycle", "x"),
                   ("bicycle", "y", "rider", "x"), ("bycicle", "x", "rider", "y")]
    with pytest.raises(SspError) as err:
        write_ssp(target, {"bicycle": bicycle_fmu, "rider": rider_fmu, "ghost": tmp_path / "Ghost.fmu"},
                  connections, {"wheelbase": 1.0, "x_start": 0.0, "w": 1.0}, ["bicycle", "rider"])
    lines = str(err.value).splitlines()
    assert lines == [
        f"Bad.ssp, component 'ghost': FMU file {tmp_path / 'Ghost.fmu'} not found",
        "Bad.ssp, connection 11: no output 'rol' on 'bicycle'",
        "Bad.ssp, connection 11: input 'roll' on 'rider' is already driven by connection 4",
        "Bad.ssp, connection 12: 'x' on 'rider' is an input, not an output",
        "Bad.ssp, connection 12: 'x' on 'bicycle' is an output, not an input",
        "Bad.ssp, connection 13: input 'x' on 'rider' is already driven by connection 1",
        "Bad.ssp, connection 14: no component 'bycicle'",
        "Bad.ssp, connection 14: input 'y' on 'rider' is already driven by connection 2",
        "Bad.ssp, resources/parameters.ssv, parameter 'wheelbase': no parameter 'wheelbase' on 'bicycle'",
        "Bad.ssp, resources/parameters.ssv, parameter 'wheelbase': no parameter 'wheelbase' on 'rider'",
        "Bad.ssp, resources/parameters.ssv, parameter 'x_start': no parameter 'x_start' on 'rider'",
    ]
    assert not target.exists()
    assert not list(tmp_path.iterdir())  # no temporary file left either


def test_write_rejects_bad_values_and_times(bicycle_fmu, tmp_path):
    with pytest.raises(SspError) as err:
        write_ssp(tmp_path / "T.ssp", {"bicycle": bicycle_fmu}, [], {"w": math.nan, "c": "wide"},
                  start_time=1.0, stop_time=1.0, step_size=0.0)
    assert str(err.value).splitlines() == [
        "T.ssp, DefaultExperiment: stop time 1.0 must be finite and after the start time 1.0",
        "T.ssp, DefaultExperiment: step size 0.0 must be positive",
        "T.ssp, resources/parameters.ssv, parameter 'w': value nan is not a finite number",
        "T.ssp, resources/parameters.ssv, parameter 'c': value 'wide' is not a finite number",
    ]


def test_write_rejects_type_mismatch(bicycle_fmu, rider_fmu, tmp_path):
    with pytest.raises(SspError, match=re.escape(
            "T.ssp, connection 1: type mismatch: bicycle.fallen is Boolean, rider.x is Real")):
        write_ssp(tmp_path / "T.ssp", {"bicycle": bicycle_fmu, "rider": rider_fmu},
                  [("bicycle", "fallen", "rider", "x")])


# -- validation when reading: one test per problem ----------------------------------------------

def test_valid_package_has_no_problem(pair_ssp, tmp_path):
    read_ssp(pair_ssp, tmp_path)


def test_missing_component(pair_ssp, tmp_path):
    def edit(root):
        connection(root, 4).set("endElement", "rdier")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == ["BicycleRider.ssp, connection 4: no component 'rdier'"]


def test_unknown_variable(pair_ssp, tmp_path):
    def edit(root):
        connection(root, 4).set("startConnector", "rol")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == ["BicycleRider.ssp, connection 4: no output 'rol' on 'bicycle'"]


def test_wrong_direction(pair_ssp, tmp_path):
    def edit(root):  # rider.steerTorque -> bicycle.steerTorque turned round
        c = connection(root, 9)
        c.attrib.update({"startElement": "bicycle", "endElement": "rider"})
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, connection 9: 'steerTorque' on 'bicycle' is an input, not an output",
        "BicycleRider.ssp, connection 9: 'steerTorque' on 'rider' is an output, not an input"]


def test_input_driven_twice(pair_ssp, tmp_path):
    def edit(root):
        connection(root, 2).set("endConnector", "x")  # bicycle.y -> rider.x, as is bicycle.x
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, connection 2: input 'x' on 'rider' is already driven by connection 1"]


def test_type_mismatch(pair_ssp, tmp_path):
    def edit(root):
        connection(root, 1).set("startConnector", "fallen")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, connection 1: type mismatch: bicycle.fallen is Boolean, rider.x is Real"]


def test_connection_needs_a_declared_connector(pair_ssp, tmp_path):
    def edit(root):
        rider = root.find("ssd:System/ssd:Elements/ssd:Component[@name='rider']/ssd:Connectors", NS)
        rider.remove(rider.find("ssd:Connector[@name='roll']", NS))
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, connection 4: 'rider' declares no connector 'roll' in SystemStructure.ssd"]


def test_connector_inconsistent_with_the_fmu(pair_ssp, tmp_path):
    def edit(root):
        connectors = root.find("ssd:System/ssd:Elements/ssd:Component[@name='bicycle']/ssd:Connectors", NS)
        connectors.find("ssd:Connector[@name='roll']", NS).set("kind", "input")
        connectors.find("ssd:Connector[@name='speed']/ssc:Real", NS).set("unit", "km/h")
        extra = etree.SubElement(connectors, f"{{{NS['ssd']}}}Connector", name="lean", kind="output")
        etree.SubElement(extra, f"{{{NS['ssc']}}}Real")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == [
        ("BicycleRider.ssp, component 'bicycle', connector 'roll': declared an input, but 'roll' is "
        "an output in resources/Bicycle.fmu"),
        ("BicycleRider.ssp, component 'bicycle', connector 'speed': unit 'km/h' is not defined in the "
        "Units of SystemStructure.ssd"),
        ("BicycleRider.ssp, component 'bicycle', connector 'speed': declared in km/h, but 'speed' is "
        "in m/s in resources/Bicycle.fmu (unit conversion is not supported)"),
        ("BicycleRider.ssp, component 'bicycle', connector 'lean': no variable 'lean' in "
        "resources/Bicycle.fmu")]


def test_transformation_not_supported(pair_ssp, tmp_path):
    def edit(root):
        etree.SubElement(connection(root, 3), f"{{{NS['ssc']}}}LinearTransformation", factor="2")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == ["BicycleRider.ssp, connection 3: transformations are not supported"]


def test_schema_violation(pair_ssp, tmp_path):
    def edit(root):
        connection(root, 5).attrib.pop("endConnector")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    problems = problems_of(bad, tmp_path)
    assert re.fullmatch(r"BicycleRider\.ssp, SystemStructure\.ssd line \d+: Element .*Connection.*: "
                        r"The attribute 'endConnector' is required but missing\.", problems[0])
    # the consistency checks still run: the connector is now '' on the rider
    assert problems[1:] == ["BicycleRider.ssp, connection 5: no input '' on 'rider'"]


def test_bad_xml(pair_ssp, tmp_path):
    text = member(pair_ssp, "SystemStructure.ssd")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", replace={"SystemStructure.ssd": text[:-40]})
    with pytest.raises(SspError) as err:
        read_ssp(bad, tmp_path / "unzipped")
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("BicycleRider.ssp, SystemStructure.ssd: malformed XML: ")


def test_missing_fmu(pair_ssp, tmp_path):
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", drop=("resources/Rider.fmu",))
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, component 'rider': FMU resources/Rider.fmu not found in the package"]


def test_unreadable_fmu(pair_ssp, tmp_path):
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", replace={"resources/Rider.fmu": b"no FMU"})
    problems = problems_of(bad, tmp_path)
    assert len(problems) == 1
    assert problems[0].startswith("BicycleRider.ssp, component 'rider': cannot read the model description: ")


def test_not_a_zip(tmp_path):
    path = tmp_path / "BicycleRider.ssp"
    path.write_text("<ssd:SystemStructureDescription/>")
    with pytest.raises(SspError, match=r"^BicycleRider\.ssp: not an SSP package: File is not a zip file$"):
        read_ssp(path)


def test_no_such_file(tmp_path):
    with pytest.raises(SspError, match=r"^Missing\.ssp: no such file"):
        read_ssp(tmp_path / "Missing.ssp")


def test_zip_without_ssd(tmp_path):
    path = tmp_path / "Empty.ssp"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("resources/readme.txt", "nothing")
    with pytest.raises(SspError, match=r"^Empty\.ssp: no SystemStructure\.ssd in the package$"):
        read_ssp(path)


def test_unknown_parameter(pair_ssp, tmp_path):
    def edit(root):
        root.find("ssv:Parameters/ssv:Parameter[@name='w']", NS).set("name", "wheelbase")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssv=edit)
    assert problems_of(bad, tmp_path) == [
        ("BicycleRider.ssp, resources/parameters.ssv, parameter 'wheelbase': no parameter 'wheelbase' "
        "on 'bicycle'"),
        ("BicycleRider.ssp, resources/parameters.ssv, parameter 'wheelbase': no parameter 'wheelbase' "
        "on 'rider'")]


def test_parameter_that_is_an_output(pair_ssp, tmp_path):
    def edit(root):
        root.find("ssv:Parameters/ssv:Parameter[@name='w']", NS).set("name", "steerTorque")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssv=edit)
    assert problems_of(bad, tmp_path) == [
        ("BicycleRider.ssp, resources/parameters.ssv, parameter 'steerTorque': 'steerTorque' on 'rider' "
        "is an output, not a parameter")]  # on the bicycle steerTorque is an input: settable


def test_a_parameter_given_twice_in_the_package_is_refused_as_in_a_parameter_file(pair_ssp, tmp_path):
    """The same .ssv is refused inside the package and through --parameters: neither value is guessed."""
    import copy

    from cosim.system.ssp import read_ssv

    def edit(root):
        container = root.find("ssv:Parameters", NS)
        twin = copy.deepcopy(container.find("ssv:Parameter[@name='w']", NS))
        twin.find("ssv:Real", NS).set("value", "1.5")
        container.append(twin)
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssv=edit)
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, resources/parameters.ssv: parameter 'w' is given twice"]  # once, although bound twice
    alone = tmp_path / "twice.ssv"
    alone.write_bytes(member(bad, "resources/parameters.ssv"))
    with pytest.raises(SspError, match=r"twice\.ssv: parameter 'w' is given twice$"):
        read_ssv(alone)

    def inline(root):  # the same set given inline in the bicycle's binding
        binding = root.find("ssd:System/ssd:Elements/ssd:Component[@name='bicycle']/ssd:ParameterBindings/"
                            "ssd:ParameterBinding", NS)
        del binding.attrib["source"]
        values = etree.SubElement(binding, f"{{{NS['ssd']}}}ParameterValues")
        values.append(etree.fromstring(member(bad, "resources/parameters.ssv")))
    (tmp_path / "inline").mkdir()
    bad_inline = tamper(pair_ssp, tmp_path / "inline" / "BicycleRider.ssp", ssd=inline)
    assert "BicycleRider.ssp, component 'bicycle', parameter binding 1: parameter 'w' is given twice" in \
        problems_of(bad_inline, tmp_path / "inline")


def test_bad_parameter_file(pair_ssp, tmp_path):
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp",
                 replace={"resources/parameters.ssv": b"<ssv:ParameterSet"})
    problems = problems_of(bad, tmp_path)
    assert len(problems) == 1  # reported once, although bound twice
    assert problems[0].startswith("BicycleRider.ssp, resources/parameters.ssv: malformed XML: ")


def test_missing_parameter_file(pair_ssp, tmp_path):
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", drop=("resources/parameters.ssv",))
    assert problems_of(bad, tmp_path) == [
        ("BicycleRider.ssp, component 'bicycle', parameter binding 1: resources/parameters.ssv not found "
        "in the package")]


def test_bad_step_annotation(pair_ssp, tmp_path):
    def edit(root):
        root.find(".//osp:FixedStepAlgorithm", NS).set("baseStepSize", "-1")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit)
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, DefaultExperiment: baseStepSize '-1' is not a positive number"]


def test_every_problem_at_once(pair_ssp, tmp_path):
    def edit_ssd(root):
        connection(root, 1).set("startElement", "bycicle")
        connection(root, 4).set("startConnector", "rol")
        connection(root, 9).attrib.update({"startElement": "bicycle", "endElement": "rider"})
        connection(root, 2).set("endConnector", "x")
    def edit_ssv(root):
        root.find("ssv:Parameters/ssv:Parameter[@name='c']", NS).set("name", "trail")
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", ssd=edit_ssd, ssv=edit_ssv,
                 drop=("resources/Rider.fmu",))
    assert problems_of(bad, tmp_path) == [
        "BicycleRider.ssp, resources/parameters.ssv, parameter 'trail': no parameter 'trail' on 'bicycle'",
        "BicycleRider.ssp, component 'rider': FMU resources/Rider.fmu not found in the package",
        "BicycleRider.ssp, connection 1: no component 'bycicle'",
        "BicycleRider.ssp, connection 2: input 'x' on 'rider' is already driven by connection 1",
        "BicycleRider.ssp, connection 4: no output 'rol' on 'bicycle'",
        "BicycleRider.ssp, connection 9: 'steerTorque' on 'bicycle' is an input, not an output",
    ]


def test_failed_read_removes_its_temporary_folder(pair_ssp, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", drop=("resources/Rider.fmu",))
    with pytest.raises(SspError):
        read_ssp(bad)
    assert [p.name for p in tmp_path.iterdir()] == ["BicycleRider.ssp"]


# -- OSP libcosim -----------------------------------------------------------------------------

@pytest.fixture(scope="session")
def run_with_libcosim():
    """cosim.engine.libcosim.run_with_libcosim (libcosimpy is a development dependency)."""
    return pytest.importorskip("cosim.engine.libcosim").run_with_libcosim


def fmpy_run(fmu: Path, parameters: dict[str, float], t_end: float, h: float, names: list[str]) -> np.ndarray:
    """The bicycle alone through cosim.fmi.fmu.Slave; rows at every step, t = 0 included."""
    with Slave.from_fmu(fmu, "bicycle") as s:
        s.setup(0.0)
        s.set(parameters)
        s.exit_initialization()
        rows = [s.get(names)]
        for k in range(round(t_end / h)):
            assert s.do_step(k * h, h).status == "ok"
            rows.append(s.get(names))
    return np.array(rows)


def test_libcosim_runs_the_bicycle_alone(run_with_libcosim, bicycle_fmu, tmp_path):
    params = benchmark(w=1.1, mB=75.0)
    path = write_ssp(tmp_path / "Bicycle.ssp", {"bicycle": bicycle_fmu}, [], params,
                     stop_time=1.0, step_size=0.01)
    names = ["roll", "steer", "x", "yaw", "speed", "w", "mB"]
    t, values = run_with_libcosim(path, 1.0, None, {"bicycle": names},
                                  initial_values={"bicycle": {"roll_start": 0.1, "speed_start": 4.0}})
    np.testing.assert_allclose(t, np.arange(101) * 0.01, rtol=0, atol=1e-15)
    # the .ssv binding reached the FMU: read back, and the motion is that of those parameters
    assert np.all(values["bicycle.w"] == 1.1)
    assert np.all(values["bicycle.mB"] == 75.0)
    assert values["bicycle.roll"][0] == 0.1
    ours = fmpy_run(bicycle_fmu, {**params, "roll_start": 0.1, "speed_start": 4.0}, 1.0, 0.01, names)
    got = np.column_stack([values[f"bicycle.{n}"] for n in names])
    np.testing.assert_allclose(got, ours, rtol=1e-12, atol=1e-12)
    benchmark_run = fmpy_run(bicycle_fmu, {**benchmark(), "roll_start": 0.1, "speed_start": 4.0},
                             1.0, 0.01, ["roll"])
    assert np.max(np.abs(benchmark_run[:, 0] - values["bicycle.roll"])) > 1e-4


def test_libcosim_takes_the_step_from_the_annotation(run_with_libcosim, bicycle_fmu, tmp_path):
    from libcosimpy.CosimExecution import CosimExecution  # noqa: PLC0415 - a dev dependency

    path = write_ssp(tmp_path / "Bicycle.ssp", {"bicycle": bicycle_fmu}, [], stop_time=1.0, step_size=0.025)
    t, _ = run_with_libcosim(path, 0.1, None, {"bicycle": ["roll"]})
    np.testing.assert_allclose(t, [0.0, 0.025, 0.05, 0.075, 0.1], rtol=0, atol=1e-15)
    execution = CosimExecution.from_ssp_file(str(path))  # no step size: libcosim reads the annotation
    assert execution.step(4)
    assert execution.status().current_time == 100_000_000  # 4 x 0.025 s in ns


def jacobi(bicycle: Path, rider: Path, parameters: dict[str, float], start: dict[str, float],
           t_end: float, h: float) -> dict[str, np.ndarray]:
    """The Jacobi coupling by hand: step both from t_k, then pass outputs to inputs."""
    b, r = Slave.from_fmu(bicycle, "bicycle"), Slave.from_fmu(rider, "rider")
    try:
        for s in (b, r):
            s.setup(0.0)
            s.set(parameters)
        b.set(start)
        b.exit_initialization()
        r.exit_initialization()
        rows = []
        for k in range(round(t_end / h) + 1):
            if k:
                assert b.do_step((k - 1) * h, h).status == "ok"
                assert r.do_step((k - 1) * h, h).status == "ok"
            sensed, actuated = b.get(SENSED), r.get(ACTUATED)
            rows.append(sensed + actuated + r.get(["meijaardSum"]))
            r.set(dict(zip(SENSED, sensed, strict=True)))
            b.set(dict(zip(ACTUATED, actuated, strict=True)))
    finally:
        b.free()
        r.free()
    table = np.array(rows)
    names = [f"bicycle.{n}" for n in SENSED] + [f"rider.{n}" for n in ACTUATED] + ["rider.meijaardSum"]
    return {name: table[:, i] for i, name in enumerate(names)}


def test_libcosim_runs_bicycle_and_rider_as_jacobi(run_with_libcosim, pair_ssp, bicycle_fmu, rider_fmu,
                                                   parameters):
    start = {"roll_start": 0.05, "speed_start": 4.5}
    variables = {"bicycle": [*SENSED, *ACTUATED], "rider": [*ACTUATED, "meijaardSum", "roll", "mB"]}
    t, got = run_with_libcosim(pair_ssp, 2.0, 0.01, variables, {"bicycle": start})
    assert len(t) == 201
    ours = jacobi(bicycle_fmu, rider_fmu, parameters, start, 2.0, 0.01)
    for name, values in ours.items():
        np.testing.assert_allclose(got[name], values, rtol=1e-12, atol=1e-12, err_msg=name)
    assert np.ptp(got["rider.steerTorque"]) > 0.5  # the loop is closed: the rider acts
    # the shared parameter set reached the rider too
    assert np.all(got["rider.mB"] == 80.0)
    assert got["rider.meijaardSum"][0] == pytest.approx(sum(parameters.values()), rel=1e-15)
    # an input's sample at t_k is the value it held during the step ending at t_k; at t = 0
    # it already holds the bicycle's initial output (libcosim passed it on in Initialization
    # Mode, where the Bicycle FMU gives its InitialUnknowns)
    assert got["rider.roll"][0] == got["bicycle.roll"][0] == 0.05
    np.testing.assert_array_equal(got["rider.roll"][1:], got["bicycle.roll"][:-1])
    np.testing.assert_array_equal(got["bicycle.steerTorque"][1:], got["rider.steerTorque"][:-1])


def test_libcosim_initial_values_override_the_parameter_set(run_with_libcosim, pair_ssp):
    _, got = run_with_libcosim(pair_ssp, 0.02, 0.01, {"bicycle": ["mB"], "rider": ["mB"]},
                               {"bicycle": {"mB": 70.0}})
    assert list(got["bicycle.mB"]) == [70.0] * 3
    assert list(got["rider.mB"]) == [80.0] * 3


def test_libcosim_run_reports_every_unknown_name(run_with_libcosim, pair_ssp):
    with pytest.raises(CosimError) as err:
        run_with_libcosim(pair_ssp, 0.1, 0.01, {"bicycle": ["rol", "fallen"], "ridr": ["x"]},
                          {"rider": {"gain": 1.0}})
    assert str(err.value).splitlines() == [
        "libcosim: no variable 'rol' on 'bicycle'",
        "libcosim: bicycle.fallen is boolean; only real and integer variables can be recorded",
        "libcosim: no component 'ridr' in BicycleRider.ssp",
        "libcosim: initial value for rider.gain: no variable 'gain' on 'rider'"]


@pytest.mark.parametrize(("stop", "step", "message"), [
    (0.055, 0.01, ("libcosim: stop time 0.055 s is not a whole number of steps of 0.01 s after the "
                  "start time 0.0 s")),
    (1.0, 1e-10, "libcosim: step size 1e-10 s is not a whole number of nanoseconds")])
def test_libcosim_run_rejects_steps_it_cannot_make(run_with_libcosim, pair_ssp, stop, step,
                                                   message):
    with pytest.raises(CosimError, match=f"^{re.escape(message)}$"):
        run_with_libcosim(pair_ssp, stop, step, {"bicycle": ["roll"]})


def test_libcosim_run_validates_the_package_first(run_with_libcosim, pair_ssp, tmp_path):
    bad = tamper(pair_ssp, tmp_path / "BicycleRider.ssp", drop=("resources/Rider.fmu",))
    with pytest.raises(SspError, match=re.escape("FMU resources/Rider.fmu not found")):
        run_with_libcosim(bad, 0.1, 0.01, {"bicycle": ["roll"]})


def test_libcosim_runs_the_real_rider_when_built(run_with_libcosim, fmus, bicycle_fmu, tmp_path):
    """In the test process, after the other libcosim tests (their executions destroyed as they end)."""
    path = write_ssp(tmp_path / "BicycleRider.ssp", {"bicycle": bicycle_fmu, "rider": fmus["Rider"]},
                     CONNECTIONS, benchmark(), ["bicycle", "rider"], 0.0, 1.0, 0.01)
    t, got = run_with_libcosim(path, 1.0, None, {"bicycle": ["roll", "steerTorque"],
                                                 "rider": ["steerTorque", "driveTorque"]})
    assert len(t) == 101
    assert np.all(np.isfinite(got["rider.steerTorque"]))
    np.testing.assert_array_equal(got["bicycle.steerTorque"][1:], got["rider.steerTorque"][:-1])


@pytest.fixture(scope="module")
def real_ssp(fmus, tmp_path_factory) -> Path:
    """Both of the project's FMUs, the lane change's values bound (as dist/BicycleRider.ssp)."""
    from bicycle_fmi import builder

    folder = tmp_path_factory.mktemp("real")
    return builder.write_system(folder, fmus["Bicycle"], fmus["Rider"])


TWICE = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(sys.argv[1])
ex = CosimExecution.from_ssp_file(sys.argv[1])  # the first one destroyed, and its FMUs' folders
print(ex.step(100), ex.status().current_time)
"""


def test_libcosim_makes_the_package_twice_under_one_name_and_steps(run_with_libcosim, real_ssp):
    """libcosim's own loader, as its users write it: the second execution's FMUs run on their own code."""
    done = subprocess.run([sys.executable, "-c", TWICE, str(real_ssp)], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]  # an abort: -6
    assert done.stdout.split() == ["True", "1000000000"]


OLD_ORDER = """
import gc, sys
from cosim.errors import CosimError
import cosim.engine.libcosim as libcosim

held = []
try:  # the unknown names of test_libcosim_run_reports_every_unknown_name, its error (and frames) kept
    libcosim.run_with_libcosim(sys.argv[1], 0.1, 0.01, {"bicycle": ["rol"]})
except CosimError as err:
    held.append(err)
made = libcosim._execution

def made_then_collected(*args):
    execution = made(*args)
    held.clear()
    gc.collect()  # between the second execution's creation and its initialization
    return execution

libcosim._execution = made_then_collected
t, got = libcosim.run_with_libcosim(sys.argv[1], 1.0, None, {"rider": ["steerTorque"]})
print(len(t), got["rider.steerTorque"][-1] == got["rider.steerTorque"][-1])
"""


def test_libcosim_after_a_refused_run_and_a_collection_before_initialization(run_with_libcosim, real_ssp):
    """The order that aborted the test process: a refused run's execution collected while the next starts."""
    done = subprocess.run([sys.executable, "-c", OLD_ORDER, str(real_ssp)], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split() == ["101", "True"]


REFUSED = """
import sys
from cosim.errors import CosimError
from cosim.engine.libcosim import run_with_libcosim
try:
    run_with_libcosim(sys.argv[1], 0.1, 0.01, {"rider": ["steerTorque"]},
                      {"rider": {"targetSpeed": -1.0, "maneuver": 9}, "bicycle": {"roll_start": 2.0}})
except CosimError as err:
    print(err)
"""


def test_libcosim_is_not_given_values_the_fmus_would_refuse_in_its_initialization(run_with_libcosim, real_ssp):
    """An fmi2Error in libcosim's initialization ends its process: such values are refused before, all at once."""
    done = subprocess.run([sys.executable, "-c", REFUSED, str(real_ssp)], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.splitlines()
    assert [line.split(":", 2)[1].strip() for line in lines] == [
        "the initial value rider.targetSpeed = -1.0", "the initial value rider.maneuver = 9",
        "the initial value bicycle.roll_start = 2.0"]
    assert all("an FMU error in its initialization aborts it" in line for line in lines)
    assert "outside the declared min" in lines[0] and "outside the declared" in lines[1]
