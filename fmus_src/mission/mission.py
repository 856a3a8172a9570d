"""Mission FMU: the recovery's phase state machine and planner."""

import operator

import numpy as np

from components.mission import FAILURES, Mission, MissionInputs, MissionParams, Phase
from fmus_src.common.runtime import ComponentFmu, Var

_P = MissionParams()
# the names the adapter moves every step, resolved once
_WP = ("wp.x", "wp.y", "wp.z", "wp.psi")
_ARM_TARGET = ("arm_target.x", "arm_target.y", "arm_target.z")
_POSE = operator.itemgetter("eta_hat.x", "eta_hat.y", "eta_hat.z", "eta_hat.psi")
_TARGET = operator.itemgetter("target.x", "target.y", "target.z")
_EE = operator.itemgetter("ee.x", "ee.y", "ee.z")
_SCALARS = (
    ("release_altitude", "m"),
    ("survey_altitude", "m"),
    ("grasp_altitude", "m"),
    ("lane_length", "m"),
    ("lane_spacing", "m"),
    ("survey_speed", "m/s"),
    ("waypoint_tolerance", "m"),
    ("hover_tolerance", "m"),
    ("settle_time", "s"),
    ("pre_grasp_clearance", "m"),
    ("contact_overshoot", "m"),
    ("lift_height", "m"),
    ("arm_tolerance", "m"),
    ("init_time", "s"),
    ("basket_clearance", "m"),
    ("lost_time", "s"),
    ("basket_settle_time", "s"),
    ("descent_rate", "m/s"),
    ("approach_rate", "m/s"),
    ("reach_speed", "m/s"),
    ("site_sigma", "m"),
    ("coverage_sigmas", "1"),
    ("transit_speed", "m/s"),
)


class MissionFmu(ComponentFmu):
    """Navigation, detection and arm state in; waypoint, arm target, suction and phase out."""

    STEP_SIZE = 0.1
    VARIABLES = (
        *(
            Var(f"eta_hat.{a}", "input", start=0.0, unit=u)
            for a, u in (("x", "m"), ("y", "m"), ("z", "m"), ("psi", "rad"))
        ),
        Var("altitude", "input", start=0.0, unit="m", description="DVL altitude"),
        Var(
            "c",
            "input",
            start=1500.0,
            unit="m/s",
            description="sound speed (the sound-velocity sensor): corrects the DVL's altitude",
        ),
        Var(
            "dvl_sound_speed_assumed",
            "parameter",
            start=1500.0,
            unit="m/s",
            min=1000.0,
            description="the sound speed the DVL's altitude is computed with",
        ),
        Var("altitude_valid", "input", type="Boolean", start=False, description="DVL bottom lock"),
        Var("detected", "input", type="Boolean", start=False, description="camera detection"),
        *(
            Var(f"target.{a}", "input", start=0.0, unit="m", description="target, vehicle frame")
            for a in "xyz"
        ),
        Var("arm_done", "input", type="Boolean", start=True),
        Var("arm_reachable", "input", type="Boolean", start=True),
        *(
            Var(f"ee.{a}", "input", start=0.0, unit="m", description="end effector, vehicle frame")
            for a in "xyz"
        ),
        Var("grasped", "input", type="Boolean", start=False, description="the cup holds the starfish"),
        Var(
            "in_basket",
            "input",
            type="Boolean",
            start=True,
            description="the starfish lies in the basket (checked from the release on)",
        ),
        Var(
            "seabed_contact", "input", type="Boolean", start=False, description="the hull touches the seabed"
        ),
        Var(
            "depth_valid",
            "input",
            type="Boolean",
            start=True,
            description="the pressure sensor is within its rated range",
        ),
        *(
            Var(f"sigma.{a}", "input", start=0.0, unit="m", description="INS position standard deviation")
            for a in "ne"
        ),
        *(
            Var(f"wp.{a}", "output", unit=u, description="waypoint, NED")
            for a, u in (("x", "m"), ("y", "m"), ("z", "m"), ("psi", "rad"))
        ),
        Var("release_weight", "output", type="Boolean", start=False),
        Var("free_xy", "output", type="Boolean", start=False, description="no horizontal position control"),
        Var("free_z", "output", type="Boolean", start=False, description="no depth control (free fall)"),
        Var("usbl", "output", type="Boolean", start=True, description="use the ship's acoustic positioning"),
        Var("arm_mode", "output", type="Integer", start=2, description="0 hold, 1 target, 2 stow"),
        *(Var(f"arm_target.{a}", "output", unit="m", description="vehicle frame") for a in "xyz"),
        Var("suction", "output", type="Boolean", start=False),
        Var(
            "phase",
            "output",
            type="Integer",
            start=0,
            description=", ".join(f"{k} {v}" for k, v in Phase.NAMES.items()),
        ),
        Var("done", "output", type="Boolean", start=False),
        Var("failed", "output", type="Boolean", start=False),
        Var(
            "finished", "output", type="Boolean", start=False, description="done or failed: the run may stop"
        ),
        Var(
            "failure",
            "output",
            type="Integer",
            start=0,
            description="0 none; a phase code (timed out); "
            + ", ".join(f"{k} {v}" for k, v in FAILURES.items() if k >= 100),
        ),
        Var(
            "site_given",
            "parameter",
            type="Boolean",
            start=False,
            description="the target's site is known (site.n, site.e): transit there, survey around it",
        ),
        Var("site.n", "parameter", start=0.0, unit="m", description="the target's surveyed site, world NED"),
        Var("site.e", "parameter", start=0.0, unit="m"),
        *(Var(n, "parameter", start=getattr(_P, n), unit=u, min=0.0) for n, u in _SCALARS),
        Var("lanes", "parameter", type="Integer", start=_P.lanes, min=1),
        Var("max_retries", "parameter", type="Integer", start=_P.max_retries, min=0),
        *(
            Var(f"basket.{a}", "parameter", start=b, unit="m", description="basket, vehicle frame")
            for a, b in zip("xyz", _P.basket, strict=True)
        ),
        *(
            Var(
                f"grasp_offset.{a}",
                "parameter",
                start=b,
                unit="m",
                description="target, vehicle frame, at hover",
            )
            for a, b in zip("xy", _P.grasp_offset, strict=True)
        ),
    )

    def initialize(self):
        v = self.v
        kw = {n: v[n] for n, _ in _SCALARS}
        self.model = Mission(
            MissionParams(
                lanes=int(v["lanes"]),
                max_retries=int(v["max_retries"]),
                basket=tuple(v[f"basket.{a}"] for a in "xyz"),
                grasp_offset=tuple(v[f"grasp_offset.{a}"] for a in "xy"),
                site=(v["site.n"], v["site.e"]) if v["site_given"] else None,
                **kw,
            )
        )
        self._publish()

    def _publish(self):
        v, o = self.v, self.model.out
        v.update(zip(_WP, o.waypoint.tolist(), strict=True))
        v.update(zip(_ARM_TARGET, o.arm_target.tolist(), strict=True))
        v["release_weight"], v["arm_mode"], v["suction"] = o.release_weight, int(o.arm_mode), o.suction
        v["free_xy"], v["free_z"], v["usbl"] = o.free_xy, o.free_z, o.usbl
        v["phase"], v["done"], v["failed"], v["failure"] = int(o.phase), o.done, o.failed, int(o.failure)
        v["finished"] = bool(o.done or o.failed)

    def step(self, t, dt):
        v = self.v
        i = MissionInputs(
            t + dt,
            np.array(_POSE(v)),
            v["altitude"] * v["c"] / v["dvl_sound_speed_assumed"],  # ranged at the true sound speed
            bool(v["altitude_valid"]),
            bool(v["detected"]),
            np.array(_TARGET(v)),
            bool(v["arm_done"]),
            bool(v["arm_reachable"]),
            np.array(_EE(v)),
            bool(v["grasped"]),
            bool(v["in_basket"]),
            bool(v["seabed_contact"]),
            max(v["sigma.n"], v["sigma.e"]),
            bool(v["depth_valid"]),
        )
        self.model.step(i)
        self._publish()
