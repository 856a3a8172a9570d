"""Contract metadata beyond type and unit (our ``cosim:Contract`` connector annotation):
rate, frame and range, checked statically by ``cosim validate`` and the range at run time."""

import json
import shutil
import zipfile

from conftest import REPO
from support import Comp, make_ssp, ssd_text

from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.contracts import validate


def contract(rate=None, frame=None, lo=None, hi=None):
    attrs = "".join(
        f' {k}="{v}"'
        for k, v in (("rate", rate), ("frame", frame), ("min", lo), ("max", hi))
        if v is not None
    )
    inner = f"<cosim:Contract{attrs}/>"
    return f'<ssd:Annotations><ssc:Annotation type="org.cosim">{inner}</ssc:Annotation></ssd:Annotations>'


def test_the_mission_scenarios_declare_frames_and_rates_and_validate(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path / "grasp.ssp")
    with zipfile.ZipFile(ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert ssd.count("<cosim:Contract") > 100 and 'frame="NED"' in ssd and 'frame="body"' in ssd
    assert validate(ssp).ok


def test_a_broken_contract_fails_validation_naming_each_problem(tmp_path, product_fmus, capsys):
    fmu_dir = next(iter(product_fmus.values())).parent
    folder = tmp_path / "grasp"
    shutil.copytree(REPO / "scenarios" / "grasp", folder)
    (folder / "resources").mkdir(exist_ok=True)
    for f in fmu_dir.glob("*.fmu"):
        shutil.copy(f, folder / "resources" / f.name)
    ssd = (folder / "SystemStructure.ssd").read_text()
    # a body-frame velocity into the controller's NED position input, and the IMU at 5 Hz
    bad = ssd.replace(
        'startElement="ins" startConnector="eta_hat.x" endElement="vehicle_controller"',
        'startElement="hydrodynamics" startConnector="nu.u" endElement="vehicle_controller"',
    )
    bad = bad.replace(
        '<ssd:Component name="imu" source="resources/imu.fmu">',
        '<ssd:Component name="imu" source="resources/imu.fmu">',
        1,
    )
    i = bad.index('<ssd:Component name="imu"')
    j = bad.index("</ssd:Component>", i)
    bad = (
        bad[:i]
        + bad[i:j].replace('<osp:StepSizeHint value="0.1"/>', '<osp:StepSizeHint value="0.2"/>')
        + bad[j:]
    )
    assert bad != ssd
    (folder / "SystemStructure.ssd").write_text(bad)
    assert main(["validate", str(folder), "--format", "json"]) == 1
    report = json.loads(capsys.readouterr().out)
    frame = [p for p in report["problems"] if p["code"] == "frame-mismatch"]
    assert [(p["component"], p["connector"], p["expected"], p["found"]) for p in frame] == [
        ("vehicle_controller", "eta_hat.x", "NED", "body")
    ]
    rate = {p["connector"] for p in report["problems"] if p["code"] == "rate-mismatch"}
    assert {"omega.x", "f.z", "nu.u"} <= rate
    assert all(p["component"] == "imu" for p in report["problems"] if p["code"] == "rate-mismatch")
    assert all(p["expected"] == "10 Hz (step 0.1 s)" and p["found"] == "5 Hz (step 0.2 s)"
               for p in report["problems"] if p["code"] == "rate-mismatch")  # fmt: skip


def test_a_contract_range_is_watched_at_run_time_in_the_connector_unit(tmp_path, fmus):
    # the source's T (degC in the FMU) has a connector in K with a contract max of 293.65 K = 20.5 degC
    comps = [
        Comp("src", "thermal_source", [("T", "output", "Real", "K")]),
        Comp("dst", "thermal_sink", [("T_in", "input", "Real", "K")]),
    ]
    conns = ['<ssd:Connection startElement="src" startConnector="T" endElement="dst" endConnector="T_in"/>']
    units = (
        '<ssc:Unit name="K"><ssc:BaseUnit K="1"/></ssc:Unit>'
        '<ssc:Unit name="degC"><ssc:BaseUnit K="1" offset="273.15"/></ssc:Unit>'
    )
    ssd = ssd_text("watched", comps, conns, units=units, stop=1.0)
    ssd = ssd.replace(
        '<ssc:Real unit="K"/></ssd:Connector>',
        f'<ssc:Real unit="K"/>{contract(hi=293.65)}</ssd:Connector>',
        1,
    )
    ssp = make_ssp(
        tmp_path / "watched",
        ssd,
        {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
    )
    assert validate(ssp).ok
    out = tmp_path / "w.mcap"
    assert (
        main(["--quiet", "run", str(ssp), "--step-size", "0.1", "--param", "src.T0=20", "-o", str(out)]) == 0
    )
    s = json.loads((tmp_path / "w.summary.json").read_text())
    v = s["range_violations"]["src.T"]
    assert abs(v["first_time_s"] - 0.6) < 1e-9 and abs(v["first_value"] - 20.6) < 1e-9
    # a contract that cannot be read is a validation error, not a crash
    broken = ssd.replace('max="293.65"', 'max="hot"')
    ssp2 = make_ssp(
        tmp_path / "broken",
        broken,
        {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
    )
    assert [p.code for p in validate(ssp2).problems] == ["contract"]


def test_unit_definitions_with_nonsense_exponents_or_factors_are_rejected(tmp_path, fmus):
    comps = [Comp("src", "thermal_source"), Comp("dst", "thermal_sink")]
    units = (
        '<ssc:Unit name="m"><ssc:BaseUnit kg="1"/></ssc:Unit>'  # a metre with a kilogram exponent
        '<ssc:Unit name="km"><ssc:BaseUnit m="1"/></ssc:Unit>'  # a kilometre of one metre
        '<ssc:Unit name="bar"><ssc:BaseUnit kg="1" m="-1" s="-2" factor="100000"/></ssc:Unit>'  # right
    )
    ssd = ssd_text("units", comps, [], units=units, stop=0.1)
    ssp = make_ssp(
        tmp_path / "u", ssd, {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]}
    )
    probs = [(p.code, p.expected, p.found) for p in validate(ssp).problems]
    assert ("unit-definition", "m", "kg") in probs
    assert ("unit-definition", "factor 1000, offset 0", "factor 1, offset 0") in probs
    assert len(probs) == 2


def test_a_rate_the_run_does_not_keep_is_reported_in_the_summary(tmp_path, fmus):
    comps = [Comp("src", "thermal_source", [("T", "output", "Real", "degC")]), Comp("dst", "thermal_sink")]
    ssd = ssd_text("rated", comps, [], stop=0.5)
    ssd = ssd.replace(
        '<ssc:Real unit="degC"/></ssd:Connector>',
        f'<ssc:Real unit="degC"/>{contract(rate=5)}</ssd:Connector>',
        1,
    )
    ssp = make_ssp(
        tmp_path / "rated",
        ssd,
        {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
    )
    out = tmp_path / "r.mcap"
    assert main(["--quiet", "run", str(ssp), "--step-size", "0.1", "-o", str(out)]) == 0
    v = json.loads((tmp_path / "r.summary.json").read_text())["contract_violations"]
    assert v == [{"connector": "src.T", "contract_hz": 5.0, "actual_hz": 10.0}]
