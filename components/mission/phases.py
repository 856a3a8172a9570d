"""One handler per phase of the mission, each with the state that is its own.

A handler is called every control period while its phase lasts, after the checks every
phase shares (:meth:`components.mission.Mission.step`); it writes the commands into
``m.out`` and moves the mission on with ``m.go`` or ``m.fail``. The phases, in order:

- init: hold where the vehicle is for ``init_time`` (the surface fix).
- descent: sink on the descent weight, heading held, until the DVL reports the seabed within
  ``release_altitude``; then drop the weight.
- approach: down to ``survey_altitude`` above the seabed (DVL altitude, not pressure).
- transit: to the site surveyed from the ship (when one is given), on the USBL-aided INS.
- survey: the lawnmower, at constant altitude, heading along each lane, at ``survey_speed``.
- centre: on a detection, fix the target's position and move above it, then down to the
  grasp altitude; hover: settle within ``hover_tolerance`` for ``settle_time``.
- deploy / reach / suction / lift / transport / release / stow: the arm goes to a point
  above the target, down onto it, the pump seals the cup, it lifts, carries the target to
  the basket, lets go, and folds away.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .plan import MissionInputs, Phase, beside, carrot, lawnmower
from .state import MissionState

__all__ = [
    "Init",
    "Descent",
    "Approach",
    "Transit",
    "Survey",
    "Centre",
    "Hover",
    "Deploy",
    "Reach",
    "Suction",
    "Lift",
    "Transport",
    "Release",
    "Stow",
]


class Init:
    """Hold where the vehicle is until ``init_time`` (the surface fix settles the INS)."""

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Hold the pose; start the descent at ``init_time``."""
        m.out.waypoint = np.array([i.pose[0], i.pose[1], i.pose[2], i.pose[3]])
        if i.t >= m.params.init_time:
            m.go(Phase.DESCENT, i.t)


class Descent:
    """Free fall on the descent weight, heading held; the weight goes at ``release_altitude``."""

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Sink; drop the weight when the DVL reports the seabed near enough."""
        o = m.out
        # the waypoint follows, so that the approach starts from where the vehicle is
        o.free_xy = o.free_z = True
        o.waypoint = np.array([i.pose[0], i.pose[1], i.pose[2], o.waypoint[3]])
        if i.altitude_valid and i.altitude < m.params.release_altitude:
            o.release_weight = True
            o.free_xy = o.free_z = False
            m.go(Phase.APPROACH, i.t)


class Survey:
    """The lawnmower: its lane points, and the one flown to."""

    def __init__(self) -> None:
        self.lane_points: list[NDArray[np.float64]] = []
        self.lane_index = 0

    def start(
        self, m: MissionState, at: NDArray[np.float64], t: float, centred: bool = False, sigma: float = 0.0
    ) -> None:
        """Start the lawnmower: from ``at``, or (``centred``) around it, sized to the uncertainty."""
        p, o = m.params, m.out
        o.usbl = False  # from here on, dead reckoning on the DVL
        if centred:
            half = p.coverage_sigmas * math.hypot(sigma, p.site_sigma)
            lanes = max(2, math.ceil(2 * half / p.lane_spacing) + 1)
            width = (lanes - 1) * p.lane_spacing
            start = np.array([at[0] - half, at[1] - width / 2])
            self.lane_points = lawnmower(p, start, o.waypoint[2], lanes, 2 * half)
        else:
            self.lane_points = lawnmower(p, at, o.waypoint[2])
        self.lane_index = 0
        o.waypoint = self.lane_points[0].copy()
        m.go(Phase.SURVEY, t)

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Fly the lanes at the survey altitude until the camera sees the target."""
        p, o = m.params, m.out
        if i.detected:
            m.target_world = beside(i.pose[:2], i.pose[3], i.target_offset[:2])
            o.waypoint = np.array([m.target_world[0], m.target_world[1], o.waypoint[2], i.pose[3]])
            m.go(Phase.CENTRE, i.t)
            return
        if m.seabed is not None:
            for wp in self.lane_points:
                wp[2] = m.depth_at(p.survey_altitude)
        wp = self.lane_points[self.lane_index]
        o.waypoint = carrot(p, i.pose, wp)
        # a lane point is passed when the vehicle is within the tolerance of it, or when it
        # has held still as near as it gets (the carrot on the point itself): against a
        # strong current the controller's proportional term alone holds it a little off (its
        # integrator works within 0.5 m only, for the carrot's sake), and the camera's
        # footprint (about 3 m at the survey altitude) covers the lane either way
        near = m.close(i.pose, o.waypoint, 2.0 * p.waypoint_tolerance) and bool(
            np.allclose(o.waypoint[:3], wp[:3])
        )
        if m.close(i.pose, wp, p.waypoint_tolerance) or m.settled(near, i.t):
            self.lane_index += 1
            if self.lane_index >= len(self.lane_points):
                m.fail(100, i.t)  # surveyed the whole area: no target


class Approach:
    """Down from the weight's release to the survey altitude, at a bounded rate."""

    def __init__(self, survey: Survey) -> None:
        self.survey = survey

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Lower the depth waypoint; once there, transit to the site or start the survey."""
        p, o = m.params, m.out
        if m.seabed is None:
            return
        # down to the survey altitude at a bounded rate: the vehicle arrives from the free fall
        # at up to ~1 m/s (heavier the deeper it is), and a waypoint stepped to the target
        # would let the depth loop overshoot into the seabed
        target = m.depth_at(p.survey_altitude)
        z = o.waypoint[2] + float(
            np.clip(target - o.waypoint[2], -p.approach_rate * 0.1, p.approach_rate * 0.1)
        )
        o.waypoint = np.array([o.waypoint[0], o.waypoint[1], z, o.waypoint[3]])
        if m.settled(m.close(i.pose, o.waypoint, p.waypoint_tolerance), i.t) or (
            m.settled_since is not None and i.t - m.settled_since > 5.0
        ):
            if p.site is not None:  # to the surveyed site, still on the ship's fixes
                m.go(Phase.TRANSIT, i.t)
            else:
                self.survey.start(m, np.array(i.pose[:2]), i.t)


class Transit:
    """To the site surveyed from the ship, at the survey altitude; then the lawnmower around it."""

    def __init__(self, survey: Survey) -> None:
        self.survey = survey

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Head for the site; a detection on the way goes straight to centring."""
        p, o = m.params, m.out
        assert p.site is not None
        if i.detected:  # seen on the way: no need to survey
            m.target_world = beside(i.pose[:2], i.pose[3], i.target_offset[:2])
            o.waypoint = np.array([m.target_world[0], m.target_world[1], o.waypoint[2], i.pose[3]])
            o.usbl = False
            m.go(Phase.CENTRE, i.t)
            return
        z = m.depth_at(p.survey_altitude) if m.seabed is not None else o.waypoint[2]
        heading = math.atan2(p.site[1] - i.pose[1], p.site[0] - i.pose[0])
        site = np.array([p.site[0], p.site[1], z, heading])
        o.waypoint = carrot(p, i.pose, site, p.transit_speed)
        if m.close(i.pose, site, 2.0 * p.waypoint_tolerance):
            self.survey.start(m, np.array(p.site), i.t, centred=True, sigma=i.position_sigma)


class Centre:
    """Over the target, in two stages: centred at the survey altitude, then down to the grasp's."""

    def __init__(self) -> None:
        #: 0: centring at the survey altitude; 1: going down over the target
        self.stage = 0

    def look_again(self, m: MissionState, t: float) -> None:
        """Climb back to the survey altitude over the target to find it again (a few times)."""
        m.retries += 1
        if m.retries > m.params.max_retries:
            m.fail(100, t)
            return
        self.stage = 0
        m.settled_since = None
        if m.out.phase != Phase.CENTRE:
            m.go(Phase.CENTRE, t)

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Refine the target's position with every detection and move over it."""
        # lost from view for long on the way down: back up to find it
        p, o = m.params, m.out
        if i.detected:
            est = beside(i.pose[:2], i.pose[3], i.target_offset[:2])
            m.target_world = 0.8 * m.target_world + 0.2 * est if m.target_world is not None else est
            m.last_seen = i.t
        assert m.target_world is not None
        x, y = beside(m.target_world, o.waypoint[3], -np.array(p.grasp_offset))
        if self.stage == 0:
            z = m.depth_at(p.survey_altitude) if m.seabed is not None else o.waypoint[2]
            o.waypoint = np.array([x, y, z, o.waypoint[3]])
            seen = m.last_seen is not None and i.t - m.last_seen < 1.0
            if m.settled(seen and m.close(i.pose, o.waypoint, p.hover_tolerance), i.t):
                self.stage = 1
                m.settled_since = None
            return
        # down at a bounded rate (the depth loop would overshoot a 2 m step, and below the
        # grasp altitude the starfish fills the frame and is not found)
        z = m.depth_at(p.grasp_altitude) if m.seabed is not None else o.waypoint[2]
        z = o.waypoint[2] + float(np.clip(z - o.waypoint[2], -p.descent_rate * 0.1, p.descent_rate * 0.1))
        o.waypoint = np.array([x, y, z, o.waypoint[3]])
        if m.last_seen is not None and i.t - m.last_seen > p.lost_time:
            self.look_again(m, i.t)  # lost on the way down: climb back and look again
        elif m.settled(m.close(i.pose, o.waypoint, p.hover_tolerance * 3), i.t):
            m.go(Phase.HOVER, i.t)


class Hover:
    """Hold the grasp altitude over the target until settled, the target in view."""

    def __init__(self, centre: Centre) -> None:
        self.centre = centre

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Hold on the DVL; deploy the arm once settled; look again if the target is lost."""
        p, o = m.params, m.out
        # hold the grasp altitude on the DVL (the seabed estimate follows the INS depth)
        if m.seabed is not None:
            o.waypoint[2] = m.depth_at(p.grasp_altitude)
        if i.detected:
            m.target_vehicle = np.array(i.target_offset, dtype=float)
            m.last_seen = i.t
        seen = m.last_seen is not None and i.t - m.last_seen < 1.0
        if m.settled(seen and m.close(i.pose, o.waypoint, p.hover_tolerance), i.t):
            m.go(Phase.DEPLOY, i.t)
        elif m.last_seen is None or i.t - m.last_seen > p.lost_time:
            self.centre.look_again(m, i.t)  # not in view: back up over it to look again


class Reach:
    """The cup down onto the starfish at ``reach_speed``: its target's depth, moved step by step."""

    def __init__(self) -> None:
        self.z = 0.0

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Lower the cup's target while the cup keeps up; the seal ends the reach."""
        p, o = m.params, m.out
        assert m.target_vehicle is not None
        # a fast cup would knock the starfish away (in the dense water of the trenches it weighs
        # almost nothing); the carrot waits for the cup, so that the arm never has to catch up
        goal = float(m.target_vehicle[2] + p.contact_overshoot)
        if abs(float(i.ee[2]) - self.z) < 0.02:
            self.z = min(goal, self.z + p.reach_speed * 0.1)
        o.arm_target = np.array([m.target_vehicle[0], m.target_vehicle[1], self.z])
        o.suction = True
        if i.grasped:
            o.arm_target = np.array(i.ee, dtype=float)  # hold the cup where it sealed: no pressing
            m.go(Phase.SUCTION, i.t)


class Deploy:
    """The arm out, to a point ``pre_grasp_clearance`` above the target."""

    def __init__(self, reach: Reach) -> None:
        self.reach = reach

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Aim the cup above the target; reach down from where it arrived."""
        p, o = m.params, m.out
        assert m.target_vehicle is not None
        o.arm_mode = 1
        o.arm_target = m.target_vehicle - np.array([0.0, 0.0, p.pre_grasp_clearance])
        if not i.arm_reachable:
            m.fail(101, i.t)
        elif m.arm_arrived(i, p.arm_tolerance):
            self.reach.z = float(o.arm_target[2])
            m.go(Phase.REACH, i.t)


class Suction:
    """The seal confirmed: held for 2 s."""

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Wait for the seal to hold; a lost one fails the mission."""
        if not i.grasped:
            m.fail(102, i.t)
        elif i.t - m.phase_start >= 2.0:
            m.go(Phase.LIFT, i.t)


class Lift:
    """The starfish lifted ``lift_height`` off the seabed."""

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Raise the cup; go on to the basket once it is there."""
        p, o = m.params, m.out
        assert m.target_vehicle is not None
        o.arm_target = m.target_vehicle - np.array([0.0, 0.0, p.lift_height])
        if not i.grasped:
            m.fail(102, i.t)
        elif m.arm_arrived(i, p.arm_tolerance * 2):
            m.go(Phase.TRANSPORT, i.t)


class Transport:
    """To the basket: straight there, or in three legs with ``basket_clearance`` (its leg)."""

    def __init__(self) -> None:
        self.leg = 0

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Carry the starfish to the drop point, keeping the load clear of the rim."""
        p, o = m.params, m.out
        # with basket_clearance > 0, in three legs that keep the load clear of the rim: swing
        # about the shoulder's vertical axis at the lift height, over the basket
        # (basket_clearance above the drop point), then down into it
        if p.basket_clearance > 0 and self.leg < 2:
            assert m.target_vehicle is not None
            base = np.array(p.arm_base)
            lifted = m.target_vehicle - np.array([0.0, 0.0, p.lift_height]) - base
            drop = np.array(p.basket) - base
            turn = math.atan2(drop[1], drop[0]) - math.atan2(lifted[1], lifted[0])
            swung = base + np.array([*beside(np.zeros(2), turn, lifted[:2]), lifted[2]])
            above = np.array(p.basket) - np.array([0.0, 0.0, p.basket_clearance])
            o.arm_target = swung if self.leg == 0 else above
            if not i.grasped:
                m.fail(102, i.t)
            elif m.arm_arrived(i, p.arm_tolerance * 2):
                self.leg += 1
                m.phase_start = i.t
            return
        o.arm_target = np.array(p.basket)
        if not i.grasped:
            m.fail(102, i.t)
        elif m.arm_arrived(i, p.arm_tolerance * 2):
            m.go(Phase.RELEASE, i.t)


class Release:
    """The pump off; once it has let go, the cup rises straight out of the basket."""

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Let go, check the starfish stayed in the basket, lift the cup out, then stow."""
        # the cup rises before the arm folds away: a stow sweeping sideways would drag the
        # starfish along
        p, o = m.params, m.out
        o.suction = False
        if i.in_basket is False and not i.grasped and i.t - m.phase_start >= p.basket_settle_time:
            m.fail(103, i.t)  # let go, but it is not in the basket (it fell out)
        elif not i.grasped and i.t - m.phase_start >= 1.0:
            o.arm_target = np.array(p.basket) - np.array([0.0, 0.0, max(p.basket_clearance, 0.1)])
            if m.arm_arrived(i, p.arm_tolerance * 2) and i.t - m.phase_start >= 2.0:
                o.arm_mode = 2
                m.go(Phase.STOW, i.t)


class Stow:
    """The arm folds away; the mission is done when it has, the starfish still in the basket."""

    def step(self, m: MissionState, i: MissionInputs) -> None:
        """Stow the arm; a starfish dragged out of the basket fails the mission."""
        o = m.out
        o.arm_mode = 2
        if i.in_basket is False:
            m.fail(103, i.t)  # the stowing arm dragged it out
        elif i.arm_done and i.t - m.phase_start > 0.5:
            o.done = True
            m.go(Phase.DONE, i.t)
