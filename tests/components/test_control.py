"""The world-frame PID: anti-windup, deadband, yaw wrap, derivative on measurement, rotation."""

import math

import numpy as np
import pytest

from components.control import DEFAULT_AXES, Pid, PidAxis, VehicleController, wrap_angle


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_yaw_step_through_180_degrees_turns_the_short_way():
    pid = Pid(PidAxis(kp=10.0, ki=0.0, kd=0.0, limit=1e9), angular=True)
    out = pid.step(math.radians(-100.0), math.radians(170.0), 0.1)
    assert out == pytest.approx(10.0 * math.radians(90.0))  # +90 deg, not -270


def _surge(pid, steps=3000, dt=0.1, target=10.0, m=310.0, d=40.0):
    x = v = 0.0
    xs = []
    for _ in range(steps):
        f = pid.step(target, x, dt)
        v += (f - d * v) / m * dt
        x += v * dt
        xs.append(x)
    return np.array(xs)


def test_saturated_actuator_does_not_wind_up():
    axis = PidAxis(kp=120.0, ki=20.0, kd=300.0, limit=40.0)
    with_aw = _surge(Pid(axis, anti_windup=True))
    without = _surge(Pid(axis, anti_windup=False))
    over_aw, over_plain = with_aw.max() - 10.0, without.max() - 10.0
    assert over_aw < 0.8  # bound: under 8 % of the 10 m step (without anti-windup: over 100 %)
    assert over_plain > 10 * over_aw
    assert abs(with_aw[-1] - 10.0) < 0.05


def test_inside_the_deadband_the_output_is_constant():
    pid = Pid(PidAxis(kp=100.0, ki=5.0, kd=50.0, limit=1e3, deadband=0.05))
    pid.step(1.0, 0.0, 0.1)  # builds some integral
    outs = [pid.step(1.0, m, 0.1) for m in (0.97, 0.99, 1.02, 1.04, 0.96)]
    assert np.ptp(outs) == 0.0


def test_derivative_on_measurement_gives_no_kick_on_a_waypoint_jump():
    pid = Pid(PidAxis(kp=10.0, ki=0.0, kd=1000.0, limit=1e9))
    pid.step(0.0, 0.0, 0.1)
    assert pid.step(5.0, 0.0, 0.1) == pytest.approx(50.0)  # kp * e only


def test_world_forces_are_rotated_into_the_body_frame():
    c = VehicleController({k: PidAxis(10.0, 0.0, 0.0, 1e9) for k in DEFAULT_AXES})
    tau = c.step(np.array([5.0, 0.0, 0.0, math.pi / 2]), np.array([0.0, 0.0, 0.0, math.pi / 2]), 0.1)
    np.testing.assert_allclose(tau, [0.0, -50.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)  # facing east, target north
    tau = c.step(np.array([0.0, 0.0, 10.0, 0.0]), np.array([0.0, 0.0, 10.0, 0.0]), 0.1, feed_forward_z=26.0)
    assert tau[2] == pytest.approx(26.0)


def _hold(pid, x0, push, steps=3000, dt=0.1, m=400.0, d=40.0):
    """A sway axis held at 0 against a steady push (a current's drag), from x0 at rest."""
    x, v = x0, 0.0
    pid.previous = x0
    xs = []
    for _ in range(steps):
        f = pid.step(0.0, x, dt)
        v += (f + push - d * v) / m * dt
        x += v * dt
        xs.append(x)
    return np.array(xs)


def test_an_integral_held_outside_the_band_unwinds():
    """Recovery seed 20 (failure 4, centre timed out): the sway integrator, wound up earlier to
    +58 N and frozen by the 0.5 m band, balanced with the proportional pull (-66 N at 0.55 m)
    and a current's 8 N: the vehicle sat 0.55 m off its waypoint for the phase's 300 s. On a
    stalled axis an integral that would shrink integrates: the vehicle reaches its setpoint."""
    axis = DEFAULT_AXES["y"]
    pid = Pid(axis)
    pid.integral = 58.0 / axis.ki
    xs = _hold(pid, 0.55, push=8.0)
    assert abs(xs[-1]) < 0.02  # within the deadband of the setpoint (was: 0.55 m for good)
    assert np.argmax(np.abs(xs) < axis.integral_band) < 600  # inside the band within a minute
    # and it does not wind up the other way on the way in: no overshoot past the deadband band
    assert xs.min() > -0.1


def test_a_moving_axis_keeps_its_integral_outside_the_band():
    """While the measurement moves (a descent the heave loop lags), the band holds the integral
    (the trim it has learned) even where the error would shrink it: unwinding it there cost
    the full-depth vehicle its trim over the starfish (the Challenger Deep's reach, failure 7)."""
    axis = DEFAULT_AXES["z"]
    pid = Pid(axis)
    pid.integral = 30.0 / axis.ki
    z = 0.0
    pid.previous = z
    for _ in range(100):  # the setpoint 0.4 m above, the vehicle rising at 0.05 m/s toward it
        z -= 0.005
        pid.step(z - 0.4, z, 0.1)
        assert pid.integral == 30.0 / axis.ki
