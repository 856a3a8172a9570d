"""The ocean model against independent numbers (Saunders 1981, EOS-80 tables in PHYSICS.md)."""

import math

import numpy as np
import pytest

from components.ocean import M2_PERIOD, Ocean, OceanParams, saunders_pressure


@pytest.fixture(scope="module")
def ocean():
    return Ocean(OceanParams(seafloor_depth=10900.0))


def test_sea_pressure_at_6000_m_matches_saunders_1981(ocean):
    p = ocean.properties(6000.0)["p"]
    assert p == pytest.approx(61.30e6, rel=1e-3)
    assert saunders_pressure(6000.0, 36.0) == pytest.approx(61.30e6, rel=1e-3)


def test_density_on_the_profile(ocean):
    assert ocean.properties(6000.0)["rho"] == pytest.approx(1054.9, rel=1e-3)
    assert ocean.properties(0.0)["rho"] == pytest.approx(1024.4, rel=1e-3)
    assert ocean.properties(11000.0 - 100)["rho"] == pytest.approx(1074.6, rel=2e-3)


def test_naive_rho_g_z_is_1_6_percent_low_at_6000_m(ocean):
    naive = 1025.0 * 9.81 * 6000.0
    assert (naive / ocean.properties(6000.0)["p"] - 1) == pytest.approx(-0.016, abs=0.002)


def test_gravity_and_sound_speed_increase_with_depth(ocean):
    s, d = ocean.properties(0.0), ocean.properties(6000.0)
    assert d["g"] - s["g"] == pytest.approx(2.184e-6 * 6130, rel=0.05)  # +0.013 m/s^2
    assert s["c"] == pytest.approx(1521, abs=2) and d["c"] == pytest.approx(1560, abs=2)


def test_temperature_profile_has_its_minimum_and_adiabatic_rise(ocean):
    assert ocean.properties(0.0)["T"] == 20.0
    assert ocean.properties(4500.0)["T"] == pytest.approx(1.5)
    assert ocean.properties(6000.0)["T"] == pytest.approx(1.5 + 0.013 * 15.7, abs=0.02)


def test_validity_is_respected():
    with pytest.raises(ValueError, match="seafloor_depth"):
        Ocean(OceanParams(seafloor_depth=12000.0))
    o = Ocean(OceanParams(seafloor_depth=10990.0))
    assert o.properties(10500.0)["extrapolated"] is True  # beyond the Gibbs function's 100 MPa
    assert o.properties(9000.0)["extrapolated"] is False
    with pytest.raises(ValueError):
        o.properties(float("nan"))


def test_currents_profile_tide_and_seeded_turbulence():
    p = OceanParams(turbulence_sigma=0.0, tide_amplitude=0.05, tide_phase_deg=0.0)
    o = Ocean(p)
    s = o.new_state()
    surface, deep = o.current(0.0, 0.0, s), o.current(5000.0, 0.0, s)
    assert np.linalg.norm(surface[:2] - deep[:2]) == pytest.approx(0.27, abs=0.01)
    tide = o.mean_current(5000.0, 0.0) - o.mean_current(5000.0, M2_PERIOD / 2)
    assert np.linalg.norm(tide) == pytest.approx(0.10, rel=1e-9)  # +A to -A over half an M2 period
    a, b, c = (Ocean(OceanParams(seed=k)) for k in (1, 1, 2))
    sa, sb, sc = a.new_state(), b.new_state(), c.new_state()
    for _ in range(10):
        for o_, s_ in ((a, sa), (b, sb), (c, sc)):
            o_.step_turbulence(s_, 1.0)
    assert np.array_equal(sa.turbulence, sb.turbulence) and not np.array_equal(sa.turbulence, sc.turbulence)


def test_turbulence_is_gauss_markov_with_its_sigma_and_time_constant():
    o = Ocean(OceanParams(turbulence_sigma=0.02, turbulence_tau=20.0, seed=3))
    s = o.new_state()
    xs = []
    for _ in range(100_000):
        o.step_turbulence(s, 1.0)
        xs.append(s.turbulence[0])
    x = np.array(xs)
    assert x.std() == pytest.approx(0.02, rel=0.05)
    lag1 = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert lag1 == pytest.approx(math.exp(-1.0 / 20.0), abs=0.01)
