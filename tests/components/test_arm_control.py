"""Geometric IK (eqs. 1-3) and the acceleration feed-forward law (eq. 4)."""

import math

import numpy as np
import pytest

from components.arm_control import ArmController, ArmGeometry, Quintic, fk, ik

G = ArmGeometry()


def test_ik_of_thousands_of_reachable_targets_returns_them_through_fk():
    rng = np.random.default_rng(0)
    n = 0
    while n < 5000:
        q = np.array([rng.uniform(-math.pi, math.pi), rng.uniform(-1.2, 1.8), rng.uniform(-2.9, -0.05)])
        target = fk(q, G)
        q_ik, ok = ik(target, G)
        if not ok:
            continue
        assert np.max(np.abs(fk(q_ik, G) - target)) < 1e-9
        n += 1


def test_targets_outside_the_workspace_are_flagged_not_nan():
    for target in ([1.5, 0, 0], [0.0, 0.0, 0.05], [0, 0.95, 0.1]):
        q, ok = ik(np.array(target), G)
        assert not ok and np.all(np.isfinite(q))


def test_elbow_down_branch_as_in_the_paper():
    q, ok = ik(np.array([0.6, 0.0, 0.3]), G)
    assert ok and q[2] < 0


def _track(feed_forward, dt=0.01, seconds=8.0):
    q0, goal = np.zeros(3), np.array([1.0, -0.5, -1.2])
    c = ArmController(feed_forward=feed_forward, min_duration=4.0, feedback="measured")
    c.reset(q0)
    c.plan(goal)
    q, qd = q0.copy(), np.zeros(3)
    errs = []
    for _ in range(round(seconds / dt)):
        qt, _, _ = c.trajectory.at(c.t_traj)
        errs.append(np.max(np.abs(q - qt)))
        qdd = c.step(q, qd, dt)  # a double-integrator joint: the command is the acceleration
        qd = qd + qdd * dt
        q = q + qd * dt
    return np.array(errs), q


def test_feed_forward_removes_most_of_the_lag():
    with_ff, q_end = _track(True)
    without, _ = _track(False)
    assert with_ff.max() < 0.05 * without.max()
    # at rest within the brake's tolerance of the goal (the brake then holds the setpoint)
    np.testing.assert_allclose(q_end, [1.0, -0.5, -1.2], atol=ArmController().brake_tolerance)


def test_tracking_error_decays_as_the_gains_predict():
    # from an initial offset with a resting target: e'' + kv e' + kp e = 0 (critically damped for 8/16)
    c = ArmController(feedback="measured")
    c.reset(np.zeros(3))
    dt = 0.001
    q, qd = np.array([0.1, 0.0, 0.0]), np.zeros(3)
    es = []
    for _ in range(3000):
        qdd = c.step(q, qd, dt)
        qd = qd + qdd * dt
        q = q + qd * dt
        es.append(q[0])
    t = np.arange(1, 3001) * dt
    analytic = 0.1 * (1 + 4 * t) * np.exp(-4 * t)  # roots -4, -4
    assert np.max(np.abs(np.array(es) - analytic)) < 2e-4


def test_quintic_is_rest_to_rest_and_respects_the_speed_limit():
    c = ArmController(max_speed=0.5)
    c.reset(np.zeros(3))
    c.plan(np.array([1.5, 0.0, 0.0]))
    traj = c.trajectory
    speeds = [np.max(np.abs(traj.at(t)[1])) for t in np.linspace(0, traj.duration, 500)]
    assert max(speeds) == pytest.approx(0.5, rel=1e-3)
    q, v, a = traj.at(traj.duration)
    assert np.allclose(q, [1.5, 0, 0]) and not v.any() and not a.any()
    assert isinstance(traj, Quintic)


def test_ik_with_a_tool_at_right_angles_to_the_forearm_round_trips():
    from dataclasses import replace

    g = replace(ArmGeometry(), tool=0.05)
    rng = np.random.default_rng(9)
    n = 0
    for _ in range(2000):
        target = rng.uniform([-0.2, -0.6, 0.0], [0.9, 0.6, 0.9])
        q, ok = ik(target, g)
        if ok:
            n += 1
            np.testing.assert_allclose(fk(q, g), target, atol=1e-9)
    assert n > 200


def test_a_blocked_arm_does_not_wind_up_the_setpoint():
    # the arm is stopped (in contact): eq. 4 alone would integrate q_des without bound
    c = ArmController(ArmGeometry())
    q = np.array([0.0, 0.5, -1.0])
    c.reset(q)
    c.plan(q + np.array([0.0, 0.6, 0.0]))
    for _ in range(400):
        c.step(q, np.zeros(3), 0.01)
    assert abs(c.q_des[1] - q[1]) <= c.max_lead + 1e-12
    assert c.qd_des[1] == 0.0


def test_the_brake_parks_the_setpoint_on_the_goal_and_stops_integrating():
    c = ArmController(feedback="measured")
    c.reset(np.zeros(3))
    c.plan(np.array([0.2, -0.1, -0.3]))
    c.t_traj = c.trajectory.duration + 1.0  # the trajectory is over
    near = np.array([0.2 + 5e-5, -0.1, -0.3])  # within the tolerance, at rest
    for _ in range(50):
        assert not np.any(c.step(near, np.zeros(3), 0.1))
    np.testing.assert_array_equal(c.q_des, [0.2, -0.1, -0.3])
    np.testing.assert_array_equal(c.qd_des, 0.0)
    # outside it, eq. 4 acts again
    assert np.any(c.step(near + 0.01, np.zeros(3), 0.1))


def test_on_the_setpoint_eq4_is_the_same_whatever_the_measurement_delay():
    # feedback="setpoint": eq. 4's PD acts on the state it integrates, so a measurement one
    # step late (a Jacobi master) changes nothing as long as the arm keeps up (max_lead)
    def run(delay):
        c = ArmController()
        c.reset(np.zeros(3))
        c.plan(np.array([0.4, -0.3, -0.6]))
        q_hist = [np.zeros(3)] * (delay + 1)
        out = []
        for _ in range(60):
            q = q_hist[-1 - delay]
            c.step(q, np.zeros(3), 0.1)
            out.append(c.q_des.copy())
            q_hist.append(c.q_des.copy())  # a stiff servo: the joint reaches the setpoint
        return np.array(out)

    a, b = run(0), run(1)
    moving = int(np.argmax(np.all(a == a[-1], axis=1)))  # until the brake parks it on the goal
    assert moving > 20
    np.testing.assert_array_equal(a[:moving], b[:moving])
    np.testing.assert_array_equal(a[-1], b[-1])  # the brake (on the measurement) a step later


def test_on_the_setpoint_an_offset_decays_as_the_gains_predict():
    # e = q_des - reference: e'' + kv e' + kp e = 0 on the integrated state itself
    c = ArmController()
    c.reset(np.zeros(3))
    c.q_des = np.array([0.1, 0.0, 0.0])  # displaced from the resting reference q_goal = 0
    dt = 0.001
    es = []
    for _ in range(3000):
        c.step(c.q_des.copy(), c.qd_des.copy(), dt)
        es.append(c.q_des[0])
    t = np.arange(1, 3001) * dt
    analytic = 0.1 * (1 + 4 * t) * np.exp(-4 * t)
    assert np.max(np.abs(np.array(es) - analytic)) < 2e-4
