"""Substituting a component's FMU (``--replace``, ``--map``): the slot's contract checked
first, with every problem named; units that convert are converted (offsets and scales);
the supplier-style C thruster bank and the FMI 3.0 depth gauge against their physics."""

import json
import math

import numpy as np
import pytest
from conftest import REPO
from fmpy import simulate_fmu
from support import Comp, make_ssp, ssd_text

import cosim
from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.contracts import validate
from cosim.replace import parse_replacements
from cosim.system import load_system

KGF = 9.80665


def _thermal_slot(tmp_path, fmus):
    """src (degC, bar) -> a slot whose contract is 'temperature' in degC and 'pressure' in bar."""
    comps = [
        Comp("src", "thermal_source", [("T", "output", "Real", "degC"), ("p", "output", "Real", "bar")]),
        Comp(
            "slot",
            "thermal_source",  # a placeholder that does not fit: the replacement must
            [("temperature", "input", "Real", "degC"), ("pressure", "input", "Real", "bar")],
        ),
    ]
    link = '<ssd:Connection startElement="src" startConnector="{}" endElement="slot" endConnector="{}"/>'
    conns = [link.format("T", "temperature"), link.format("p", "pressure")]
    units = (
        '<ssc:Unit name="degC"><ssc:BaseUnit K="1" offset="273.15"/></ssc:Unit>'
        '<ssc:Unit name="bar"><ssc:BaseUnit kg="1" m="-1" s="-2" factor="100000"/></ssc:Unit>'
    )
    ssd = ssd_text("thermal", comps, conns, units=units, stop=1.0)
    return make_ssp(tmp_path / "thermal", ssd, {"thermal_source": fmus["thermal_source"]})


def test_a_replacement_in_other_units_gets_converted_values_offset_and_scale(tmp_path, fmus):
    ssp = _thermal_slot(tmp_path, fmus)
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"temperature": "T_in", "pressure": "p_in"}))
    rep = parse_replacements([f"slot={fmus['thermal_sink']}"], [f"slot={mapping}"])
    report = validate(ssp, rep)
    assert report.ok, report.to_text()
    notes = {n.connector: n.message for n in report.notes if n.code == "unit-conversion"}
    assert "273.15" in notes["temperature"] and "100000" in notes["pressure"]
    res = cosim.simulate(load_system(ssp, rep), stop_time=1.0, params={"src.T0": 20.0, "src.p0": 3.5})
    # T = 20 + t degC arrives as K, 3.5 bar as Pa (Gauss-Seidel: in the same step; exact to rounding)
    np.testing.assert_allclose(res["slot.T_seen"], 273.15 + 20.0 + res["slot.time"], rtol=1e-12)
    np.testing.assert_allclose(res["slot.p_seen"], 3.5e5, rtol=1e-12)


def test_the_placeholder_does_not_fit_and_an_unmapped_replacement_is_refused_with_every_problem(
    tmp_path, fmus
):
    ssp = _thermal_slot(tmp_path, fmus)
    assert not validate(ssp).ok  # the slot's contract names inputs the placeholder lacks
    rep = parse_replacements([f"slot={fmus['thermal_sink']}"])
    report = validate(ssp, rep)
    # inputs the replacement does not take are noted (their signals are dropped), not fatal
    assert report.ok
    assert {n.connector for n in report.notes if n.code == "unused-input"} == {"temperature", "pressure"}
    # a mapping onto a variable whose unit does not convert is an error naming both units
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"temperature": "p_in", "pressure": "T_in"}))
    report = validate(ssp, parse_replacements([f"slot={fmus['thermal_sink']}"], [f"slot={bad}"]))
    errs = {(p.code, p.connector, p.expected, p.found) for p in report.problems}
    assert ("unit-mismatch", "temperature", "degC", "Pa") in errs
    assert ("unit-mismatch", "pressure", "bar", "K") in errs


def test_cosim_run_refuses_a_replacement_that_breaks_the_contract_before_running(tmp_path, fmus, capsys):
    ssp = _thermal_slot(tmp_path, fmus)
    out = tmp_path / "run.mcap"
    code = main(
        ["run", str(ssp), "--replace", f"slot={fmus['linear']}", "--map", f"slot={tmp_path / 'no.json'}"]
    )
    assert code == 2 and "mapping file does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"temperature": "u", "pressure": "y"}))  # y is an output: not an input
    code = main(
        ["run", str(ssp), "--replace", f"slot={fmus['linear']}", "--map", f"slot={bad}", "-o", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 2 and "causality-mismatch" in err and "nothing was run" in err
    assert not out.exists()


@pytest.fixture(scope="module")
def grasp_ssp(tmp_path_factory, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    return pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path_factory.mktemp("g") / "grasp.ssp")


def test_an_unrelated_fmu_in_the_thrusters_slot_is_rejected_naming_each_missing_output(
    grasp_ssp, fmus, capsys
):
    code = main(["validate", str(grasp_ssp), "--replace", f"thrusters={fmus['linear']}", "--format", "json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 1 and report["ok"] is False and report["schema_version"] == 1
    missing = {p["connector"] for p in report["problems"] if p["code"] == "missing-connector"}
    assert missing == {f"thrust[{i}]" for i in range(1, 9)}  # what the vehicle needs from the slot
    assert all(p["component"] == "thrusters" and p["hint"] for p in report["problems"])
    unused = {n["connector"] for n in report["notes"] if n["code"] == "unused-input"}
    assert {"rho", "nu.u", "thrust_sp[1]"} <= unused


def test_the_supplier_thruster_bank_and_the_fmi3_gauge_fit_their_slots(grasp_ssp, product_fmus):
    rep = parse_replacements(
        [
            f"thrusters={product_fmus['supplier_thrusters']}",
            f"pressure_sensor={product_fmus['pressure_gauge']}",
        ],
        [
            f"thrusters={REPO / 'fmus_src/supplier_thrusters/thrusters.ssm'}",
            f"pressure_sensor={REPO / 'fmus_src/pressure_gauge/pressure_sensor.json'}",
        ],
    )
    report = validate(grasp_ssp, rep)
    assert report.ok, report.to_text()
    conv = {(n.component, n.connector): n.message for n in report.notes if n.code == "unit-conversion"}
    assert "9.80665" in conv[("thrusters", "thrust[1]")] and "0.001" in conv[("thrusters", "rho")]
    assert "100000" in conv[("pressure_sensor", "p_meas")]
    # and they run there: the gauge reads the ocean's pressure in Pa, within its accuracy
    res = cosim.simulate(load_system(grasp_ssp, rep), stop_time=5.0, seed=3)
    p_true = res["ocean.p_abs"][:-1]
    p_meas = res["pressure_sensor.reading"][1:] * 1e5
    assert np.max(np.abs(p_meas - p_true)) < 1e-4 * 700e5 + 5 * 2e-7 * 700e5
    # the bank receives the allocation's setpoints converted to kgf and the density in g/cm3:
    # its delivered force is the exact first-order lag of them (those of the step before)
    sp = res["allocation.thrust_sp[3]"] / KGF
    f = res["thrusters.Thruster3.Force"]
    cmd = sp * (res["ocean.rho"] / 1000.0) / 1.025
    a = math.exp(-0.1 / 0.15)
    assert np.max(np.abs(sp)) > 0.1
    np.testing.assert_allclose(f[1:], cmd[:-1] + (f[:-1] - cmd[:-1]) * a, rtol=1e-9, atol=1e-12)


def test_supplier_thruster_bank_lag_limits_rpm_and_load(product_fmus):
    fmu = str(product_fmus["supplier_thrusters"])
    res = simulate_fmu(
        fmu,
        stop_time=1.0,
        step_size=0.05,
        start_values={"Thruster1.ForceDemand": 10.0, "Thruster2.ForceDemand": -50.0, "WaterDensity": 1.05},
        output=["Thruster1.Force", "Thruster2.Force", "Thruster1.Speed", "Thruster1.Load", "Thruster2.Load"],
    )
    t = res["time"]
    scale = 1.05 / 1.025
    # first-order lag to the demand, scaled by density: exact exponential per step
    np.testing.assert_allclose(
        res["Thruster1.Force"], 10.0 * scale * (1 - np.exp(-t / 0.15)), rtol=1e-9, atol=1e-12
    )
    # the reverse demand saturates at the reverse limit (112 N)
    lag = 1 - math.exp(-1.0 / 0.15)
    assert res["Thruster2.Force"][-1] == pytest.approx(-112.0 / KGF * scale * lag, rel=1e-9)
    assert res["Thruster2.Load"][-1] == pytest.approx(100.0 * scale * lag, rel=1e-9)
    f = res["Thruster1.Force"][-1] * KGF
    n = math.sqrt(f / (0.40 * 1050.0 * 0.1**4)) * 60.0
    assert res["Thruster1.Speed"][-1] == pytest.approx(n, rel=1e-9)
    assert res["Thruster1.Load"][-1] == pytest.approx(
        100.0 * res["Thruster1.Force"][-1] / (150.0 / KGF), rel=1e-9
    )
