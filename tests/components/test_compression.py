"""Buoyancy vs depth: the vehicle trimmed neutral at the surface rises at 6000 m."""

import numpy as np
import pytest

from components.compression import DEFAULT_MATERIALS, Compression, neutral_volume
from components.ocean import Ocean


@pytest.fixture(scope="module")
def water():
    o = Ocean()
    return o.properties(0.0), o.properties(6000.0)


def test_neutral_at_surface_is_positively_buoyant_at_6000_m_by_the_analytic_amount(water):
    s, d = water
    v0 = neutral_volume(250.0, s["rho"], s["g"])
    c = Compression(v0, thermal_tau=0.0)
    assert c.evaluate(0.0, s["rho"], s["g"], 20.0, False)["net"] == pytest.approx(0.0, abs=1e-9)
    deep = c.evaluate(d["p"], d["rho"], d["g"], d["T"], False)["net"]
    # independent closed form: sum over classes of V0 f (1 - p/K)(1 + beta dT)
    vol = sum(
        v0 * m.fraction * (1 - d["p"] / m.bulk_modulus) * (1 + m.thermal_expansion * (d["T"] - 20.0))
        for m in DEFAULT_MATERIALS
    )
    assert deep == pytest.approx(d["rho"] * d["g"] * vol - 250.0 * d["g"], rel=1e-12)
    assert 24.0 <= deep <= 32.0  # PHYSICS.md: +24 to +32 N for 0.25 m^3
    # and the first-order estimate: dB/B0 = p (1/K_w,eff - 1/K_veh) + thermal terms
    k_w_eff = d["p"] / (d["rho"] / s["rho"] - 1)
    no_thermal = Compression(v0).evaluate(d["p"], d["rho"], d["g"], 20.0, False)["net"]
    first_order = 250.0 * d["g"] * d["p"] * (1 / k_w_eff - 1 / c.effective_bulk_modulus())
    assert no_thermal == pytest.approx(first_order, rel=0.05)  # second-order terms: ~4 %


def test_centre_of_buoyancy_moves_with_differential_compression(water):
    s, d = water
    c = Compression(neutral_volume(250.0, s["rho"], s["g"]))
    top = c.evaluate(0.0, s["rho"], s["g"], 20.0, False)["rB.z"]
    deep = c.evaluate(d["p"], d["rho"], d["g"], 20.0, False)["rB.z"]
    vols = [m.fraction * (1 - d["p"] / m.bulk_modulus) for m in DEFAULT_MATERIALS]
    expected = sum(v * m.centroid[2] for v, m in zip(vols, DEFAULT_MATERIALS, strict=True)) / sum(vols)
    assert deep == pytest.approx(expected, rel=1e-12)
    # the high foam loses more volume than the low metal: the CB sinks by about half a mm
    assert deep - top == pytest.approx(0.00056, abs=0.0001)


def test_releasing_the_descent_weight_is_a_mass_change(water):
    s, _ = water
    c = Compression(neutral_volume(250.0, s["rho"], s["g"]))
    on = c.evaluate(0.0, s["rho"], s["g"], 20.0, True)
    off = c.evaluate(0.0, s["rho"], s["g"], 20.0, False)
    w = c.mass.weight_mass
    assert on["m"] - off["m"] == w
    assert off["net"] - on["net"] == pytest.approx(w * s["g"] - s["rho"] * s["g"] * w / 7850.0)
    assert on["rG.z"] > off["rG.z"]


def test_vehicle_temperature_lags_the_water():
    c = Compression(0.25, thermal_tau=900.0)
    t = c.step_temperature(20.0, 2.0, 900.0)
    assert t == pytest.approx(2.0 + 18.0 * np.exp(-1.0))


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="fractions"):
        Compression(0.25, materials=DEFAULT_MATERIALS[:2])
