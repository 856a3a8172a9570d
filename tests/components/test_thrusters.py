"""Thrusters: lag, density scaling, asymmetry, deadband, saturation, inflow."""

import math

import numpy as np
import pytest

from components.thrusters import ThrusterParams, Thrusters

NU0 = np.zeros(6)


def test_rotor_step_response_has_the_configured_time_constant():
    th = Thrusters(ThrusterParams(tau=0.2))
    sp = np.full(8, 100.0)
    target = th.command_speed(sp, 1025.0)[0]
    for _ in range(20):  # 0.2 s in steps of 0.01 s
        th.step(sp, 1025.0, NU0, 0.01)
    assert th.n[0] / target == pytest.approx(1 - math.exp(-1), rel=1e-9)


def test_steady_thrust_equals_setpoint_and_thrust_scales_with_density():
    th = Thrusters()
    sp = np.array([50.0, -30.0, 10.0, 0.0, 120.0, -80.0, 5.0, 60.0])
    for _ in range(100):
        out = th.step(sp, 1054.9, NU0, 0.1)
    np.testing.assert_allclose(out["thrust"], sp, rtol=1e-6)
    n = th.n.copy()
    on = sp != 0
    ratio = th.thrust(n, 1054.9, np.zeros(8))[on] / th.thrust(n, 1024.4, np.zeros(8))[on]
    np.testing.assert_allclose(ratio, 1054.9 / 1024.4, rtol=1e-12)


def test_asymmetry_deadband_and_saturation():
    th = Thrusters()
    fwd, rev = th.max_thrust(1025.0)
    assert rev / fwd == pytest.approx(0.75, abs=0.01)
    assert fwd == pytest.approx(150.0, rel=0.01)
    n = th.command_speed(np.array([0.5, -0.5, 1e4, -1e4, 0, 0, 0, 0]), 1025.0)
    assert n[0] == 0 and n[1] == 0
    assert n[2] == th.params.n_max and n[3] == -th.params.n_max


def test_inflow_along_the_axis_reduces_thrust():
    th = Thrusters()
    n = np.full(8, 30.0)
    still = th.thrust(n, 1025.0, np.zeros(8))
    moving = th.thrust(n, 1025.0, th.inflow(np.array([1.0, 0, 0, 0, 0, 0])))
    assert np.all(moving[:4] < still[:4]) and np.allclose(moving[4:], still[4:])


def test_wrench_of_the_vectored_layout():
    th = Thrusters()
    f = np.array([10.0, 10.0, 10.0, 10.0, 0, 0, 0, 0])
    w = th.wrench(f)
    assert w[0] == pytest.approx(4 * 10 * math.sqrt(0.5))  # pure surge
    assert abs(w[1]) < 1e-12 and abs(w[5]) < 1e-12
    assert th.wrench(np.array([0, 0, 0, 0, 5.0, 5.0, 5.0, 5.0]))[2] == pytest.approx(20.0)


def test_compiled_step_equals_numpy_reference():
    a, b = Thrusters(), Thrusters()
    rng = np.random.default_rng(0)
    for _ in range(50):
        sp = rng.normal(0, 80, 8)
        sp[0] = 0.5  # inside the deadband
        nu = rng.normal(0, 0.3, 6)
        rho = 1020 + 40 * rng.random()
        x, y = a.step(sp, rho, nu, 0.1), b.step_reference(sp, rho, nu, 0.1)
        for k in ("thrust", "n", "power"):
            np.testing.assert_allclose(x[k], y[k], rtol=1e-12, atol=1e-12)
