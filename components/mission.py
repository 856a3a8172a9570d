"""The mission manager: the phase state machine and planner of the recovery.

Phases, in order (code: name): 0 init, 1 descent, 2 approach, 3 survey, 4 centre,
5 hover, 6 deploy, 7 reach, 8 suction, 9 lift, 10 transport, 11 release, 12 stow,
13 done; 99 failed. Every phase has a timeout that ends the mission as failed, with
the phase and the reason on the outputs.

- descent: sink (the descent weight) until the DVL reports the seabed within
  ``release_altitude``; then drop the weight.
- approach: go to ``survey_altitude`` above the seabed (DVL altitude, not pressure).
- survey: a lawnmower of ``lanes`` lanes of ``lane_length`` m, ``lane_spacing`` apart,
  at constant altitude, heading along each lane, at ``survey_speed``.
- centre: on a detection, fix the target's position (estimate + camera offset) and
  move above it; hover: settle within ``hover_tolerance`` for ``settle_time`` s at
  ``grasp_altitude``.
- deploy / reach / suction / lift / transport / release / stow: the arm goes to a
  pre-grasp point above the target, down to it, the pump starts, the attachment is
  confirmed, the cup lifts, carries the target to the basket, lets go, stows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["Phase", "MissionParams", "Mission", "MissionInputs", "MissionOutputs", "FAILURES"]


class Phase:
    """Phase codes."""

    INIT, DESCENT, APPROACH, SURVEY, CENTRE, HOVER, DEPLOY, REACH = 0, 1, 2, 3, 4, 5, 6, 7
    SUCTION, LIFT, TRANSPORT, RELEASE, STOW, DONE, FAILED = 8, 9, 10, 11, 12, 13, 99
    #: from the landing to the surveyed site (between approach and survey; after the others
    #: so that their codes stay)
    TRANSIT = 14
    NAMES = {
        0: "init",
        1: "descent",
        2: "approach",
        3: "survey",
        4: "centre",
        5: "hover",
        6: "deploy",
        7: "reach",
        8: "suction",
        9: "lift",
        10: "transport",
        11: "release",
        12: "stow",
        13: "done",
        14: "transit",
        99: "failed",
    }


#: failure codes: 0 none, otherwise the phase code that timed out, plus these
FAILURES = {
    0: "none",
    100: "target lost",
    101: "target unreachable",
    102: "attachment lost",
    103: "the sample is not in the basket",
    104: "the hull hit the seabed",
    105: "no depth reference: the pressure sensor is beyond its rated range",
}


@dataclass(frozen=True)
class MissionParams:
    """Mission plan and tolerances (SI; angles in rad)."""

    release_altitude: float = 60.0
    survey_altitude: float = 3.0
    grasp_altitude: float = 1.4
    lane_length: float = 40.0
    lane_spacing: float = 4.0
    lanes: int = 6
    survey_speed: float = 0.4
    waypoint_tolerance: float = 0.5
    hover_tolerance: float = 0.10
    settle_time: float = 20.0
    pre_grasp_clearance: float = 0.15
    contact_overshoot: float = 0.02
    lift_height: float = 0.30
    basket: tuple[float, float, float] = (1.25, 0.30, 0.52)
    #: height above the drop point from which the cup goes down into the basket (0: straight in)
    basket_clearance: float = 0.0
    #: the arm's shoulder in the vehicle frame (for the transport's swing)
    arm_base: tuple[float, float, float] = (0.45, 0.0, 0.30)
    #: where the target should sit in the vehicle frame (x forward, y starboard) when
    #: hovering: under the camera and inside the arm's workspace
    grasp_offset: tuple[float, float] = (0.0, 0.0)
    arm_tolerance: float = 0.02
    #: the target unseen this long while going down over it: climb back to look again (s)
    lost_time: float = 15.0
    #: after letting go, how long the starfish may take to settle in the basket (s)
    basket_settle_time: float = 1.5
    #: vertical speed of the waypoint when going down to the grasp altitude (m/s)
    descent_rate: float = 0.15
    #: how fast the cup's target goes down from the pre-grasp point onto the starfish (m/s)
    reach_speed: float = 0.05
    #: m/s: how fast the depth waypoint goes down from the weight's release to the survey altitude
    approach_rate: float = 0.5
    #: how often the target may be lost over it (and looked for again) before the mission fails
    max_retries: int = 3
    #: the target's site, surveyed from the ship (world NED north, east, m); None: survey from
    #: where the vehicle lands. With a site the vehicle transits there on its USBL-aided INS
    #: and flies a lawnmower centred on it, sized to cover the INS's horizontal uncertainty
    #: and the site's (``coverage_sigmas`` of both combined) instead of lanes x lane_length
    site: tuple[float, float] | None = None
    site_sigma: float = 2.0
    coverage_sigmas: float = 3.0
    transit_speed: float = 0.5
    init_time: float = 5.0
    timeouts: dict[int, float] = field(
        default_factory=lambda: {
            Phase.INIT: 60.0,
            Phase.DESCENT: 14400.0,
            Phase.APPROACH: 1200.0,
            Phase.SURVEY: 3600.0,
            Phase.CENTRE: 300.0,
            Phase.HOVER: 300.0,
            Phase.DEPLOY: 120.0,
            Phase.REACH: 120.0,
            Phase.SUCTION: 60.0,
            Phase.LIFT: 60.0,
            Phase.TRANSPORT: 120.0,
            Phase.RELEASE: 60.0,
            Phase.STOW: 120.0,
            Phase.TRANSIT: 7200.0,
        }
    )


@dataclass
class MissionInputs:
    """What the mission sees each step."""

    t: float
    pose: NDArray[np.float64]  # x, y, z, psi (INS estimate)
    altitude: float = 0.0
    altitude_valid: bool = False
    detected: bool = False
    target_offset: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # vehicle frame
    arm_done: bool = True
    arm_reachable: bool = True
    ee: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # end effector, vehicle frame
    grasped: bool = False
    #: the starfish lies in the basket (the arm's report); None: not connected (not checked)
    in_basket: bool | None = None
    #: the hull touches the seabed (the mission never means it to)
    seabed_contact: bool = False
    #: the INS's horizontal position standard deviation (m)
    position_sigma: float = 0.0
    #: the pressure sensor reads within its rated range (the INS's depth is aided)
    depth_valid: bool = True


@dataclass
class MissionOutputs:
    """What the mission commands."""

    waypoint: NDArray[np.float64] = field(default_factory=lambda: np.zeros(4))
    release_weight: bool = False
    #: free fall on the descent weight: no horizontal or depth control, heading held
    free_xy: bool = False
    free_z: bool = False
    #: the ship's acoustic positioning is used (descent and approach; the survey and the
    #: grasp navigate on the DVL-aided INS alone)
    usbl: bool = True
    arm_mode: int = 2
    arm_target: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    suction: bool = False
    phase: int = Phase.INIT
    done: bool = False
    failed: bool = False
    failure: int = 0


def _beside(origin: NDArray[np.float64], heading: float, offset: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the point ``offset`` (forward, starboard) from ``origin`` (north, east) at ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    return np.array([origin[0] + c * offset[0] - s * offset[1], origin[1] + s * offset[0] + c * offset[1]])


@dataclass
class Mission:
    """The state machine; call :meth:`step` every control period."""

    params: MissionParams = field(default_factory=MissionParams)

    def __post_init__(self) -> None:
        self.out = MissionOutputs()
        self.phase_start = 0.0
        self.settled_since: float | None = None
        self.lane_points: list[NDArray[np.float64]] = []
        self.lane_index = 0
        self.target_world: NDArray[np.float64] | None = None
        self.target_vehicle: NDArray[np.float64] | None = None
        self.seabed: float | None = None
        self.transport_leg = 0
        self.reach_z = 0.0
        self.centre_stage = 0
        self.retries = 0
        self.last_seen: float | None = None
        self.history: list[tuple[int, float]] = [(Phase.INIT, 0.0)]

    # -- helpers --------------------------------------------------------------------------
    def _go(self, phase: int, t: float) -> None:
        self.out.phase = phase
        self.phase_start = t
        self.settled_since = None
        self.history.append((phase, t))

    def _fail(self, code: int, t: float) -> None:
        self.out.failure = code
        self.out.failed = True
        self.out.suction = False
        self._go(Phase.FAILED, t)

    def _depth_at(self, altitude: float) -> float:
        assert self.seabed is not None
        return self.seabed - altitude

    def _lawnmower(
        self, start: NDArray[np.float64], z: float, lanes: int | None = None, length: float | None = None
    ) -> list[NDArray[np.float64]]:
        p = self.params
        lanes = p.lanes if lanes is None else lanes
        length = p.lane_length if length is None else length
        pts = []
        for k in range(lanes):
            east = start[1] + k * p.lane_spacing
            north0, north1 = (start[0], start[0] + length) if k % 2 == 0 else (start[0] + length, start[0])
            psi = 0.0 if k % 2 == 0 else math.pi
            pts.append(np.array([north0, east, z, psi]))
            pts.append(np.array([north1, east, z, psi]))
        return pts

    def _close(self, pose: NDArray[np.float64], wp: NDArray[np.float64], tol: float) -> bool:
        return float(np.hypot(pose[0] - wp[0], pose[1] - wp[1])) < tol and abs(pose[2] - wp[2]) < tol

    def _arm_arrived(self, i: MissionInputs, tolerance: float) -> bool:
        """Tell whether the arm trajectory has ended (after 0.5 s at least) with the cup at the target."""
        return (
            i.arm_done
            and i.t - self.phase_start > 0.5
            and float(np.linalg.norm(i.ee - self.out.arm_target)) < tolerance
        )

    def _look_again(self, t: float) -> None:
        """Climb back to the survey altitude over the target to find it again (a few times)."""
        self.retries += 1
        if self.retries > self.params.max_retries:
            self._fail(100, t)
            return
        self.centre_stage = 0
        self.settled_since = None
        if self.out.phase != Phase.CENTRE:
            self._go(Phase.CENTRE, t)

    def _settled(self, ok: bool, t: float) -> bool:
        if not ok:
            self.settled_since = None
            return False
        if self.settled_since is None:
            self.settled_since = t
        return t - self.settled_since >= self.params.settle_time

    # -- the machine ----------------------------------------------------------------------
    def step(self, i: MissionInputs) -> MissionOutputs:
        """Advance the state machine with this step's inputs."""
        p, o = self.params, self.out
        ph = o.phase
        if ph in (Phase.DONE, Phase.FAILED):
            return o
        if i.altitude_valid:  # the seabed's depth in the INS frame, smoothed over ~1 s
            raw = float(i.pose[2] + i.altitude)
            self.seabed = raw if self.seabed is None else self.seabed + 0.1 * (raw - self.seabed)
        if i.seabed_contact:  # the plan never lands the hull: a touchdown is a failure, said so
            self._fail(104, i.t)
            return o
        if not i.depth_valid and ph not in (Phase.INIT, Phase.DESCENT):
            # past the free fall the depth loop flies on the INS's depth; unaided it is not
            # to be trusted near the seabed: stop, and say why
            self._fail(105, i.t)
            return o
        timeout = p.timeouts.get(ph)
        if timeout is not None and i.t - self.phase_start > timeout:
            self._fail(ph, i.t)
            return o
        if ph == Phase.INIT:
            o.waypoint = np.array([i.pose[0], i.pose[1], i.pose[2], i.pose[3]])
            if i.t >= p.init_time:
                self._go(Phase.DESCENT, i.t)
        elif ph == Phase.DESCENT:
            # sink on the weight, heading held; the waypoint follows, so that the approach
            # starts from where the vehicle is
            o.free_xy = o.free_z = True
            o.waypoint = np.array([i.pose[0], i.pose[1], i.pose[2], o.waypoint[3]])
            if i.altitude_valid and i.altitude < p.release_altitude:
                o.release_weight = True
                o.free_xy = o.free_z = False
                self._go(Phase.APPROACH, i.t)
        elif ph == Phase.APPROACH:
            if self.seabed is not None:
                # down to the survey altitude at a bounded rate: the vehicle arrives from the
                # free fall at up to ~1 m/s (heavier the deeper it is), and a waypoint stepped
                # to the target would let the depth loop overshoot into the seabed
                target = self._depth_at(p.survey_altitude)
                z = o.waypoint[2] + float(
                    np.clip(target - o.waypoint[2], -p.approach_rate * 0.1, p.approach_rate * 0.1)
                )
                o.waypoint = np.array([o.waypoint[0], o.waypoint[1], z, o.waypoint[3]])
                if self._settled(self._close(i.pose, o.waypoint, p.waypoint_tolerance), i.t) or (
                    self.settled_since is not None and i.t - self.settled_since > 5.0
                ):
                    if p.site is not None:  # to the surveyed site, still on the ship's fixes
                        self._go(Phase.TRANSIT, i.t)
                    else:
                        self._start_survey(np.array(i.pose[:2]), o, i.t)
        elif ph == Phase.TRANSIT:
            assert p.site is not None
            if i.detected:  # seen on the way: no need to survey
                self.target_world = _beside(i.pose[:2], i.pose[3], i.target_offset[:2])
                o.waypoint = np.array([self.target_world[0], self.target_world[1], o.waypoint[2], i.pose[3]])
                o.usbl = False
                self._go(Phase.CENTRE, i.t)
            else:
                z = self._depth_at(p.survey_altitude) if self.seabed is not None else o.waypoint[2]
                heading = math.atan2(p.site[1] - i.pose[1], p.site[0] - i.pose[0])
                site = np.array([p.site[0], p.site[1], z, heading])
                o.waypoint = self._carrot(i.pose, site, p.transit_speed)
                if self._close(i.pose, site, 2.0 * p.waypoint_tolerance):
                    self._start_survey(np.array(p.site), o, i.t, centred=True, sigma=i.position_sigma)
        elif ph == Phase.SURVEY:
            if i.detected:
                self.target_world = _beside(i.pose[:2], i.pose[3], i.target_offset[:2])
                o.waypoint = np.array([self.target_world[0], self.target_world[1], o.waypoint[2], i.pose[3]])
                self._go(Phase.CENTRE, i.t)
            else:
                if self.seabed is not None:
                    for wp in self.lane_points:
                        wp[2] = self._depth_at(p.survey_altitude)
                wp = self.lane_points[self.lane_index]
                o.waypoint = self._carrot(i.pose, wp)
                # a lane point is passed when the vehicle is within the tolerance of it, or
                # when it has held still as near as it gets (the carrot on the point itself):
                # against a strong current the controller's proportional term alone holds it
                # a little off (its integrator works within 0.5 m only, for the carrot's
                # sake), and the camera's footprint (about 3 m at the survey altitude) covers
                # the lane either way
                near = self._close(i.pose, o.waypoint, 2.0 * p.waypoint_tolerance) and bool(
                    np.allclose(o.waypoint[:3], wp[:3])
                )
                if self._close(i.pose, wp, p.waypoint_tolerance) or self._settled(near, i.t):
                    self.lane_index += 1
                    if self.lane_index >= len(self.lane_points):
                        self._fail(100, i.t)  # surveyed the whole area: no target
        elif ph == Phase.CENTRE:
            # two stages: over the target at the survey altitude, refining its position
            # with every detection, until it is centred; then down to the grasp altitude,
            # still refining. Lost from view for long on the way down: back up to find it
            if i.detected:
                est = _beside(i.pose[:2], i.pose[3], i.target_offset[:2])
                self.target_world = (
                    0.8 * self.target_world + 0.2 * est if self.target_world is not None else est
                )
                self.last_seen = i.t
            assert self.target_world is not None
            x, y = _beside(self.target_world, o.waypoint[3], -np.array(p.grasp_offset))
            if self.centre_stage == 0:
                z = self._depth_at(p.survey_altitude) if self.seabed is not None else o.waypoint[2]
                o.waypoint = np.array([x, y, z, o.waypoint[3]])
                seen = self.last_seen is not None and i.t - self.last_seen < 1.0
                if self._settled(seen and self._close(i.pose, o.waypoint, p.hover_tolerance), i.t):
                    self.centre_stage = 1
                    self.settled_since = None
            else:
                # down at a bounded rate (the depth loop would overshoot a 2 m step, and
                # below the grasp altitude the starfish fills the frame and is not found)
                z = self._depth_at(p.grasp_altitude) if self.seabed is not None else o.waypoint[2]
                z = o.waypoint[2] + float(
                    np.clip(z - o.waypoint[2], -p.descent_rate * 0.1, p.descent_rate * 0.1)
                )
                o.waypoint = np.array([x, y, z, o.waypoint[3]])
                if self.last_seen is not None and i.t - self.last_seen > p.lost_time:
                    self._look_again(i.t)  # lost on the way down: climb back and look again
                elif self._settled(self._close(i.pose, o.waypoint, p.hover_tolerance * 3), i.t):
                    self._go(Phase.HOVER, i.t)
        elif ph == Phase.HOVER:
            # hold the grasp altitude on the DVL (the seabed estimate follows the INS depth)
            if self.seabed is not None:
                o.waypoint[2] = self._depth_at(p.grasp_altitude)
            if i.detected:
                self.target_vehicle = np.array(i.target_offset, dtype=float)
                self.last_seen = i.t
            seen = self.last_seen is not None and i.t - self.last_seen < 1.0
            if self._settled(seen and self._close(i.pose, o.waypoint, p.hover_tolerance), i.t):
                self._go(Phase.DEPLOY, i.t)
            elif self.last_seen is None or i.t - self.last_seen > p.lost_time:
                self._look_again(i.t)  # not in view: back up over it to look again
        elif ph == Phase.DEPLOY:
            assert self.target_vehicle is not None
            o.arm_mode = 1
            o.arm_target = self.target_vehicle - np.array([0.0, 0.0, p.pre_grasp_clearance])
            if not i.arm_reachable:
                self._fail(101, i.t)
            elif self._arm_arrived(i, p.arm_tolerance):
                self.reach_z = float(o.arm_target[2])
                self._go(Phase.REACH, i.t)
        elif ph == Phase.REACH:
            assert self.target_vehicle is not None
            # the cup goes down onto the starfish at reach_speed: a fast cup would knock it
            # away (in the dense water of the trenches it weighs almost nothing)
            # (the carrot waits for the cup, so that the arm never has to catch up with it)
            goal = float(self.target_vehicle[2] + p.contact_overshoot)
            if abs(float(i.ee[2]) - self.reach_z) < 0.02:
                self.reach_z = min(goal, self.reach_z + p.reach_speed * 0.1)
            o.arm_target = np.array([self.target_vehicle[0], self.target_vehicle[1], self.reach_z])
            o.suction = True
            if i.grasped:
                o.arm_target = np.array(i.ee, dtype=float)  # hold the cup where it sealed: no pressing
                self._go(Phase.SUCTION, i.t)
        elif ph == Phase.SUCTION:
            if not i.grasped:
                self._fail(102, i.t)
            elif i.t - self.phase_start >= 2.0:  # confirmed: held for 2 s
                self._go(Phase.LIFT, i.t)
        elif ph == Phase.LIFT:
            assert self.target_vehicle is not None
            o.arm_target = self.target_vehicle - np.array([0.0, 0.0, p.lift_height])
            if not i.grasped:
                self._fail(102, i.t)
            elif self._arm_arrived(i, p.arm_tolerance * 2):
                self._go(Phase.TRANSPORT, i.t)
        elif ph == Phase.TRANSPORT:
            # with basket_clearance > 0, in three legs that keep the load clear of the rim:
            # swing about the shoulder's vertical axis at the lift height, over the basket
            # (basket_clearance above the drop point), then down into it
            if p.basket_clearance > 0 and self.transport_leg < 2:
                assert self.target_vehicle is not None
                base = np.array(p.arm_base)
                lifted = self.target_vehicle - np.array([0.0, 0.0, p.lift_height]) - base
                drop = np.array(p.basket) - base
                turn = math.atan2(drop[1], drop[0]) - math.atan2(lifted[1], lifted[0])
                swung = base + np.array([*_beside(np.zeros(2), turn, lifted[:2]), lifted[2]])
                above = np.array(p.basket) - np.array([0.0, 0.0, p.basket_clearance])
                o.arm_target = swung if self.transport_leg == 0 else above
                if not i.grasped:
                    self._fail(102, i.t)
                elif self._arm_arrived(i, p.arm_tolerance * 2):
                    self.transport_leg += 1
                    self.phase_start = i.t
                return o
            o.arm_target = np.array(p.basket)
            if not i.grasped:
                self._fail(102, i.t)
            elif self._arm_arrived(i, p.arm_tolerance * 2):
                self._go(Phase.RELEASE, i.t)
        elif ph == Phase.RELEASE:
            # pump off; once it has let go, the cup rises straight out of the basket before
            # the arm folds away (a stow sweeping sideways would drag the starfish along)
            o.suction = False
            if i.in_basket is False and not i.grasped and i.t - self.phase_start >= p.basket_settle_time:
                self._fail(103, i.t)  # let go, but it is not in the basket (it fell out)
            elif not i.grasped and i.t - self.phase_start >= 1.0:
                o.arm_target = np.array(p.basket) - np.array([0.0, 0.0, max(p.basket_clearance, 0.1)])
                if self._arm_arrived(i, p.arm_tolerance * 2) and i.t - self.phase_start >= 2.0:
                    o.arm_mode = 2
                    self._go(Phase.STOW, i.t)
        elif ph == Phase.STOW:
            o.arm_mode = 2
            if i.in_basket is False:
                self._fail(103, i.t)  # the stowing arm dragged it out
            elif i.arm_done and i.t - self.phase_start > 0.5:
                o.done = True
                self._go(Phase.DONE, i.t)
        return o

    def _start_survey(
        self, at: NDArray[np.float64], o: MissionOutputs, t: float, centred: bool = False, sigma: float = 0.0
    ) -> None:
        """Start the lawnmower: from ``at``, or (``centred``) around it, sized to the uncertainty."""
        p = self.params
        o.usbl = False  # from here on, dead reckoning on the DVL
        if centred:
            half = p.coverage_sigmas * math.hypot(sigma, p.site_sigma)
            lanes = max(2, math.ceil(2 * half / p.lane_spacing) + 1)
            width = (lanes - 1) * p.lane_spacing
            start = np.array([at[0] - half, at[1] - width / 2])
            self.lane_points = self._lawnmower(start, o.waypoint[2], lanes, 2 * half)
        else:
            self.lane_points = self._lawnmower(at, o.waypoint[2])
        self.lane_index = 0
        o.waypoint = self.lane_points[0].copy()
        self._go(Phase.SURVEY, t)

    def _carrot(
        self, pose: NDArray[np.float64], wp: NDArray[np.float64], speed: float | None = None
    ) -> NDArray[np.float64]:
        """Return a waypoint at most speed (default survey_speed) x 4 s ahead on the way to ``wp``."""
        d = np.array([wp[0] - pose[0], wp[1] - pose[1]])
        dist = float(np.hypot(*d))
        reach = (self.params.survey_speed if speed is None else speed) * 4.0
        if dist <= reach:
            return wp.copy()
        k = reach / dist
        return np.array([pose[0] + k * d[0], pose[1] + k * d[1], wp[2], wp[3]])
