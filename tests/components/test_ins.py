"""The INS on scripted trajectories: accuracy over a lawnmower survey with bottom lock,
filter consistency, drift with the current during a descent without lock, depth methods."""

import math

import numpy as np
import pytest

from components.ins import Ins, InsParams, depth_from_pressure, euler_to_r, so3_log
from components.ocean import Ocean, OceanParams
from components.sensors import Dvl, DvlParams, Imu, ImuParams, PressureParams, PressureSensor

DT = 0.1
SEAFLOOR = 6000.0


def lawnmower(legs=5, leg=600.0, spacing=20.0, speed=1.0):
    """Yaw-rate schedule of a survey: straight legs joined by half-turns of radius spacing/2."""
    radius = spacing / 2
    t_leg, t_turn = leg / speed, math.pi * radius / speed
    schedule = []
    for i in range(legs):
        schedule.append((t_leg, 0.0))
        if i < legs - 1:
            r = (1 if i % 2 == 0 else -1) * speed / radius
            schedule.append((t_turn, r))
    return schedule, speed


def run_survey(seed, depth=5990.0, method="profile", legs=5):
    ocean = Ocean()
    water = ocean.properties(depth)
    imu = Imu(ImuParams(seed=seed))
    dvl = Dvl(DvlParams(seed=seed + 1))
    ps = PressureSensor(PressureParams(seed=seed + 2))
    rng = np.random.default_rng(seed + 3)
    ins = Ins(InsParams(depth_method=method))
    pos = np.array([0.0, 0.0, depth])
    psi = 0.0
    p0 = InsParams()
    euler0 = np.array([0.0, 0.0, psi]) + rng.normal(
        0, [p0.init_roll_pitch_sigma] * 2 + [p0.init_heading_sigma]
    )
    ins.initialize(pos + rng.normal(0, p0.init_position_sigma, 3), euler0)
    schedule, u = lawnmower(legs=legs)
    steps = [(r) for dur, r in schedule for _ in range(round(dur / DT))]
    errors, nees, dist = [], [], 0.0
    r_prev = 0.0
    for r in steps:
        nu = np.array([u, 0, 0, 0, 0, r])
        nud = np.array([0, 0, 0, 0, 0, (r - r_prev) / DT])
        euler = np.array([0.0, 0.0, psi])
        omega, force = imu.sample(nu, nud, euler, water["g"], water["T"], water["p"], DT)
        ins.predict(omega, force, DT)
        # truth advances (midpoint heading)
        pos = pos + euler_to_r(0, 0, psi + 0.5 * r * DT) @ np.array([u, 0, 0]) * DT
        psi += r * DT
        dist += u * DT
        r_prev = r
        v_meas, _alt, ok = dvl.measure(nu, np.array([0.0, 0.0, psi]), SEAFLOOR - pos[2], water["c"])
        if ok:
            ins.update_dvl(v_meas, water["c"])
        ins.update_depth(ps.measure(water["p"] + 101325.0, 0.0))
        e_pos = ins.pos - pos
        e_att = so3_log(euler_to_r(0, 0, psi).T @ ins.rot)
        e = np.concatenate([e_pos, e_att])
        idx = [0, 1, 2, 6, 7, 8]
        nees.append(float(e @ np.linalg.solve(ins.cov[np.ix_(idx, idx)], e)))
        errors.append(e_pos)
    return np.array(errors), np.array(nees), dist


@pytest.fixture(scope="module")
def survey():
    return run_survey(seed=1)


def test_horizontal_error_is_a_fraction_of_a_percent_of_distance(survey):
    errors, _, dist = survey
    assert dist > 3000.0
    frac = np.hypot(*errors[-1, :2]) / dist
    assert 0.0005 <= frac <= 0.005


def test_filter_is_consistent_most_of_the_time(survey):
    _, nees, _ = survey
    upper = 16.81  # chi-square, 6 degrees of freedom, 99 %
    assert np.mean(nees < upper) > 0.9
    # the mean NEES of one survey depends on its noise: over seeds 1-6 it ranged 4.4-11.1
    # (average 8.5) with numpy's generator and 3.0-13.6 (average 8.5) with cosim's shared one
    # (components/noise.py); seed 1 gave 9.56 and now 10.4. The filter is somewhat confident
    # (1.4x the 6 degrees of freedom on average), never wildly (the fraction above holds)
    assert np.mean(nees) == pytest.approx(6.0, rel=0.8)


def test_depth_is_accurate_with_the_profile_method(survey):
    errors, _, _ = survey
    assert np.abs(errors[-1000:, 2]).max() < 1.5  # sensor accuracy class: 0.7 m


def _descent(current):
    ocean = Ocean()
    imu = Imu(ImuParams(seed=5))
    ps = PressureSensor(PressureParams(seed=6))
    ins = Ins()
    ins.initialize(np.zeros(3), np.zeros(3))
    pos = np.zeros(3)
    sig = []
    for k in range(6000):  # 600 s at 0.75 m/s down, drifting with the current, no DVL lock
        water = ocean.properties(pos[2])
        v = np.array([current[0], current[1], 0.75])
        omega, force = imu.sample(
            np.concatenate([v, np.zeros(3)]), np.zeros(6), np.zeros(3), water["g"], water["T"], water["p"], DT
        )
        ins.predict(omega, force, DT)
        pos = pos + v * DT
        ins.update_depth(ps.measure(ocean.properties(pos[2])["p"] + 101325.0, k * DT))
        sig.append(math.sqrt(ins.cov[0, 0] + ins.cov[1, 1]))
    return ins.pos - pos, np.array(sig)


def test_during_a_descent_without_lock_the_error_grows_with_the_current():
    current = np.array([0.08, -0.05])
    still, sig = _descent(np.zeros(2))
    drift, _ = _descent(current)
    # a steady current is no acceleration: the IMU cannot see it, the error is current x time
    np.testing.assert_allclose(drift[:2] - still[:2], -current * 600.0, atol=1e-6)
    # without it, the error is the inertial drift the filter expects (accelerometer bias)
    assert np.hypot(*still[:2]) < 3 * sig[-1]
    assert sig[-1] > 10 * sig[10]


@pytest.mark.parametrize(("method", "bound"), [("profile", 0.5), ("teos10", 15.0), ("unesco", 15.0)])
def test_depth_conversions_against_the_true_profile(method, bound):
    o = Ocean()
    for z in (1000.0, 3000.0, 6000.0):
        p = o.properties(z)["p"] + 101325.0
        assert abs(depth_from_pressure(p, method, 36.0) - z) < bound


def test_naive_conversion_is_1_6_percent_deep_at_6000_m():
    p = Ocean().properties(6000.0)["p"] + 101325.0
    assert depth_from_pressure(p, "naive", 36.0) / 6000.0 - 1 == pytest.approx(0.0156, abs=0.002)


def test_fused_compiled_step_equals_the_numpy_reference():
    a, b = Ins(), Ins(compiled=False)
    for ins in (a, b):
        ins.initialize(np.array([1.0, 2.0, 3.0]), np.array([0.01, -0.02, 0.3]))
    rng = np.random.default_rng(0)
    for k in range(300):
        w = rng.normal(size=3) * 0.01
        f = np.array([0.01, 0.02, -9.8]) + rng.normal(size=3) * 0.01
        y = np.array([0.5, 0.01, 0.02]) + rng.normal(size=3) * 0.005
        for ins in (a, b):
            ins.step(w, f, 0.1, y if k % 3 else None, 1520.0, 101325.0 + 3e4)
    np.testing.assert_allclose(a.xn, b.xn, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.cov, b.cov, rtol=0, atol=1e-8 * np.abs(b.cov).max())


def test_a_saturated_pressure_reading_is_not_fused_and_the_covariance_grows_honestly():
    # the gauge past its full scale: the INS drops the depth update; its depth variance grows
    # like an unaided vertical channel's, and the error stays within its own 3 sigma
    imu = Imu(ImuParams(seed=2))
    ps = PressureSensor(PressureParams(seed=3, full_scale=70e6))
    ocean = Ocean(OceanParams(seafloor_depth=10000.0))
    ins = Ins()
    z = 6790.0
    ins.initialize(np.array([0.0, 0.0, z]), np.zeros(3))
    sig, errs, aided = [], [], []
    for k in range(1200):  # 120 s sinking at 0.5 m/s through the gauge's full scale
        water = ocean.properties(z)
        omega, force = imu.sample(
            np.array([0, 0, 0.5, 0, 0, 0]), np.zeros(6), np.zeros(3), water["g"], water["T"], water["p"], DT
        )
        z += 0.5 * DT
        p_abs = ocean.properties(z)["p"] + 101325.0
        aided.append(ps.in_range(p_abs))
        ins.step(omega, force, DT, None, None, ps.measure(p_abs, k * DT), aided[-1])
        sig.append(math.sqrt(ins.cov[2, 2]))
        errs.append(ins.pos[2] - z)
    lost = aided.index(False)  # the gauge passes its full scale here
    assert 100 < lost < 1100 and not any(aided[lost:])
    after = np.array(sig[lost:])
    assert np.all(np.diff(after) > 0) and after[-1] > 1.005 * after[0]  # it knows less and less
    assert all(abs(e) < 3 * s + 0.05 for e, s in zip(errs, sig, strict=True))


def test_a_saturated_imu_sample_inflates_the_process_noise():
    a, b = Ins(), Ins()
    for ins in (a, b):
        ins.initialize(np.zeros(3), np.zeros(3))
    start = np.trace(a.cov[3:9, 3:9])
    w, f = np.zeros(3), np.array([0.0, 0.0, -9.8])
    for _ in range(10):
        a.step(w, f, 0.1, None, None, 101325.0 + 1e5, p_valid=False)
        b.step(w, f, 0.1, None, None, 101325.0 + 1e5, p_valid=False, imu_valid=False)
    grown_a, grown_b = np.trace(a.cov[3:9, 3:9]) - start, np.trace(b.cov[3:9, 3:9]) - start
    assert grown_b > 100 * grown_a > 0
