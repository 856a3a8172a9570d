"""SSPs as other tools write them: SSP 2.0, system connectors, OMSimulator's and OSP's habits.

Each SSD below is shaped after files those tools publish (OMSimulator's testsuite, libcosim's
and Vico's test data), written here with cosim's own test FMUs.
"""

import json

import numpy as np
import pytest
from support import make_ssp

import cosim
from cosim.cli.main import main
from cosim.errors import SspError

NS = (
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
    'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
    'xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"'
)


def ssd(body: str, version: str = "1.0", extra: str = "", name: str = "x") -> str:
    return (
        f'<?xml version="1.0"?>\n<ssd:SystemStructureDescription {NS} {extra} name="{name}" '
        f'version="{version}">'
        f"{body}</ssd:SystemStructureDescription>"
    )


def lin(name: str = "lin", extra: str = "") -> str:
    return (
        f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="resources/linear.fmu">'
        '<ssd:Connectors><ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="y" kind="output"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="k" kind="parameter"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="b" kind="parameter"><ssc:Real/></ssd:Connector></ssd:Connectors>'
        f"{extra}</ssd:Component>"
    )


SSV_ROOT = (
    '<?xml version="1.0"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
    ' version="1.0" name="p"><ssv:Parameters>'
    '<ssv:Parameter name="T_cref"><ssv:Real value="0.5"/></ssv:Parameter>'
    '<ssv:Parameter name="k_cref"><ssv:Real value="3"/></ssv:Parameter>'
    "</ssv:Parameters></ssv:ParameterSet>"
)


def oms_system(tmp_path, fmus, name="oms"):
    """OMSimulator's import_export_parameters shape: top-level connectors, startElement="", a nested
    system with connectors only, parameters set on system connectors by a root-level SSV."""
    body = (
        '<ssd:System name="co_sim"><ssd:Connectors>'
        '<ssd:Connector name="Input_cref" kind="input"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="Output_cref" kind="output"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="T_cref" kind="parameter"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="k_cref" kind="parameter"><ssc:Real/></ssd:Connector>'
        "</ssd:Connectors>"
        '<ssd:ParameterBindings><ssd:ParameterBinding source="resources/root.ssv"/></ssd:ParameterBindings>'
        '<ssd:Elements><ssd:System name="foo"><ssd:Connectors>'
        '<ssd:Connector name="F_cref" kind="parameter"><ssc:Real/></ssd:Connector></ssd:Connectors>'
        '<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations>'
        "<oms:SimulationInformation>"
        '<oms:VariableStepSolver description="cvode" relativeTolerance="0.0001"/>'
        "</oms:SimulationInformation></oms:Annotations></ssc:Annotation></ssd:Annotations></ssd:System>"
        f"{lin()}</ssd:Elements>"
        "<ssd:Connections>"
        '<ssd:Connection startElement="" startConnector="T_cref" endElement="lin" endConnector="b"/>'
        '<ssd:Connection startElement="" startConnector="k_cref" endElement="lin" endConnector="k"/>'
        '<ssd:Connection startElement="" startConnector="Input_cref" endElement="lin" endConnector="u"/>'
        '<ssd:Connection startElement="lin" startConnector="y" endElement="" endConnector="Output_cref"/>'
        "</ssd:Connections>"
        '<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations>'
        "<oms:SimulationInformation>"
        '<oms:FixedStepMaster description="oms-ma" stepSize="0.001000" absoluteTolerance="0.000100" '
        'relativeTolerance="0.000100"/></oms:SimulationInformation></oms:Annotations></ssc:Annotation>'
        "</ssd:Annotations></ssd:System>"
        '<ssd:DefaultExperiment startTime="0.000000" stopTime="1.000000"/>'
    )
    text = ssd(body, extra='xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"',
               name="import_export_parameters")  # fmt: skip
    return make_ssp(tmp_path / name, text, {"linear": fmus["linear"]}, {"resources/root.ssv": SSV_ROOT})


def test_system_connectors_feed_and_record(tmp_path, fmus):
    ssp = oms_system(tmp_path, fmus)
    s = cosim.load(ssp)
    assert s.ssd.master.base_step == pytest.approx(0.001)  # OMSimulator's FixedStepMaster
    assert set(s.system_inputs) == {"Input_cref", "T_cref", "k_cref"}
    r = cosim.simulate(ssp, params={"co_sim.Input_cref": 2.0})
    # y = k*u + b with k, b from the system's parameter connectors (SSV at the root)
    assert r["co_sim.Output_cref"][-1] == pytest.approx(3 * 2.0 + 0.5)
    assert r["lin.y"][-1] == pytest.approx(6.5)
    assert r["co_sim.T_cref"][-1] == pytest.approx(0.5)
    r2 = cosim.simulate(ssp, params={"co_sim.k_cref": 10.0, "co_sim.Input_cref": 1.0})  # --param wins
    assert r2["co_sim.Output_cref"][-1] == pytest.approx(10.5)


def test_system_input_from_a_table(tmp_path, fmus):
    ssp = oms_system(tmp_path, fmus, "omsin")
    table = (np.array([0.0, 1.0]), np.array([0.0, 1.0]))  # a ramp on the system input
    r = cosim.simulate(ssp, inputs={"co_sim.Input_cref": table}, stop_time=1.0)
    t, y = r["co_sim.time"], r["co_sim.Output_cref"]
    # co-simulation holds the input over each step: y(t_k+1) = k * u(t_k) + b
    assert y[0] == pytest.approx(0.5)
    assert np.allclose(y[1:], 3 * t[:-1] + 0.5, atol=1e-9)


def test_cli_record_and_csv_of_system_outputs(tmp_path, fmus):
    ssp = oms_system(tmp_path, fmus, "omscli")
    out = tmp_path / "r.csv"
    assert main(["run", str(ssp), "--param", "co_sim.Input_cref=1", "-o", str(out), "--interval", "0.5"]) == 0
    header = out.read_text().splitlines()[0]
    assert '"co_sim.Output_cref"' in header
    assert out.read_text().splitlines()[-1].endswith("3.5") or "3.5" in out.read_text().splitlines()[-1]


def test_reversed_connection_follows_the_kinds(tmp_path, fmus):
    body = (
        '<ssd:System name="s"><ssd:Elements>'
        f"{lin('a')}{lin('b')}</ssd:Elements><ssd:Connections>"
        # written from the input to the output: SSP gives start and end no direction
        '<ssd:Connection startElement="b" startConnector="u" endElement="a" endConnector="y"/>'
        "</ssd:Connections></ssd:System>"
    )
    ssp = make_ssp(tmp_path / "rev", ssd(body), {"linear": fmus["linear"]})
    r = cosim.simulate(ssp, params={"a.u": 2.0, "a.k": 3.0, "b.k": 2.0})
    assert r["b.y"][-1] == pytest.approx(12.0)


def test_ssp_2_0_reads_runs_and_validates(tmp_path, fmus, capsys):
    body = (
        '<ssd:System name="s"><ssd:Elements>'
        '<ssd:Component name="a" source="resources/linear.fmu" implementation="any">'
        '<ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Float64 unit="m"/>'
        '<ssd:ConnectorGeometry x="1" y="0.5"/></ssd:Connector></ssd:Connectors>'
        '<ssd:Annotations><ssc:Annotation type="com.example">some text <x:note xmlns:x="urn:x"/>'
        "</ssc:Annotation>"
        "</ssd:Annotations></ssd:Component>"
        '<ssd:Component name="b" source="resources/linear.fmu"><ssd:Connectors>'
        '<ssd:Connector name="u" kind="input"><ssc:Float64 unit="m"/></ssd:Connector></ssd:Connectors>'
        "</ssd:Component></ssd:Elements>"
        '<ssd:Connections><ssd:Connection startElement="a" startConnector="y" endElement="b" '
        'endConnector="u"/>'
        "</ssd:Connections></ssd:System>"
        '<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit></ssd:Units>'
        '<ssd:DefaultExperiment startTime="0" stopTime="1"/>'
    )
    ssp = make_ssp(tmp_path / "v2", ssd(body, version="2.0"), {"linear": fmus["linear"]})
    r = cosim.simulate(ssp, params={"a.u": 1.5, "b.k": 2.0})
    assert r["b.y"][-1] == pytest.approx(3.0)
    assert main(["validate", str(ssp), "--strict", "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["warnings"] == [] and report["problems"] == []


def test_schema_problems_of_a_foreign_file_are_warnings(tmp_path, fmus, capsys):
    body = (
        '<ssd:System name="s"><ssd:Elements>'
        '<ssd:Component name="a" source="resources/linear.fmu"><ssd:Bogus/></ssd:Component>'
        "</ssd:Elements></ssd:System>"
    )
    for version in ("1.0", "2.0"):
        ssp = make_ssp(tmp_path / f"w{version}", ssd(body, version=version), {"linear": fmus["linear"]})
        assert cosim.simulate(ssp).result.success  # read and run anyway
        assert main(["validate", str(ssp), "--format", "json"]) == 0
        report = json.loads(capsys.readouterr().out)
        codes = [w["code"] for w in report["warnings"]]
        assert "schema" in codes
        text = " ".join(w["message"] for w in report["warnings"])
        assert ("SSP 1.0 schema" if version == "1.0" else "SSP 2.0 structure check") in text
        assert main(["validate", str(ssp), "--strict"]) == 1
        capsys.readouterr()


def test_undeclared_namespace_prefix_is_read_with_a_warning(tmp_path, fmus):
    """libcosim's Gunnerus example: an osp: prefix used in an annotation but never declared."""
    body = (
        '<ssd:System name="gunnerus"><ssd:Annotations><ssc:Annotation type="org.open-simulation-platform">'
        '<osp:SimulationInformation><osp:FixedStepMaster description="FixedStepAlgorithm" stepSize="0.05"/>'
        "</osp:SimulationInformation></ssc:Annotation></ssd:Annotations>"
        f"<ssd:Elements>{lin()}</ssd:Elements><ssd:Connections></ssd:Connections></ssd:System>"
    )
    ssp = make_ssp(tmp_path / "osp", ssd(body), {"linear": fmus["linear"]})
    s = cosim.load(ssp)
    assert s.ssd.master.base_step == pytest.approx(0.05)
    assert any("osp" in w and "not defined" in w for w in s.ssd.warnings)
    r = cosim.simulate(ssp)
    assert r["lin.time"][1] == pytest.approx(0.05)


def test_ssm_entry_with_empty_source_maps_nothing(tmp_path, fmus):
    ssm = (
        '<?xml version="1.0"?><ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructure'
        'ParameterMapping" version="1.0">'
        '<ssm:MappingEntry source="" target="lin.b"/>'  # OMSimulator's template: fill in the source
        '<ssm:MappingEntry source="gain" target="lin.k"/>'
        "</ssm:ParameterMapping>"
    )
    ssv = SSV_ROOT.replace("T_cref", "offset").replace("k_cref", "gain")
    body = (
        '<ssd:System name="s"><ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv">'
        '<ssd:ParameterMapping source="resources/p.ssm"/></ssd:ParameterBinding></ssd:ParameterBindings>'
        f"<ssd:Elements>{lin()}</ssd:Elements></ssd:System>"
    )
    ssp = make_ssp(tmp_path / "ssm", ssd(body), {"linear": fmus["linear"]},
                   {"resources/p.ssv": ssv, "resources/p.ssm": ssm})  # fmt: skip
    s = cosim.load(ssp)
    assert [(a.port.name, a.value) for a in s.parameters] == [("lin.k", 3.0)]  # 'offset' is unmapped
    assert any("empty source" in w for w in s.warnings)
    r = cosim.simulate(ssp, params={"lin.u": 1.0})
    assert r["lin.y"][-1] == pytest.approx(3.0)


def test_signal_dictionary_carries_a_signal(tmp_path, fmus):
    body = (
        '<ssd:System name="s"><ssd:Elements>'
        f"{lin('a')}{lin('b')}"
        '<ssd:SignalDictionaryReference name="busref" dictionary="bus"><ssd:Connectors>'
        '<ssd:Connector name="sig" kind="inout"><ssc:Real/></ssd:Connector></ssd:Connectors>'
        "</ssd:SignalDictionaryReference></ssd:Elements>"
        "<ssd:Connections>"
        '<ssd:Connection startElement="a" startConnector="y" endElement="busref" endConnector="sig"/>'
        '<ssd:Connection startElement="busref" startConnector="sig" endElement="b" endConnector="u"/>'
        "</ssd:Connections>"
        '<ssd:SignalDictionaries><ssd:SignalDictionary name="bus"><ssb:SignalDictionary version="1.0">'
        '<ssb:DictionaryEntry name="sig"><ssc:Real/></ssb:DictionaryEntry></ssb:SignalDictionary>'
        "</ssd:SignalDictionary></ssd:SignalDictionaries></ssd:System>"
    )
    ssp = make_ssp(tmp_path / "dict", ssd(body), {"linear": fmus["linear"]})
    r = cosim.simulate(ssp, params={"a.u": 2.0, "b.k": 5.0})
    assert r["b.y"][-1] == pytest.approx(10.0)


def test_component_that_is_another_ssd(tmp_path, fmus):
    inner = ssd(
        '<ssd:System name="inner"><ssd:Connectors>'
        '<ssd:Connector name="in" kind="input"><ssc:Real/></ssd:Connector>'
        '<ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>'
        f"<ssd:Elements>{lin()}</ssd:Elements><ssd:Connections>"
        '<ssd:Connection startConnector="in" endElement="lin" endConnector="u"/>'
        '<ssd:Connection startElement="lin" startConnector="y" endConnector="out"/>'
        "</ssd:Connections></ssd:System>"
    )
    outer = ssd(
        '<ssd:System name="outer"><ssd:Elements>'
        f"{lin('src')}"
        '<ssd:Component name="sub" type="application/x-ssp-definition" source="inner.ssd"/>'
        '</ssd:Elements><ssd:Connections><ssd:Connection startElement="src" startConnector="y" '
        'endElement="sub" endConnector="in"/></ssd:Connections></ssd:System>'
    )
    ssp = make_ssp(tmp_path / "nest", outer, {"linear": fmus["linear"]}, {"inner.ssd": inner})
    s = cosim.load(ssp)
    assert "sub.lin" in s.components
    r = cosim.simulate(ssp, params={"src.u": 2.0, "sub.lin.k": 4.0})
    assert r["sub.lin.y"][-1] == pytest.approx(8.0)


def test_component_without_source_is_refused_clearly(tmp_path, fmus):
    body = '<ssd:System name="s"><ssd:Elements><ssd:Component name="ghost"/></ssd:Elements></ssd:System>'
    ssp = make_ssp(tmp_path / "ghost", ssd(body, version="2.0"), {})
    with pytest.raises(SspError, match=r"ghost.*no source attribute.*placeholder"):
        cosim.load(ssp)


def test_undefined_unit_passes_values_with_a_warning(tmp_path, fmus):
    body = (
        '<ssd:System name="s"><ssd:Elements>'
        '<ssd:Component name="a" source="resources/linear.fmu"><ssd:Connectors>'
        '<ssd:Connector name="y" kind="output"><ssc:Real unit="furlong"/></ssd:Connector></ssd:Connectors>'
        "</ssd:Component>"
        '<ssd:Component name="b" source="resources/linear.fmu"><ssd:Connectors>'
        '<ssd:Connector name="u" kind="input"><ssc:Real unit="m"/></ssd:Connector></ssd:Connectors>'
        "</ssd:Component></ssd:Elements><ssd:Connections>"
        '<ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>'
        "</ssd:Connections></ssd:System>"
    )
    ssp = make_ssp(tmp_path / "unit", ssd(body), {"linear": fmus["linear"]})
    s = cosim.load(ssp)
    assert any("furlong" in w for w in s.warnings)
    assert cosim.simulate(ssp, params={"a.u": 2.0})["b.y"][-1] == pytest.approx(2.0)
