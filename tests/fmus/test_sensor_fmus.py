"""The IMU, DVL and pressure-sensor FMUs through fmpy, cross-checked against their components."""

import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
from lxml import etree

from components.sensors import Dvl, DvlParams, Imu, ImuParams, PressureParams, PressureSensor


@pytest.mark.parametrize("name", ["imu", "dvl", "pressure_sensor", "ins", "usbl"])
def test_model_description_is_valid_and_every_real_has_a_unit(product_fmus, name):
    assert validate_fmu(str(product_fmus[name])) == []
    with zipfile.ZipFile(product_fmus[name]) as zf:
        md = etree.fromstring(zf.read("modelDescription.xml"))
    assert all(r.get("unit") for r in md.iter("Real"))


def test_imu_fmu_matches_component(product_fmus):
    start = {"nu.u": 1.0, "nu.r": 0.05, "eta.theta": 0.1, "g": 9.81, "T": 2.0, "p": 6e7, "seed": 11}
    res = simulate_fmu(
        str(product_fmus["imu"]),
        stop_time=2.0,
        step_size=0.1,
        start_values=start,
        output=["omega.z", "f.x", "f.z"],
    )
    imu = Imu(ImuParams(seed=11))
    nu = np.array([1.0, 0, 0, 0, 0, 0.05])
    samples = [imu.sample(nu, np.zeros(6), np.array([0, 0.1, 0]), 9.81, 2.0, 6e7, 0.1) for _ in range(21)]
    assert res["omega.z"][-1] == pytest.approx(samples[-1][0][2], rel=1e-12)
    assert res["f.x"][-1] == pytest.approx(samples[-1][1][0], rel=1e-12)


def test_dvl_fmu_matches_component_and_reports_lock(product_fmus):
    start = {"nu.u": 0.8, "altitude": 5.0, "c": 1560.0, "seed": 3}
    res = simulate_fmu(
        str(product_fmus["dvl"]), stop_time=1.0, step_size=0.1, start_values=start, output=["v.x", "valid"]
    )
    dvl = Dvl(DvlParams(seed=3))
    ref = [dvl.measure(np.array([0.8, 0, 0, 0, 0, 0]), np.zeros(3), 5.0, 1560.0) for _ in range(11)]
    assert res["v.x"][-1] == pytest.approx(ref[-1][0][0], rel=1e-12)
    assert res["valid"].all()
    far = simulate_fmu(
        str(product_fmus["dvl"]),
        stop_time=0.3,
        step_size=0.1,
        start_values={"altitude": 400.0},
        output=["valid"],
    )
    assert not far["valid"].any()


def test_pressure_sensor_fmu_matches_component(product_fmus):
    res = simulate_fmu(
        str(product_fmus["pressure_sensor"]),
        stop_time=1.0,
        step_size=0.1,
        start_values={"p_abs": 61.4e6, "seed": 9},
        output=["p_meas"],
    )
    s = PressureSensor(PressureParams(seed=9))
    ref = [s.measure(61.4e6, 0.1 * k) for k in range(11)]
    np.testing.assert_allclose(res["p_meas"], ref, rtol=1e-15)


def test_ins_fmu_matches_component(product_fmus):
    from components.ins import Ins

    start = {
        "omega.z": 0.01,
        "f.x": 0.02,
        "f.z": -9.7985,
        "dvl.x": 0.5,
        "dvl.valid": True,
        "p_meas": 101325.0 + 1e6,
        "level_rate": 0.0,
        "c": 1490.0,
        "attitude.psi": 0.3,
    }
    res = simulate_fmu(
        str(product_fmus["ins"]),
        stop_time=2.0,
        step_size=0.1,
        start_values=start,
        output=["eta_hat.x", "eta_hat.y", "eta_hat.psi", "sigma.n"],
    )
    ins = Ins()
    ins.initialize(np.zeros(3), np.array([0.0, 0.0, 0.3]))
    for _ in range(20):
        ins.predict(np.array([0, 0, 0.01]), np.array([0.02, 0, -9.7985]), 0.1)
        ins.update_dvl(np.array([0.5, 0, 0]), 1490.0)
        ins.update_depth(101325.0 + 1e6)
    assert res["eta_hat.x"][-1] == pytest.approx(ins.pos[0], rel=1e-12)
    assert res["eta_hat.psi"][-1] == pytest.approx(ins.euler[2], rel=1e-12)


def test_usbl_fmu_delivers_delayed_fixes_with_the_range_dependent_sigma(product_fmus):
    # at 6000 m below the ship a fix comes one acoustic round trip (8 s) after its ping
    res = simulate_fmu(
        str(product_fmus["usbl"]),
        stop_time=60.0,
        step_size=0.1,
        start_values={"eta.z": 6000.0, "eta.x": 30.0, "seed": 5},
        output=["fix.n", "fix.e", "fix.sigma", "fix.valid"],
    )
    got = np.nonzero(res["fix.valid"])[0]
    times = res["time"][got]
    np.testing.assert_allclose(np.diff(times), 2 * np.hypot(6000.0, 30.0) / 1500.0, atol=0.1)
    assert res["fix.sigma"][got] == pytest.approx(2e-3 * np.hypot(6000.0, 30.0))
    off = simulate_fmu(
        str(product_fmus["usbl"]),
        stop_time=30.0,
        step_size=0.1,
        start_values={"eta.z": 6000.0, "enable": False},
        output=["fix.valid"],
    )
    assert not off["fix.valid"].any()
