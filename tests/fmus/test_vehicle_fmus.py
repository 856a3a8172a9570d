"""The ocean, compression, thrusters and hydrodynamics FMUs: run through fmpy and
cross-checked against their components; modelDescriptions complete and valid; bad
parameters refused with the variable named."""

import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
from lxml import etree

import cosim
from components.compression import Compression, neutral_volume
from components.hydrodynamics import Hydrodynamics
from components.ocean import Ocean
from components.thrusters import Thrusters
from cosim.errors import FmiError

FMUS = ["ocean", "compression", "thrusters", "hydrodynamics"]


@pytest.mark.parametrize("name", FMUS)
def test_model_description_is_valid_and_every_real_has_a_unit(product_fmus, name):
    assert validate_fmu(str(product_fmus[name])) == []
    with zipfile.ZipFile(product_fmus[name]) as zf:
        md = etree.fromstring(zf.read("modelDescription.xml"))
    reals = [
        (sv.get("name"), sv.find("Real")) for sv in md.iter("ScalarVariable") if sv.find("Real") is not None
    ]
    missing = [n for n, r in reals if not r.get("unit")]
    assert missing == []
    assert md.find("ModelStructure/Outputs") is not None


def test_ocean_fmu_matches_component(product_fmus):
    res = simulate_fmu(
        str(product_fmus["ocean"]),
        stop_time=10.0,
        step_size=1.0,
        start_values={"eta.z": 6000.0, "turbulence_sigma": 0.0},
        output=["p", "rho", "T", "c", "g"],
    )
    props = Ocean().properties(6000.0)
    for k in ("p", "rho", "T", "c", "g"):
        assert res[k][-1] == pytest.approx(props[k], rel=1e-12)


def test_compression_fmu_matches_component(product_fmus):
    o = Ocean().properties(6000.0)
    start = {
        "p": o["p"],
        "rho": o["rho"],
        "T": o["T"],
        "g": o["g"],
        "thermal_tau": 0.0,
        "weight_attached": False,
    }
    res = simulate_fmu(
        str(product_fmus["compression"]),
        stop_time=5.0,
        step_size=1.0,
        start_values=start,
        output=["net", "rB.z", "V"],
    )
    c = Compression(neutral_volume(250.0, 1024.385, 9.798193, 15.0), thermal_tau=0.0)
    ref = c.evaluate(o["p"], o["rho"], o["g"], o["T"], False)
    assert res["net"][-1] == pytest.approx(ref["net"], rel=1e-12)
    assert res["rB.z"][-1] == pytest.approx(ref["rB.z"], rel=1e-12)


def test_thrusters_fmu_matches_component(product_fmus):
    sp = {f"thrust_sp[{i}]": 20.0 * i * (-1) ** i for i in range(1, 9)}
    res = simulate_fmu(
        str(product_fmus["thrusters"]),
        stop_time=1.0,
        step_size=0.1,
        start_values={**sp, "rho": 1040.0, "nu.u": 0.3},
        output=[f"thrust[{i}]" for i in range(1, 9)],
    )
    th = Thrusters()
    setpoints = np.array([sp[f"thrust_sp[{i}]"] for i in range(1, 9)])
    for _ in range(10):
        out = th.step(setpoints, 1040.0, np.array([0.3, 0, 0, 0, 0, 0]), 0.1)
    got = np.array([res[f"thrust[{i}]"][-1] for i in range(1, 9)])
    np.testing.assert_allclose(got, out["thrust"], rtol=1e-12)


def test_hydrodynamics_fmu_matches_component(product_fmus):
    start = {
        "thrust[1]": 40.0,
        "thrust[2]": 40.0,
        "thrust[5]": 10.0,
        "current.n": 0.05,
        "B": 2460.0,
        "m": 250.0,
        "g": 9.81,
        "rho": 1030.0,
        "rG.z": 0.05,
    }
    res = simulate_fmu(
        str(product_fmus["hydrodynamics"]),
        stop_time=20.0,
        step_size=0.1,
        start_values=start,
        output=["eta.x", "eta.z", "eta.psi", "nu.u"],
    )
    h = Hydrodynamics()
    th = Thrusters()
    thrust = np.zeros(8)
    thrust[[0, 1, 4]] = [40.0, 40.0, 10.0]
    for _ in range(200):
        h.step(
            0.1,
            th.wrench(thrust),
            np.array([0.05, 0, 0]),
            250.0,
            2460.0,
            np.array([0, 0, 0.05]),
            np.zeros(3),
            1030.0,
            9.81,
        )
    assert res["eta.x"][-1] == pytest.approx(h.eta[0], rel=1e-12)
    assert res["eta.z"][-1] == pytest.approx(h.eta[2], rel=1e-12)
    assert res["nu.u"][-1] == pytest.approx(h.nu[0], rel=1e-12)


def test_bad_parameters_give_an_fmu_error_naming_the_variable(product_fmus):
    with pytest.raises(FmiError, match="mass"):
        cosim.simulate(product_fmus["compression"], stop_time=1.0, params={"compression.mass": -5.0})
    with pytest.raises(FmiError, match="seafloor_depth"):
        cosim.simulate(product_fmus["ocean"], stop_time=1.0, params={"ocean.seafloor_depth": 12000.0})
    with pytest.raises(FmiError, match=r"thrust\[3\]"):
        cosim.simulate(
            product_fmus["hydrodynamics"], stop_time=1.0, params={"hydrodynamics.thrust[3]": float("nan")}
        )
