"""The pybullet arm: statics against the analytic wrench, each suction condition, the
holding-force limit, setpoint tracking, independent instances and determinism."""

import math

import numpy as np
import pybullet as pb
import pytest

from components.arm_control import ArmGeometry, ik
from components.arm_physics import ArmPhysics, ArmPhysicsParams
from components.frames import rotation

RHO, G = 1054.9, 9.81
P = ArmPhysicsParams()
TOP = np.array([P.target[0], P.target[1], P.seafloor_depth - P.target_thickness])
WRIST = np.array([0.4, 0.0, 0.5])  # wrist over the starfish, arm base frame
POSE = np.concatenate([TOP - np.array(P.base) - WRIST - [0, 0, P.cup_length], np.zeros(3)])
Q_PRE = ik(WRIST - [0, 0, 0.1], ArmGeometry())[0]
Q_CONTACT = ik(WRIST + np.array([0, 0, 0.01]), ArmGeometry())[0]


def hold(arm, q, seconds, suction=False, pose=POSE):
    for _ in range(round(seconds / 0.1)):
        arm.step(0.1, q, np.zeros(3), suction, pose, RHO, G)


def approach(arm, duration=4.0, suction=True, pose=POSE, end=Q_CONTACT):
    """Lower the cup onto the starfish along a joint-space line; True once grasped."""
    n = round(duration / 0.1)
    rate = (end - Q_PRE) / duration
    for k in range(n + 1):
        q = Q_PRE + (end - Q_PRE) * k / n
        arm.step(0.1, q, rate if k < n else np.zeros(3), suction, pose, RHO, G)
        if arm.grasped:
            return True
    return False


def lift(arm, duration=4.0, suction=True):
    """Raise the cup back to the pre-grasp pose along a joint-space line."""
    n = round(duration / 0.1)
    for k in range(1, n + 1):
        arm.step(
            0.1,
            Q_CONTACT + (Q_PRE - Q_CONTACT) * k / n,
            (Q_PRE - Q_CONTACT) / duration,
            suction,
            POSE,
            RHO,
            G,
        )
    hold(arm, Q_PRE, 1.0, suction)


@pytest.fixture
def arm():
    a = ArmPhysics(P, q0=tuple(Q_PRE))
    hold(a, Q_PRE, 6.0)
    yield a
    a.close()


def test_static_wrench_is_the_weight_in_water_of_the_links():
    # still water, arm braked: F = sum m g (1 - buoyancy fraction * rho/1025) straight down,
    # M = sum r x F about the vehicle origin
    a = ArmPhysics(P)
    try:
        q = np.array(a.q0)
        hold(a, q, 3.0)
        masses = np.array(a.link_masses)
        wet = masses * G - RHO * np.array(a.link_volumes) * G
        np.testing.assert_allclose(a.wrench[:3], [0, 0, wet.sum()], rtol=0.01, atol=0.01 * wet.sum())
        pos = np.array([s[0] for s in pb.getLinkStates(a.arm, [0, 1, 2, 3], physicsClientId=a.cid)])
        m = sum(np.cross(a.to_body(r), [0, 0, w]) for r, w in zip(pos, wet, strict=True))
        np.testing.assert_allclose(a.wrench[3:], m, atol=0.01 * np.abs(m).max())
    finally:
        a.close()


def test_static_wrench_turns_with_the_vehicle():
    pose = np.array([0, 0, 100.0, 0.1, -0.2, 0.7])
    a = ArmPhysics(P)
    try:
        hold(a, np.array(a.q0), 3.0, pose=pose)
        assert a.quiescent
        wet = (np.array(a.link_masses) - RHO * np.array(a.link_volumes)) * G
        f_world = rotation(*pose[3:]) @ a.wrench[:3]
        np.testing.assert_allclose(f_world, [0, 0, wet.sum()], atol=0.01 * wet.sum())
    finally:
        a.close()


def test_joints_track_a_setpoint(arm):
    q = Q_PRE + np.array([0.3, 0.2, -0.2])
    hold(arm, q, 5.0)
    assert np.abs(arm.joints()[0] - q).max() < 0.02


def test_grasp_when_slow_aligned_touching_and_pumping(arm):
    assert approach(arm)
    lift(arm)
    assert arm.grasped
    face, axis = arm.cup_pose()
    # the suction has drawn the starfish onto the cup face
    assert np.linalg.norm(arm.object_pose() - (face + axis * P.target_thickness / 2)) < 0.005
    assert arm.object_pose()[2] < TOP[2] - 0.05  # lifted off the seabed


def test_no_grasp_without_the_pump(arm):
    assert not approach(arm, suction=False)


def test_no_grasp_when_too_fast(arm):
    # driven 5 cm into the seabed in 0.5 s: the cup meets the starfish too fast to seal
    end = ik(WRIST + np.array([0, 0, 0.05]), ArmGeometry())[0]
    n = round(0.5 / P.time_step)
    for k in range(1, n + 1):
        arm.step(P.time_step, Q_PRE + (end - Q_PRE) * k / n, (end - Q_PRE) / 0.5, True, POSE, RHO, G)
        if arm.last_check.get("touching"):
            break
    assert arm.last_check["speed"] > 2 * P.max_approach_speed
    assert not arm.grasped


def test_no_grasp_when_misaligned():
    # the vehicle pitched by 25 degrees tilts the cup away from the starfish's normal
    a = ArmPhysics(P, q0=tuple(Q_PRE))
    try:
        pose = POSE.copy()
        pose[4] = math.radians(25)
        hold(a, Q_PRE, 3.0, pose=pose)
        for k in range(60):
            a.step(0.1, Q_PRE + (Q_CONTACT - Q_PRE) * min(1.0, k / 40), np.zeros(3), True, pose, RHO, G)
            assert not a.grasped
    finally:
        a.close()


def test_no_grasp_out_of_reach(arm):
    hold(arm, Q_PRE, 5.0, suction=True)  # 10 cm above the starfish, pump on
    assert not arm.grasped


def test_a_jerked_lift_tears_the_starfish_off():
    # a strong arm stepped to the pre-grasp pose: the starfish's drag and inertia exceed dP * pi r^2
    arm = ArmPhysics(ArmPhysicsParams(max_torque=(200.0, 200.0, 120.0)), q0=tuple(Q_PRE))
    try:
        hold(arm, Q_PRE, 6.0)
        assert approach(arm)
        hold(arm, Q_PRE, 1.0, suction=True)
        assert not arm.grasped
    finally:
        arm.close()


def test_pump_off_releases(arm):
    assert approach(arm)
    lift(arm)
    assert arm.grasped
    hold(arm, Q_PRE, 0.2, suction=False)
    assert not arm.grasped


@pytest.mark.parametrize(("pull", "held"), [(0.8, True), (1.2, False)])
def test_the_cup_lets_go_above_the_holding_force(arm, pull, held):
    assert approach(arm)
    lift(arm)
    assert arm.grasped
    force = pull * P.holding_force  # dP * pi r^2 = 141 N
    for _ in range(20):
        pb.applyExternalForce(
            arm.target, -1, [0, 0, force], arm.object_pose().tolist(), pb.WORLD_FRAME, physicsClientId=arm.cid
        )
        arm.step(P.time_step, Q_PRE, np.zeros(3), True, POSE, RHO, G)
    assert arm.grasped is held


def test_instances_are_independent_and_deterministic():
    a, b = ArmPhysics(P, q0=tuple(Q_PRE)), ArmPhysics(P, q0=tuple(Q_PRE))
    try:
        assert a.cid != b.cid
        hold(a, Q_PRE, 2.0)
        hold(b, Q_PRE, 2.0)
        assert approach(a)
        hold(b, Q_PRE + 0.2, 1.0)
        assert not b.grasped
        b.close()
        lift(a)  # closing one leaves the other running
        assert a.grasped
    finally:
        a.close()
        b.close()
    runs = []
    for _ in range(2):
        c = ArmPhysics(P, q0=tuple(Q_PRE))
        hold(c, Q_PRE, 2.0)
        approach(c)
        runs.append((c.wrench.copy(), c.object_pose()))
        c.close()
    assert runs[0][0].tobytes() == runs[1][0].tobytes()
    assert runs[0][1].tobytes() == runs[1][1].tobytes()


def test_holding_a_starfish_adds_its_weight_in_water():
    # a dense "starfish" (a stone, 1 kg at 2500 kg/m^3) so its 5.7 N weight in water stands out
    p = ArmPhysicsParams(target_mass=1.0, target_density=2500.0)
    a = ArmPhysics(p, q0=tuple(Q_PRE))
    try:
        hold(a, Q_PRE, 4.0)
        assert approach(a)
        lift(a)
        hold(a, Q_PRE, 3.0, suction=True)
        assert a.grasped
        held = a.wrench.copy()
        obj = a.to_body(a.object_pose())
        a.step(0.1, Q_PRE, np.zeros(3), False, POSE, RHO, G)  # pump off, the stone drops
        hold(a, Q_PRE, 3.0)
        empty = a.wrench.copy()
        # its density is the surface one, scaled with the water's (it compresses like the sea)
        w = p.target_mass * G * (1 - 1025.0 / p.target_density)
        np.testing.assert_allclose(held[:3] - empty[:3], [0, 0, w], atol=0.01 * w)
        np.testing.assert_allclose(held[3:] - empty[3:], np.cross(obj, [0, 0, w]), atol=0.02 * w)
    finally:
        a.close()


def test_joint_limits_hold_against_setpoints_beyond_them(arm):
    hold(arm, np.array([0.0, 3.0, 0.8]), 6.0)  # beyond q_max of joints 2 and 3
    q = arm.joints()[0]
    assert q[1] <= P.q_max[1] + 0.01 and q[2] <= P.q_max[2] + 0.01


def test_quiescent_mode_gives_the_full_physics_wrench_and_follows_the_vehicle():
    a = ArmPhysics(P)
    try:
        q = np.array(a.q0)
        for _ in range(P.settle_steps + 1):  # braked, not yet quiescent
            a.step(0.1, q, np.zeros(3), False, POSE, RHO, G)
        assert not a.quiescent
        full = a.wrench.copy()
        face = a.to_body(a.cup_pose()[0])
        a.step(0.1, q, np.zeros(3), False, POSE, RHO, G)
        assert a.quiescent
        np.testing.assert_allclose(a.wrench, full, atol=1e-3)
        moved = POSE + np.array([1.0, -2.0, -3.0, 0.1, 0.05, 1.0])
        a.step(0.1, q, np.zeros(3), False, moved, RHO, G)
        assert a.quiescent
        np.testing.assert_allclose(a.to_body(a.cup_pose()[0]), face, atol=1e-12)
        a.step(0.1, q, np.zeros(3), True, moved, RHO, G)  # the pump wakes it, where it was
        assert not a.quiescent
        assert np.linalg.norm(a.to_body(a.cup_pose()[0]) - face) < 0.005
    finally:
        a.close()


def test_the_seal_holds_while_the_vehicle_rises_off_the_seabed(arm):
    # the mount follows the vehicle substep by substep: a 0.4 m/s rise plucks the starfish
    # off the seabed with a load far below dP * pi r^2 (a once-per-step jump gave ~135 N)
    assert approach(arm)
    pose = POSE.copy()
    for _ in range(30):
        pose = pose + np.array([0, 0, -0.04, 0, 0, 0])
        arm.step(0.1, Q_CONTACT, np.zeros(3), True, pose, RHO, G)
        assert arm.grasped
        assert arm._load() < 0.2 * P.holding_force
    assert arm.object_pose()[2] < TOP[2] - 1.0


def test_the_plain_float_quiescent_step_equals_the_array_one():
    a = ArmPhysics(P)
    try:
        q = np.array(a.q0)
        for _ in range(P.settle_steps + 2):
            a.step(0.1, q, np.zeros(3), False, POSE, RHO, G)
        assert a.quiescent and a.sleeping_through(tuple(q.tolist()), (0.0, 0.0, 0.0), False)
        assert not a.sleeping_through(tuple(q.tolist()), (0.0, 0.1, 0.0), False)
        assert not a.sleeping_through(tuple(q.tolist()), (0.0, 0.0, 0.0), True)
        rng = np.random.default_rng(4)
        for _ in range(20):
            pose = POSE + rng.normal(0, [3, 3, 3, 0.1, 0.1, 2.0])
            ee, obj, ob, w = a.quiet_step(tuple(pose.tolist()), RHO * 1.01, G)
            a.step(0.1, q, np.zeros(3), False, pose, RHO * 1.01, G)  # the array path, same pose
            np.testing.assert_allclose(ee, a.cup_pose()[0], rtol=0, atol=1e-9)
            np.testing.assert_allclose(obj, a.object_pose(), rtol=0, atol=1e-9)
            np.testing.assert_allclose(ob, a.to_body(a.object_pose()), rtol=0, atol=1e-9)
            np.testing.assert_allclose(w, a.wrench, rtol=1e-12, atol=1e-9)
    finally:
        a.close()


@pytest.mark.parametrize("heave", [0.05, 0.15, 0.3])
def test_a_starfish_in_the_basket_stays_there_as_the_vehicle_heaves_and_the_arm_stows(heave):
    """Failure 103 of seed 11 (c54af15): the arm folds after the release, the vehicle pitches
    meanwhile (the tray rose at about 5 cm/s), and the basket's floor, teleported with the
    vehicle under the resting starfish, pushed it only by its penetration until it went through
    the 1 cm floor. The tray carries what lies in it (the vehicle frame's fictitious forces
    neglected, as for the arm). Here the tray rises at 5-30 cm/s while the vehicle pitches."""
    from components.arm_control import STOW

    a = ArmPhysics(P, q0=tuple(Q_PRE))
    try:
        a.step(0.1, Q_PRE, np.zeros(3), False, POSE, RHO, G)
        r = rotation(*POSE[3:])
        drop = np.array(P.basket) - np.array([0.0, 0.0, P.target_thickness / 2 + 0.002])
        pb.resetBasePositionAndOrientation(a.target, (POSE[:3] + r @ drop).tolist(), [0, 0, 0, 1],
                                           physicsClientId=a.cid)  # fmt: skip
        awake = np.full(3, 1e-9)  # (a joint rate keeps the arm out of its quiescent mode)
        for _ in range(20):  # it settles on the tray's floor
            a.step(0.1, Q_PRE, awake, False, POSE, RHO, G)
        assert a.in_basket() and not a.quiescent
        rest = a.to_body(a.object_pose())
        pose = POSE.copy()
        n = 40
        for k in range(n):  # fold to the stowed pose in 4 s while the vehicle rises and pitches
            pose = pose + np.array([0.0, 0.0, -heave * 0.1, 0.0, 0.0, 0.0])
            pose[4] = 0.05 * math.sin(2 * math.pi * k / n)
            q = Q_PRE + (np.array(STOW) - Q_PRE) * min(1.0, (k + 1) / (0.75 * n))
            a.step(0.1, q, np.zeros(3), False, pose, RHO, G)
            assert a.in_basket(), (k, a.to_body(a.object_pose()) - np.array(P.basket))
        assert np.linalg.norm(a.to_body(a.object_pose()) - rest) < 0.02
    finally:
        a.close()
