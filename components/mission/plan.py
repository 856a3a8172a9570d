"""The mission's vocabulary: codes, parameters, inputs, outputs, and the geometry of its plans.

Phase and failure codes, the plan's parameters, what the mission sees and commands each
step, and the shapes its plans are made of (points beside the vehicle, lawnmowers, carrots).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Phase",
    "FAILURES",
    "MissionParams",
    "MissionInputs",
    "MissionOutputs",
    "beside",
    "lawnmower",
    "carrot",
]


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


def beside(origin: NDArray[np.float64], heading: float, offset: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the point ``offset`` (forward, starboard) from ``origin`` (north, east) at ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    return np.array([origin[0] + c * offset[0] - s * offset[1], origin[1] + s * offset[0] + c * offset[1]])


def lawnmower(
    p: MissionParams,
    start: NDArray[np.float64],
    z: float,
    lanes: int | None = None,
    length: float | None = None,
) -> list[NDArray[np.float64]]:
    """Return the lane points of a lawnmower from ``start`` (north, east) at depth ``z``.

    ``lanes`` lanes of ``length`` m northwards and back, ``lane_spacing`` apart eastwards,
    the heading along each lane (defaults: the plan's ``lanes`` and ``lane_length``).
    """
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


def carrot(
    p: MissionParams, pose: NDArray[np.float64], wp: NDArray[np.float64], speed: float | None = None
) -> NDArray[np.float64]:
    """Return a waypoint at most speed (default survey_speed) x 4 s ahead on the way to ``wp``."""
    d = np.array([wp[0] - pose[0], wp[1] - pose[1]])
    dist = float(np.hypot(*d))
    reach = (p.survey_speed if speed is None else speed) * 4.0
    if dist <= reach:
        return wp.copy()
    k = reach / dist
    return np.array([pose[0] + k * d[0], pose[1] + k * d[1], wp[2], wp[3]])
