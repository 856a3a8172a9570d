"""OSP-IS and libcosim's system files: read, checked and written.

Systems are written here in the shapes OSP's own repositories use (libcosim's test data and
the demo cases: groups nested in Generic ones, the MSMI namespaces, the older
ScalarConnection form), on the C test FMUs; their results are checked against the same
system as an SSD, and the checks against the defects the public files carry.
"""

import json
import shutil
import zipfile

import numpy as np
import pytest
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.contracts import validate
from cosim.errors import SspError
from cosim.fmi import load_model
from cosim.osp import read_model_description, read_osp
from cosim.osp.check import GroupChecker
from cosim.osp.export import describe
from cosim.replace import parse_replacements

NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
MD = "https://open-simulation-platform.com/OspModelDescription/1.0.1"


@pytest.fixture(scope="module")
def grasp_ssp(tmp_path_factory, product_fmus):
    from conftest import REPO

    fmu_dir = next(iter(product_fmus.values())).parent
    return pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path_factory.mktemp("g") / "grasp.ssp")


def system(folder, fmus, body, version='version="0.1"', head=""):
    folder.mkdir(parents=True, exist_ok=True)
    for name, src in fmus.items():
        shutil.copyfile(src, folder / f"{name}.fmu")
    (folder / "OspSystemStructure.xml").write_text(
        f'<?xml version="1.0" encoding="utf-8"?>\n<OspSystemStructure xmlns="{NS}" {version}>\n{head}{body}'
        "</OspSystemStructure>\n"
    )
    return folder


def description(folder, model, groups, units=""):
    (folder / f"{model}_OspModelDescription.xml").write_text(
        f'<?xml version="1.0" encoding="utf-8"?>\n<OspModelDescription xmlns="{MD}" version="1.0">'
        f"{units}<VariableGroups>{groups}</VariableGroups></OspModelDescription>\n"
    )


@pytest.fixture()
def oscillator(tmp_path, cfmu):
    return {
        "s1": cfmu("oscillator_s1", me=False, define={"CS_SUBSTEP": "1e-4"}),
        "s2": cfmu("oscillator_s2", me=False, define={"CS_SUBSTEP": "1e-4"}),
    }


def _describe_oscillator(folder, s1="oscillator_s1", s2="oscillator_s2"):
    description(
        folder,
        s1,
        '<Generic name="mass2"><LinearDisplacement name="x"><Variable ref="x2" unit="m"/></LinearDisplacement>'
        '<LinearVelocity name="v"><Variable ref="v2" unit="m/s"/></LinearVelocity></Generic>'
        '<Force name="coupling"><Variable ref="F" unit="N"/></Force>',
    )
    description(
        folder,
        s2,
        '<Generic name="state"><Generic name="x"><Variable ref="x2" unit="m"/></Generic>'
        '<Generic name="v"><Variable ref="v2" unit="m/s"/></Generic></Generic>'
        '<Force name="push"><Variable ref="F" unit="N"/></Force>',
    )


OSC = """<StartTime>0.0</StartTime><EndTime>1.0</EndTime><BaseStepSize>0.001</BaseStepSize>
<Algorithm>fixedStep</Algorithm>
<Simulators><Simulator name="s1" source="s1.fmu"/><Simulator name="s2" source="s2.fmu"/></Simulators>
<Functions><LinearTransformation name="scale" factor="2.0" offset="0.5"/><Sum name="total" inputCount="2"/>
</Functions>
<Connections>
<VariableGroupConnection><VariableGroup simulator="s2" name="state"/><VariableGroup simulator="s1" name="mass2"/>
</VariableGroupConnection>
<VariableGroupConnection><VariableGroup simulator="s1" name="coupling"/><VariableGroup simulator="s2" name="push"/>
</VariableGroupConnection>
<SignalConnection><Variable simulator="s1" name="x1"/><Signal function="total" name="in[0]"/></SignalConnection>
<SignalConnection><Variable simulator="s2" name="x2"/><Signal function="total" name="in[1]"/></SignalConnection>
<SignalConnection><Variable simulator="s1" name="v1"/><Signal function="scale" name="in"/></SignalConnection>
</Connections>
"""


def test_an_osp_system_with_groups_and_functions_runs_as_its_ssd_does(tmp_path, oscillator):
    folder = system(tmp_path / "osc", oscillator, OSC)
    _describe_oscillator(folder)
    assert validate(folder).ok, validate(folder).to_text()
    osp = cosim.simulate(folder)
    comps = [Comp("s1", "s1"), Comp("s2", "s2")]
    s = ' suppressUnitConversion="true"'
    conns = [connection_xml("s1.F", "s2.F", s), connection_xml("s2.x2", "s1.x2", s), connection_xml("s2.v2", "s1.v2", s)]
    ssp = make_ssp(tmp_path / "osc_ssd", ssd_text("osc", comps, conns, stop=1.0, master='baseStepSize="0.001"'),
                   oscillator)  # fmt: skip
    ref = cosim.simulate(ssp)
    # the groups paired by position: the same couplings, the same bits
    np.testing.assert_array_equal(osp["s1.x1"], ref["s1.x1"])
    np.testing.assert_array_equal(osp["s2.x2"], ref["s2.x2"])
    # libcosim's functions, at every step
    np.testing.assert_allclose(osp["total.out"], osp["s1.x1"] + osp["s2.x2"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(osp["scale.out"], 2.0 * osp["s1.v1"] + 0.5, rtol=0, atol=1e-12)
    assert osp["s1.time"][-1] == pytest.approx(1.0)  # the EndTime


def test_a_vector_sum_adds_groups_element_by_element(tmp_path, oscillator, cfmu):
    fmus = {**oscillator, "b": cfmu("bracket", me=False)}
    body = (
        "<BaseStepSize>0.01</BaseStepSize><Simulators>"
        '<Simulator name="s1" source="s1.fmu"/><Simulator name="s2" source="s2.fmu"/>'
        '<Simulator name="b" source="b.fmu"/></Simulators>'
        '<Functions><VectorSum name="sum" inputCount="2" dimension="2"/></Functions><Connections>'
        '<SignalGroupConnection><VariableGroup simulator="s1" name="own"/><SignalGroup function="sum" name="in[0]"/>'
        "</SignalGroupConnection>"
        '<SignalGroupConnection><VariableGroup simulator="s2" name="own"/><SignalGroup function="sum" name="in[1]"/>'
        "</SignalGroupConnection>"
        '<SignalGroupConnection><SignalGroup function="sum" name="out"/><VariableGroup simulator="b" name="u"/>'
        "</SignalGroupConnection></Connections>"
    )
    folder = system(tmp_path / "vs", fmus, body, head="<EndTime>0.5</EndTime>")
    description(folder, "oscillator_s1", '<Generic name="own"><Variable ref="x1"/><Variable ref="v1"/></Generic>')
    description(folder, "oscillator_s2", '<Generic name="own"><Variable ref="x2"/><Variable ref="v2"/></Generic>')
    description(folder, "bracket", '<Generic name="u"><Variable ref="u[1]"/><Variable ref="u[2]"/></Generic>')
    res = cosim.simulate(folder)
    np.testing.assert_allclose(res["sum.out[0]"], res["s1.x1"] + res["s2.x2"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(res["sum.out[1]"], res["s1.v1"] + res["s2.v2"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(res["b.outputs[1]"], 2 * res["sum.out[0]"], rtol=0, atol=1e-15)  # b doubles


def test_the_older_msmi_form_of_the_demo_cases_is_read_with_a_schema_warning(tmp_path, oscillator):
    body = (
        "<BaseStepSize>0.01</BaseStepSize><Simulators><Simulator name=\"Mass one\" source=\"s1.fmu\"/>"
        '<Simulator name="Mass two" source="s2.fmu"/></Simulators><PlugSocketConnections/><BondConnections/>'
        "<VariableConnections>"
        '<ScalarConnection><Source simulator="Mass one" endpoint="F"/><Target simulator="Mass two" endpoint="F"/>'
        "</ScalarConnection>"
        '<ScalarConnection><Source simulator="Mass two" endpoint="x2"/><Target simulator="Mass one" endpoint="x2"/>'
        "</ScalarConnection></VariableConnections>"
    )
    folder = system(tmp_path / "old", oscillator, body, version="")
    ssd = read_osp(folder)
    assert not ssd.problems and len(ssd.system.connections) == 2
    assert any("no version attribute" in p for p in ssd.schema_problems)
    assert any("older MSMI format" in p for p in ssd.schema_problems)
    assert validate(folder).ok and not validate(folder, strict=True).ok
    res = cosim.simulate(folder, stop_time=0.2)
    assert res["Mass two.x2"][-1] > 0  # mass 2 pushed by the coupling spring


def test_validate_names_every_defect_of_a_system_and_its_descriptions_at_once(tmp_path, oscillator):
    body = (
        "<BaseStepSize>0.01</BaseStepSize><Simulators><Simulator name=\"s1\" source=\"s1.fmu\"/>"
        '<Simulator name="s2" source="s2.fmu"/></Simulators><Connections>'
        '<VariableGroupConnection><VariableGroup simulator="s2" name="state"/>'
        '<VariableGroup simulator="s1" name="short"/></VariableGroupConnection>'
        '<VariableGroupConnection><VariableGroup simulator="s1" name="coupling"/>'
        '<VariableGroup simulator="s2" name="torque"/></VariableGroupConnection>'
        '<VariableGroupConnection><VariableGroup simulator="s2" name="position"/>'
        '<VariableGroup simulator="s1" name="speed"/></VariableGroupConnection>'
        '<VariableGroupConnection><VariableGroup simulator="s2" name="nowhere"/>'
        '<VariableGroup simulator="s1" name="coupling"/></VariableGroupConnection>'
        "</Connections>"
    )
    folder = system(tmp_path / "bad", oscillator, body)
    description(
        folder,
        "oscillator_s1",
        '<Generic name="short"><Variable ref="x2"/></Generic>'
        '<Force name="coupling"><Variable ref="F" unit="N"/></Force>'
        '<LinearVelocity name="speed"><Variable ref="v2" unit="m/s"/></LinearVelocity>'
        '<LinearMechanicalPort name="port"><Force name="f"><Variable ref="F"/></Force>'
        '<LinearVelocity name="v"><Variable ref="v1"/></LinearVelocity></LinearMechanicalPort>'
        '<Force name="ghost"><Variable ref="no_such_variable"/></Force>',
        units='<UnitDefinitions><Unit name="m"><BaseUnit kg="1" m="1"/></Unit></UnitDefinitions>',
    )
    description(
        folder,
        "oscillator_s2",
        '<Generic name="state"><Variable ref="x2"/><Variable ref="v2"/></Generic>'
        '<Torque name="torque"><Variable ref="F" unit="N"/></Torque>'
        '<LinearDisplacement name="position"><Variable ref="x2" unit="m"/></LinearDisplacement>',
    )
    code = main(["validate", str(folder), "--format", "json"])
    assert code == 1
    report = validate(folder)
    text = " | ".join(p.message for p in report.problems)
    assert "s2:state -> s1:short: the groups differ in size" in text
    assert "a Force is connected to a Torque" in text
    assert "v2 is in m (m)" in text or "incompatible units" in text
    assert "'s2' has no variable group 'nowhere'" in text
    assert "unit 'm' is defined as kg.m" in text
    assert "its Force and its LinearVelocity are both output" in text
    assert "'no_such_variable' is not in the FMU" in text
    assert all("OspSystemStructure.xml" in p.message or "_OspModelDescription.xml" in p.message
               for p in report.problems)  # fmt: skip
    # running it refuses what cannot be connected, naming it
    with pytest.raises(SspError, match="differ in size"):
        cosim.load(folder)


def test_a_system_without_descriptions_for_its_groups_says_where_it_looked(tmp_path, oscillator):
    folder = system(tmp_path / "nomd", oscillator, OSC)
    with pytest.raises(SspError, match=r"oscillator_s2_OspModelDescription\.xml beside its FMU"):
        cosim.load(folder)


def test_ecco_runs_under_the_adaptive_master_with_its_configuration(tmp_path, oscillator):
    ecco = OSC.replace("<Algorithm>fixedStep</Algorithm>", "<Algorithm>ecco</Algorithm>").replace(
        "</Connections>",
        "</Connections><EccoConfiguration><SafetyFactor>0.9</SafetyFactor><StepSize>0.001</StepSize>"
        "<MinimumStepSize>0.0001</MinimumStepSize><MaximumStepSize>0.02</MaximumStepSize>"
        "<MinimumChangeRate>0.2</MinimumChangeRate><MaximumChangeRate>1.5</MaximumChangeRate>"
        "<ProportionalGain>0.2</ProportionalGain><IntegralGain>0.15</IntegralGain>"
        "<RelativeTolerance>1e-4</RelativeTolerance><AbsoluteTolerance>1e-6</AbsoluteTolerance>"
        "</EccoConfiguration>",
    )
    folder = system(tmp_path / "ecco", oscillator, ecco)
    _describe_oscillator(folder)
    ssd = read_osp(folder)
    assert ssd.master.algorithm == "adaptive" and ssd.master.coupling.step_rtol == 1e-4
    assert any("ECCO" in w for w in ssd.warnings)
    res = cosim.simulate(folder)
    steps = np.diff(res["s2.time"])
    assert steps.max() <= 0.02 + 1e-12 and steps[:-1].min() >= 1e-4 - 1e-12  # the configuration's bounds
    assert res["s2.time"][-1] == pytest.approx(1.0)


def test_our_fmus_carry_descriptions_that_check_against_them(product_fmus):
    for name, fmu in product_fmus.items():
        model = load_model(fmu)
        beside = fmu.parent / f"{model.model_name}_OspModelDescription.xml"
        assert beside.is_file(), name
        md = read_model_description(beside)
        with zipfile.ZipFile(fmu) as zf:
            assert zf.read("extra/com.opensimulationplatform/OspModelDescription.xml") == beside.read_bytes()
        problems, contract = [], []
        GroupChecker(beside, {name: model}, {name: md}, problems, contract)
        assert problems == [] and contract == [], (name, problems, contract)
    hydro = read_model_description(product_fmus["hydrodynamics"].with_name("hydrodynamics_OspModelDescription.xml"))
    nu = hydro.find("nu")
    assert [g.kind for g in nu.groups] == ["LinearVelocity", "AngularVelocity"]
    assert [v.axis for v in nu.groups[0].variables] == ["x", "y", "z"]
    arm = read_model_description(product_fmus["arm"].with_name("arm_OspModelDescription.xml"))
    assert [g.kind for g in arm.find("tau_arm").groups] == ["Force", "Torque"]  # the arm's reaction


def test_describe_groups_by_stem_quantity_and_causality(product_fmus):
    text = describe(load_model(product_fmus["vehicle_controller"]))
    assert '<Force name="tau.force"><Variable ref="tau.X" unit="N" axis="x"/>' in text
    assert '<Torque name="tau.torque"><Variable ref="tau.K" unit="N.m" axis="x"/>' in text


def test_the_grasp_exports_to_osp_and_runs_there_as_it_does_in_its_ssp(tmp_path, grasp_ssp):
    out = tmp_path / "grasp_osp"
    assert main(["export-osp", str(grasp_ssp), str(out)]) == 0
    assert validate(out).ok, validate(out).to_text()
    assert (out / "fmus" / "arm_OspModelDescription.xml").is_file()  # where libcosim looks
    ssp = cosim.simulate(grasp_ssp, stop_time=20.0, seed=2)
    osp = cosim.simulate(out, stop_time=20.0, seed=2)
    for v in ("hydrodynamics.eta.x", "hydrodynamics.eta.z", "ins.eta_hat.x", "arm.q[1]"):
        np.testing.assert_array_equal(osp[v], ssp[v], err_msg=v)


def test_an_exported_connection_that_converts_becomes_a_linear_transformation(tmp_path, oscillator):
    comps = [Comp("s1", "s1"), Comp("s2", "s2")]
    lt = '<ssc:LinearTransformation factor="0.5" offset="0.25"/>'
    conns = [connection_xml("s1.F", "s2.F", ' suppressUnitConversion="true"', inner=lt),
             connection_xml("s2.x2", "s1.x2", ' suppressUnitConversion="true"')]  # fmt: skip
    ssp = make_ssp(tmp_path / "lt", ssd_text("lt", comps, conns, stop=0.5, master='baseStepSize="0.01"'), oscillator)
    out = tmp_path / "lt_osp"
    assert main(["export-osp", str(ssp), str(out)]) == 0
    assert '<LinearTransformation name="convert_1_s2_F" factor="0.5" offset="0.25"/>' in (
        out / "OspSystemStructure.xml"
    ).read_text()
    a, b = cosim.simulate(ssp), cosim.simulate(out)
    np.testing.assert_array_equal(a["s2.x2"], b["s2.x2"])


def test_a_supplier_fmu_fits_its_slot_by_its_osp_groups_without_a_map(grasp_ssp, product_fmus):
    report = validate(grasp_ssp, parse_replacements([f"thrusters={product_fmus['supplier_thrusters']}"]))
    assert report.ok, report.to_text()
    conv = {(n.component, n.connector) for n in report.notes if n.code == "unit-conversion"}
    assert ("thrusters", "thrust[1]") in conv and ("thrusters", "rho") in conv


def test_validate_json_of_an_osp_system(tmp_path, oscillator, capsys):
    folder = system(tmp_path / "j", oscillator, OSC)
    _describe_oscillator(folder)
    assert main(["validate", str(folder), "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["ok"] is True
