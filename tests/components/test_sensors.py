"""Sensor statistics against their parameters; DVL lock and sound-speed scale error."""

import math

import numpy as np
import pytest

from components.ocean import Ocean
from components.sensors import (
    Dvl,
    DvlParams,
    Imu,
    ImuParams,
    PressureParams,
    PressureSensor,
    specific_force,
)

DT = 0.1
Z6 = np.zeros(6)


def allan_deviation(x, dt, m):
    """Overlapping Allan deviation of rate samples ``x`` at cluster size ``m``."""
    theta = np.cumsum(x) * dt
    tau = m * dt
    d = theta[2 * m :] - 2 * theta[m:-m] + theta[: -2 * m]
    return math.sqrt(np.mean(d * d) / (2 * tau * tau))


def quiet(**kw):
    base = dict(
        gyro_bias_sigma=0.0,
        gyro_turn_on=0.0,
        accel_bias_sigma=0.0,
        accel_turn_on=0.0,
        gyro_temp_coeff=0.0,
        accel_temp_coeff=0.0,
        accel_pressure_coeff=0.0,
    )
    base.update(kw)
    return ImuParams(**base)


def test_gyro_white_noise_has_the_angle_random_walk_of_its_parameter():
    imu = Imu(quiet(seed=1))
    x = np.array([imu.sample(Z6, Z6, np.zeros(3), 9.81, 20.0, 0.0, DT)[0][0] for _ in range(120_000)])
    arw = imu.params.gyro_arw
    assert x.std() == pytest.approx(arw / math.sqrt(DT), rel=0.01)
    for m in (10, 100):  # tau = 1 s, 10 s: ADEV = ARW / sqrt(tau), slope -1/2
        assert allan_deviation(x, DT, m) == pytest.approx(arw / math.sqrt(m * DT), rel=0.05)


def test_accelerometer_noise_and_specific_force_at_rest():
    imu = Imu(quiet(seed=2))
    f = np.array([imu.sample(Z6, Z6, np.zeros(3), 9.8115, 2.0, 61e6, DT)[1] for _ in range(50_000)])
    np.testing.assert_allclose(f.mean(axis=0), [0, 0, -9.8115], atol=2e-5)  # the true, depth-dependent g
    assert f[:, 0].std() == pytest.approx(imu.params.accel_vrw / math.sqrt(DT), rel=0.02)


def test_specific_force_of_a_pitched_turning_vehicle():
    nu = np.array([1.0, 0, 0, 0, 0, 0.1])  # 1 m/s forward, turning at 0.1 rad/s
    f = specific_force(nu, Z6, np.array([0.0, 0.2, 0.0]), 9.8)
    np.testing.assert_allclose(f, [9.8 * math.sin(0.2), 0.1 * 1.0, -9.8 * math.cos(0.2)], atol=1e-12)


def test_bias_instability_is_gauss_markov_with_its_sigma_and_time_constant():
    imu = Imu(ImuParams(gyro_bias_sigma=1e-4, gyro_bias_tau=5.0, seed=3))
    xs = []
    for _ in range(100_000):
        imu.sample(Z6, Z6, np.zeros(3), 9.81, 20.0, 0.0, DT)
        xs.append(imu.gyro_gm[1])
    x = np.array(xs)
    assert x.std() == pytest.approx(1e-4, rel=0.05)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] == pytest.approx(math.exp(-DT / 5.0), abs=0.002)


def test_temperature_and_pressure_bias_terms():
    imu = Imu(quiet(gyro_temp_coeff=1e-6, accel_temp_coeff=1e-4, accel_pressure_coeff=2e-5))
    bg, ba = imu.biases(temperature=2.0, pressure=60e6)
    np.testing.assert_allclose(bg, -18e-6)
    np.testing.assert_allclose(ba, -18e-4 + 60 * 2e-5)


def test_same_seed_same_samples_other_seed_other_samples():
    def series(seed):
        imu = Imu(ImuParams(seed=seed))
        return np.array([imu.sample(Z6, Z6, np.zeros(3), 9.81, 20.0, 0.0, DT)[0] for _ in range(100)])

    assert np.array_equal(series(5), series(5)) and not np.array_equal(series(5), series(6))


def test_dvl_locks_only_within_range():
    dvl = Dvl()
    nu = np.array([0.5, 0, 0.2, 0, 0, 0])
    assert not dvl.measure(nu, np.zeros(3), 500.0, 1500.0)[2]  # the upper descent: no lock
    assert not dvl.measure(nu, np.zeros(3), 181.5 + 1.0, 1500.0)[2]  # slant range just over 200 m
    assert dvl.measure(nu, np.zeros(3), 150.0, 1500.0)[2]
    assert not dvl.measure(nu, np.zeros(3), 0.2, 1500.0)[2]  # too close
    assert not dvl.measure(nu, np.array([0.0, 1.4, 0.0]), 20.0, 1500.0)[2]  # pitched: a beam looks up


def test_dvl_sound_speed_scale_error_at_6000_m_is_about_4_percent():
    c = Ocean().properties(6000.0)["c"]
    dvl = Dvl(DvlParams(beam_noise=0.0, scale_accuracy=0.0))
    v, alt, ok = dvl.measure(np.array([1.0, 0.5, 0.1, 0, 0, 0]), np.zeros(3), 3.0, c)
    assert ok
    np.testing.assert_allclose(v, np.array([1.0, 0.5, 0.1]) * 1500.0 / c, rtol=1e-12)
    assert 1500.0 / c - 1 == pytest.approx(-0.039, abs=0.003)
    assert alt == pytest.approx(3.0 * 1500.0 / c, rel=1e-12)


def test_dvl_velocity_noise_follows_from_beam_noise_and_geometry():
    dvl = Dvl(DvlParams(seed=4))
    vs = np.array([dvl.measure(Z6, np.zeros(3), 10.0, 1500.0)[0] for _ in range(40_000)])
    a = math.radians(25.0)
    expected = 0.005 / np.array([math.sqrt(4 * 0.5) * math.sin(a)] * 2 + [2 * math.cos(a)])
    np.testing.assert_allclose(vs.std(axis=0), expected, rtol=0.03)


def test_pressure_sensor_accuracy_resolution_and_drift():
    p = PressureParams(noise=0.0)
    s = PressureSensor(p)
    x = s.measure(61.4e6, 0.0)
    assert abs(x - 61.4e6) <= p.accuracy * p.full_scale + p.resolution * p.full_scale
    assert x / (p.resolution * p.full_scale) == pytest.approx(
        round(x / (p.resolution * p.full_scale)), abs=1e-6
    )
    year = 365.25 * 86400
    assert s.measure(61.4e6, year) - x == pytest.approx(
        p.drift_per_year * p.full_scale, abs=p.resolution * p.full_scale
    )


def test_usbl_fix_errors_have_the_stated_sigma_and_the_seed_decides_them():
    from components.sensors import Usbl, UsblParams

    pos = np.array([100.0, -50.0, 3000.0])
    sigma = 2e-3 * np.linalg.norm(pos)
    fixes = []
    u = Usbl(UsblParams(seed=2))
    t = 0.0
    while len(fixes) < 1500:
        f = u.step(t, pos)
        if f is not None:
            fixes.append(f)
        t += 0.5
    err = np.array([[f[0] - pos[0], f[1] - pos[1]] for f in fixes])
    # the sample standard deviation of 1500 normal draws is within 5 % of sigma (>4 sigma)
    np.testing.assert_allclose(err.std(axis=0), sigma, rtol=0.05)
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=4 * sigma / np.sqrt(1500))
    assert all(f[2] == pytest.approx(sigma) for f in fixes)
    again = Usbl(UsblParams(seed=2)).step(0.0, pos), Usbl(UsblParams(seed=3)).step(0.0, pos)
    assert again == (None, None)  # the first fix needs the round trip
    a, b = Usbl(UsblParams(seed=2)), Usbl(UsblParams(seed=3))
    a.step(0.0, pos), b.step(0.0, pos)
    assert a.step(10.0, pos) != b.step(10.0, pos)


def test_the_float_imu_path_is_bit_identical_to_the_array_formulas():
    from components.sensors import specific_force

    a, b = Imu(ImuParams(seed=3)), Imu(ImuParams(seed=3))
    nu = np.array([0.3, 0.1, -0.2, 0.01, 0.02, -0.03])
    nd = np.array([0.01, 0.0, 0.02, 0.0, 0.0, 0.001])
    eu = np.array([0.05, -0.1, 1.0])
    for _ in range(200):
        rate, force = a.sample(nu, nd, eu, 9.81, 2.0, 6e7, 0.1)
        # the numpy formulas: Gauss-Markov biases, turn-on, temperature and pressure terms, noise
        pg, qg, pa, qa, ng, na = b._coefficients(0.1)
        n = np.array(b.rng.normals(12))
        b.gyro_gm = b.gyro_gm * pg + qg * n[0:3]
        b.accel_gm = b.accel_gm * pa + qa * n[3:6]
        bg, ba = b.biases(2.0, 6e7)
        assert np.array_equal(rate, nu[3:6] + bg + ng * n[6:9])
        assert np.array_equal(force, specific_force(nu, nd, eu, 9.81) + ba + na * n[9:12])


def test_the_profile_table_is_the_integration_at_the_latitude_to_5_mm():
    from components.ins import depth_from_pressure
    from components.ocean import Ocean, OceanParams

    # between whole degrees the table is interpolated (4 mm at the scenarios' sites; within
    # 3 cm at 11 km anywhere, where the salinity atlas changes fast between degrees)
    for lat in (36.0, 11.35, 11.0):
        o = Ocean(OceanParams(latitude_deg=lat, seafloor_depth=10800.0))
        for z in (500.0, 3000.0, 6000.0, 10900.0):
            p = float(np.interp(z, o.z, o.p)) + 101325.0
            assert abs(depth_from_pressure(p, "profile", lat) - z) < 5e-3


def test_the_pressure_gauge_saturates_at_full_scale_and_says_so():
    from components.sensors import PressureParams, PressureSensor

    p = PressureParams(full_scale=70e6, noise=0.0, accuracy=0.0, drift_per_year=0.0)
    s = PressureSensor(p)
    for true in (10e6, 69.9e6, 70e6):
        assert s.in_range(true) and s.measure(true, 0.0) == pytest.approx(
            true, abs=p.resolution * p.full_scale
        )
    for true in (70.1e6, 112.7e6):  # beyond its rating: the full scale, flagged, never a plausible number
        assert not s.in_range(true) and s.measure(true, 0.0) == p.full_scale


def test_the_imu_clips_at_its_rated_ranges_and_flags_the_sample():
    from components.sensors import Imu, ImuParams

    imu = Imu(ImuParams(rate_range=2.0, accel_range=50.0))
    assert imu.clip((0.1, -1.9, 0.0), (1.0, 2.0, -9.8)) == ((0.1, -1.9, 0.0), (1.0, 2.0, -9.8), True)
    rate, force, ok = imu.clip((3.0, 0.0, -2.5), (0.0, 60.0, -9.8))
    assert not ok and rate == (2.0, 0.0, -2.0) and force == (0.0, 50.0, -9.8)


def test_the_usbl_gives_no_fix_beyond_its_rated_range_and_drops_pings_as_told():
    from components.sensors import Usbl, UsblParams

    far = Usbl(UsblParams(max_range=8000.0))
    fixes = [far.step(t, np.array([0.0, 0.0, 10900.0])) for t in np.arange(0.0, 200.0, 0.1)]
    assert not any(f is not None for f in fixes) and not far.in_range and far.dropped > 5
    near = Usbl(UsblParams(max_range=11500.0))
    fixes = [near.step(t, np.array([0.0, 0.0, 10900.0])) for t in np.arange(0.0, 400.0, 0.1)]
    got = [f for f in fixes if f is not None]
    assert near.in_range and len(got) >= 20  # one per round trip, 14.5 s at 10.9 km
    assert got[0][2] == pytest.approx(2e-3 * 10900.0)  # 0.2 % of slant range: 22 m
    lossy = Usbl(UsblParams(max_range=11500.0, dropout=0.5, seed=3))
    fixes = [lossy.step(t, np.array([0.0, 0.0, 10900.0])) for t in np.arange(0.0, 4000.0, 0.1)]
    n_fix = sum(f is not None for f in fixes)
    assert 0.35 < n_fix / (n_fix + lossy.dropped) < 0.65
