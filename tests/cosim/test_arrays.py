"""FMI 3.0 array variables: connected whole or by element, recorded, settable."""

import pytest
from support import make_ssp

import cosim
from cosim.errors import SimulationError

NS = (
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
)


def gain(name: str, bindings: str = "") -> str:
    return (
        f'<ssd:Component name="{name}" source="resources/gain3.fmu"><ssd:Connectors>'
        '<ssd:Connector name="u" kind="input"><ssc:Float64/><ssc:Dimension size="2"/></ssd:Connector>'
        '<ssd:Connector name="y" kind="output"><ssc:Float64/><ssc:Dimension size="2"/></ssd:Connector>'
        f"</ssd:Connectors>{bindings}</ssd:Component>"
    )


def system(tmp_path, fmu, connections: str, name: str, extra: str = "", bindings: str = "") -> object:
    text = (
        f'<?xml version="1.0"?><ssd:SystemStructureDescription {NS} name="arr" version="2.0">'
        f'<ssd:System name="arr"><ssd:Elements>{gain("a", bindings)}{gain("b")}{extra}</ssd:Elements>'
        f"<ssd:Connections>{connections}</ssd:Connections></ssd:System>"
        '<ssd:DefaultExperiment startTime="0" stopTime="0.3"/></ssd:SystemStructureDescription>'
    )
    return make_ssp(tmp_path / name, text, {"gain3": fmu})


def test_array_output_feeds_array_input_whole(tmp_path, cfmu):
    fmu = cfmu("gain3", 3, me=False)
    # an SSV array value (SSP 2.0: a space-separated list, row-major)
    bind = (
        '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="2.0" '
        'name="p"><ssv:Parameters><ssv:Parameter name="A"><ssv:Float64 value="2 0 0 3"/>'
        '<ssc:Dimension size="4"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>'
        "</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>"
    )
    ssp = system(
        tmp_path,
        fmu,
        '<ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>',
        "whole",
        bindings=bind,
    )
    r = cosim.simulate(ssp, params={"a.u": "1 2"}, step_size=0.1)
    # a.y = diag(2, 3) (1, 2) = (2, 6); b.y = [[1 2] [3 4]] (2, 6) = (14, 30)
    assert (r["a.y[1]"][-1], r["a.y[2]"][-1]) == (2.0, 6.0)
    assert (r["b.y[1]"][-1], r["b.y[2]"][-1]) == (14.0, 30.0)
    assert r["b.total"][-1] == 44.0
    # locals and parameters that are arrays are recorded element by element on request
    r2 = cosim.simulate(ssp, record=["a.A"], step_size=0.1)
    assert [r2[f"a.A[{i}]"][-1] for i in range(1, 5)] == [2.0, 0.0, 0.0, 3.0]


def test_one_element_feeds_a_scalar_input(tmp_path, cfmu, fmus):
    fmu = cfmu("gain3", 3, me=False)
    lin = (
        '<ssd:Component name="lin" source="resources/linear.fmu"><ssd:Connectors>'
        '<ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector></ssd:Connectors></ssd:Component>'
    )
    conns = (
        '<ssd:Connection startElement="a" startConnector="y" startIndices="2" endElement="lin" '
        'endConnector="u"/>'
    )
    text = (
        f'<?xml version="1.0"?><ssd:SystemStructureDescription {NS} name="el" version="2.0">'
        f'<ssd:System name="el"><ssd:Elements>{gain("a")}{lin}</ssd:Elements>'
        f"<ssd:Connections>{conns}</ssd:Connections></ssd:System></ssd:SystemStructureDescription>"
    )
    ssp = make_ssp(tmp_path / "el", text, {"gain3": fmu, "linear": fmus["linear"]})
    r = cosim.simulate(ssp, params={"a.u": [1.0, 1.0], "lin.k": 10.0}, step_size=0.1)
    assert r["lin.y"][-1] == pytest.approx(10.0 * 7.0)  # y[2] = 3 + 4


def test_array_of_another_shape_is_refused_clearly(tmp_path, cfmu):
    fmu = cfmu("gain3", 3, me=False)
    ssp = system(
        tmp_path,
        fmu,
        '<ssd:Connection startElement="a" startConnector="A" endElement="b" endConnector="u"/>',
        "shape",
    )
    with pytest.raises(SimulationError, match=r"4 value.*to 2.*same shape"):
        cosim.simulate(ssp)


def test_array_parameter_needs_its_size(cfmu):
    from cosim.errors import UsageError

    with pytest.raises(UsageError, match="2 element"):
        cosim.simulate(cfmu("gain3", 3, me=False), params={"gain3.u": "1 2 3"})
