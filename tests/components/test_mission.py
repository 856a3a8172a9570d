"""The mission state machine on scripted inputs: every transition and every timeout."""

import math

import numpy as np
import pytest

from components.mission import Mission, MissionInputs, MissionParams, Phase

SEABED = 6000.0
TARGET = np.array([30.0, 8.0])  # world north, east: unknown to the mission
#: the phases of a successful mission, in order
ORDER = [
    Phase.INIT, Phase.DESCENT, Phase.APPROACH, Phase.SURVEY, Phase.CENTRE, Phase.HOVER, Phase.DEPLOY,
    Phase.REACH, Phase.SUCTION, Phase.LIFT, Phase.TRANSPORT, Phase.RELEASE, Phase.STOW, Phase.DONE,
]  # fmt: skip


class World:
    """An ideal vehicle that is where it is told to be, a camera that sees the target
    below it, and an arm that reaches instantly and grasps when the cup is on."""

    def __init__(self, mission, grasp=True, reachable=True, drop_at=None, basket=None):
        self.m, self.pose, self.t = mission, np.array([0.0, 0.0, 0.0, 0.0]), 0.0
        self.grasp, self.reachable, self.grasped = grasp, reachable, False
        #: drop_at: the phase in which the starfish comes off the cup (None: it does not);
        #: basket: None (not reported), or whether a released starfish lands in the basket
        self.drop_at, self.basket, self.in_basket = drop_at, basket, False

    def inputs(self):
        alt = SEABED - self.pose[2]
        rel = TARGET - self.pose[:2]
        c, s = np.cos(self.pose[3]), np.sin(self.pose[3])
        off = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], alt])
        seen = alt < 5.0 and np.hypot(*rel) < 1.5
        o = self.m.out
        return MissionInputs(
            self.t,
            self.pose.copy(),
            alt,
            alt < 200.0,
            bool(seen),
            off,
            True,
            self.reachable,
            o.arm_target.copy(),
            self.grasped,
            None if self.basket is None else self.in_basket,
        )

    def step(self, dt=0.1, follow=True):
        out = self.m.step(self.inputs())
        if follow:
            wp = out.waypoint
            dz = 20.0 * dt if out.free_z else np.clip(wp[2] - self.pose[2], -2.0, 2.0)  # sinks when free
            self.pose = np.array([wp[0], wp[1], min(self.pose[2] + dz, SEABED - 0.3), wp[3]])
        self.grasped = (
            self.grasp
            and out.suction
            and out.phase in (Phase.REACH, Phase.SUCTION, Phase.LIFT, Phase.TRANSPORT)
        ) or (self.grasped and out.suction)
        if self.drop_at is not None and out.phase == self.drop_at:
            self.grasped = False  # torn off the cup
        if self.basket is not None and out.phase == Phase.RELEASE and not self.grasped:
            self.in_basket = self.basket
        self.t += dt
        return out


def run(world, until=20000.0, **kw):
    seen = []
    while world.t < until:
        out = world.step(**kw)
        if not seen or seen[-1] != out.phase:
            seen.append(out.phase)
        if out.done or out.failed:
            break
    return seen


def test_every_phase_in_order_to_done():
    m = Mission()
    w = World(m)
    phases = run(w)
    assert phases == ORDER
    assert m.out.release_weight and m.out.done and not m.out.failed
    assert np.allclose(m.target_world, TARGET, atol=1e-6)


def test_descent_uses_the_dvl_altitude_not_the_depth():
    m = Mission()
    w = World(m)
    while m.out.phase != Phase.APPROACH:
        w.step()
    assert SEABED - w.pose[2] < m.params.release_altitude + 2.0


@pytest.mark.parametrize("phase", ORDER[:-1])  # every phase but done
def test_each_phase_times_out_into_failed(phase):
    timeouts = {p: 1e9 for p in MissionParams().timeouts}
    timeouts[phase] = 0.0  # this phase times out immediately
    m = Mission(MissionParams(timeouts=timeouts))
    w = World(m)
    run(w)
    assert m.out.failed and m.out.failure == phase and m.out.phase == Phase.FAILED


def test_a_survey_without_target_fails_as_target_lost():
    global TARGET
    saved, TARGET = TARGET, np.array([500.0, 500.0])
    try:
        m = Mission()
        run(World(m))
        assert m.out.failed and m.out.failure == 100
    finally:
        TARGET = saved


def test_unreachable_target_and_lost_attachment_fail_with_their_reason():
    m = Mission()
    run(World(m, reachable=False))
    assert m.out.failure == 101
    m = Mission()
    run(World(m, grasp=False), until=20000.0)
    assert m.out.failed and m.out.failure == Phase.REACH  # the cup never holds: the reach phase times out


def test_hover_puts_the_target_at_the_grasp_offset_and_transport_clears_the_rim():
    p = MissionParams(
        grasp_offset=(0.85, 0.1), basket=(0.95, 0.35, 0.33), basket_clearance=0.25, lift_height=0.5
    )
    w = World(Mission(p))
    targets, hover_offsets = [], []
    while w.t < 20000.0 and not (w.m.out.done or w.m.out.failed):
        out = w.step()
        if out.phase == Phase.HOVER:
            hover_offsets.append(w.inputs().target_offset[:2])
        if out.phase == Phase.TRANSPORT and (not targets or not np.allclose(targets[-1], out.arm_target)):
            targets.append(out.arm_target.copy())
    assert w.m.out.done
    # hovering, the target sits where the arm and the camera want it, in the vehicle frame
    np.testing.assert_allclose(hover_offsets[-1], p.grasp_offset, atol=1e-9)
    # transport in three legs: swing at the lift height to the basket's azimuth, over it, down
    base = np.array(p.arm_base)
    lifted = w.m.target_vehicle - np.array([0, 0, p.lift_height])
    start, swung, above, drop = targets  # the first: the lift point, on the step that ends the lift
    np.testing.assert_allclose(start, lifted)
    assert np.isclose(swung[2], lifted[2])
    assert np.isclose(np.hypot(*(swung - base)[:2]), np.hypot(*(lifted - base)[:2]))
    azimuth = np.arctan2(*(np.array(p.basket) - base)[1::-1])
    assert np.isclose(np.arctan2(*(swung - base)[1::-1]), azimuth)
    np.testing.assert_allclose(above, np.array(p.basket) - [0, 0, p.basket_clearance])
    np.testing.assert_allclose(drop, p.basket)


def test_the_descent_is_a_free_fall_tracked_by_the_ship_and_the_survey_is_not():
    m = Mission()
    w = World(m)
    seen = {}
    while not (m.out.done or m.out.failed):
        out = w.step()
        seen[out.phase] = (out.free_xy, out.free_z, out.usbl)  # as it ends
    assert seen[Phase.DESCENT] == (True, True, True)  # on the weight, heading only, USBL fixes
    assert seen[Phase.APPROACH][:2] == (False, False)
    assert seen[Phase.SURVEY][2] is False and seen[Phase.HOVER][2] is False  # DVL-aided INS alone


class BlindBelow(World):
    """The camera loses the target below 2 m: the mission climbs back to look, then gives up."""

    def inputs(self):
        i = super().inputs()
        if i.altitude < 2.0:
            i.detected = False
        return i


def test_a_target_lost_on_the_way_down_is_looked_for_again_a_few_times_then_the_mission_fails():
    m = Mission(MissionParams(max_retries=2, lost_time=5.0))
    phases = run(BlindBelow(m))
    assert m.out.failed and m.out.failure == 100
    assert m.retries == 3
    # it never went on to the grasp with the target out of sight
    assert Phase.DEPLOY not in phases


@pytest.mark.parametrize("phase", [Phase.LIFT, Phase.TRANSPORT])
def test_a_starfish_torn_off_on_the_way_is_attachment_lost_never_done(phase):
    m = Mission()
    phases = run(World(m, drop_at=phase, basket=True))
    assert m.out.failed and not m.out.done and m.out.failure == 102
    assert phases[-2] == phase and Phase.DONE not in phases


def test_a_starfish_that_misses_the_basket_is_a_failure_not_done():
    m = Mission()
    phases = run(World(m, basket=False))
    assert m.out.failed and not m.out.done and m.out.failure == 103
    assert phases[-2] == Phase.RELEASE and Phase.DONE not in phases
    # and in the basket it is done
    m = Mission()
    assert run(World(m, basket=True))[-1] == Phase.DONE and m.out.done


def test_with_a_site_it_transits_there_and_surveys_an_area_sized_by_the_uncertainty():
    global TARGET
    saved = TARGET
    TARGET = np.array([60.0, -35.0])  # the starfish, 1.5 m from the surveyed site below
    try:
        m = Mission(MissionParams(site=(61.0, -36.0), site_sigma=2.0, coverage_sigmas=3.0))
        w = World(m)
        phases = run(w)
        assert phases[:4] == [Phase.INIT, Phase.DESCENT, Phase.APPROACH, Phase.TRANSIT]
        assert phases[-1] == Phase.DONE and np.allclose(m.target_world, TARGET, atol=1e-6)
        # the lawnmower around the site: +-3 sigma of the site's 2 m (the INS reports 0 here)
        if Phase.SURVEY in phases:
            xs = [p[0] for p in m.lane_points]
            ys = [p[1] for p in m.lane_points]
            assert min(xs) == pytest.approx(61.0 - 6.0) and max(xs) == pytest.approx(61.0 + 6.0)
            assert max(ys) - min(ys) >= 12.0 - 1e-9
    finally:
        TARGET = saved


def test_the_survey_area_grows_with_the_ins_uncertainty():
    m = Mission(MissionParams(site=(0.0, 0.0), site_sigma=1.0, lane_spacing=2.0))
    m.survey.start(m, np.array([0.0, 0.0]), 0.0, centred=True, sigma=0.0)
    small = len(m.lane_points)
    m.survey.start(m, np.array([0.0, 0.0]), 0.0, centred=True, sigma=5.0)
    big = m.lane_points
    half = 3.0 * math.hypot(5.0, 1.0)
    assert len(big) > small and max(p[0] for p in big) == pytest.approx(half)
    assert len(big) // 2 == math.ceil(2 * half / 2.0) + 1  # lanes, two points each


def test_touching_the_seabed_or_losing_the_depth_reference_fails_with_its_code():
    m = Mission()
    w = World(m)
    while m.out.phase != Phase.SURVEY:
        w.step()
    i = w.inputs()
    i.seabed_contact = True
    m.step(i)
    assert m.out.failed and m.out.failure == 104
    m = Mission()
    w = World(m)
    while m.out.phase != Phase.APPROACH:
        w.step()
    i = w.inputs()
    i.depth_valid = False
    m.step(i)
    assert m.out.failed and m.out.failure == 105
    # during the free fall an out-of-range gauge is no failure (nothing flies on the depth)
    m = Mission()
    w = World(m)
    while m.out.phase != Phase.DESCENT:
        w.step()
    i = w.inputs()
    i.depth_valid = False
    m.step(i)
    assert not m.out.failed
