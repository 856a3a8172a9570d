"""Arm physics FMU: the pybullet arm on the moving vehicle, its suction cup, the starfish,
the seabed and the sample basket; the arm's reaction wrench on the vehicle."""

import operator

import numpy as np

from components.arm_control import STOW
from components.arm_physics import ArmPhysics, ArmPhysicsParams
from fmus_src.common.runtime import ComponentFmu, FmuInputError, Var

_P = ArmPhysicsParams()
_J = (1, 2, 3)
_ETA = (("x", "m"), ("y", "m"), ("z", "m"), ("phi", "rad"), ("theta", "rad"), ("psi", "rad"))
_TAU = (("X", "N"), ("Y", "N"), ("Z", "N"), ("K", "N.m"), ("M", "N.m"), ("N", "N.m"))
# what a quiescent step reads and writes, by name once
_Q_DES = operator.itemgetter(*(f"q_des[{j}]" for j in _J))
_QD_DES = operator.itemgetter(*(f"qd_des[{j}]" for j in _J))
_POSE = operator.itemgetter(*(f"eta.{n}" for n, _ in _ETA))
_QUIET_OUT = (*(f"{k}.{a}" for k in ("ee", "object", "object_body") for a in "xyz"),
              *(f"tau_arm.{n}" for n, _ in _TAU))  # fmt: skip


class ArmFmu(ComponentFmu):
    """Joint setpoints, suction and the vehicle pose in; joints, cup, starfish and wrench out.

    The physics runs at 240 Hz inside each communication step; while the arm is stowed,
    braked and empty it is not stepped (``quiescent``), and the static wrench is rotated
    with the vehicle.
    """

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"q_des[{j}]", "input", start=STOW[j - 1], unit="rad") for j in _J),
        *(Var(f"qd_des[{j}]", "input", start=0.0, unit="rad/s") for j in _J),
        Var(
            "t_des",
            "input",
            start=-1.0,
            unit="s",
            description="the time q_des and qd_des hold for (the controller's timestamp); negative: the "
            "start of this step",
        ),
        Var("suction", "input", type="Boolean", start=False, description="pump on"),
        *(Var(f"eta.{n}", "input", start=0.0, unit=u, description="vehicle pose, NED") for n, u in _ETA),
        Var("rho", "input", start=1025.0, unit="kg/m3"),
        Var("g", "input", start=9.81, unit="m/s2"),
        *(Var(f"q[{j}]", "output", start=STOW[j - 1], unit="rad") for j in _J),
        *(Var(f"qd[{j}]", "output", start=0.0, unit="rad/s") for j in _J),
        *(Var(f"torque[{j}]", "output", start=0.0, unit="N.m", description="joint motor torque") for j in _J),
        *(Var(f"ee.{a}", "output", start=0.0, unit="m", description="cup face, world NED") for a in "xyz"),
        *(
            Var(f"ee_body.{a}", "output", start=0.0, unit="m", description="cup face, vehicle frame")
            for a in "xyz"
        ),
        Var("grasped", "output", type="Boolean", start=False),
        *(
            Var(f"object.{a}", "output", start=0.0, unit="m", description="starfish, world NED")
            for a in "xyz"
        ),
        *(
            Var(f"object_body.{a}", "output", start=0.0, unit="m", description="starfish, vehicle frame")
            for a in "xyz"
        ),
        Var(
            "in_basket", "output", type="Boolean", start=False, description="the starfish lies in the basket"
        ),
        *(
            Var(
                f"tau_arm.{n}",
                "output",
                start=0.0,
                unit=u,
                description="arm reaction on the vehicle, body frame",
            )
            for n, u in _TAU
        ),
        Var("quiescent", "output", type="Boolean", start=True, description="physics not stepped"),
        *(
            Var(f"q0[{j}]", "parameter", start=STOW[j - 1], unit="rad", description="initial joint angle")
            for j in _J
        ),
        Var(
            "target.n",
            "parameter",
            start=_P.target[0],
            unit="m",
            variability="tunable",
            description="starfish on the seabed (world north; set while stepping: moved there, if not held)",
        ),
        Var("target.e", "parameter", start=_P.target[1], unit="m", variability="tunable"),
        Var(
            "site_error",
            "parameter",
            start=0.0,
            unit="m",
            min=0.0,
            variability="tunable",
            description="how far the starfish lies from target.n/e: standard deviation of each axis, "
            "drawn from the seed (a ship's survey of the seabed is off by metres)",
        ),
        Var(
            "seed",
            "parameter",
            type="Integer",
            start=0,
            variability="tunable",
            description="seed of the site error (set while stepping: drawn again, if not yet held)",
        ),
        Var(
            "target_from_landing",
            "parameter",
            type="Boolean",
            start=False,
            description="target.n/e count from where the vehicle first comes within landing_altitude",
        ),
        Var("landing_altitude", "parameter", start=50.0, unit="m", min=0.0),
        Var(
            "seafloor_depth",
            "input",
            start=_P.seafloor_depth,
            unit="m",
            min=0.0,
            description="the seabed's depth (the ocean's), read at initialization",
        ),
        Var("holding_pressure", "parameter", start=_P.holding_pressure, unit="Pa", min=0.0),
        Var("cup_radius", "parameter", start=_P.cup_radius, unit="m", min=1e-3),
        Var("max_approach_speed", "parameter", start=_P.max_approach_speed, unit="m/s", min=0.0),
        Var("align_tolerance", "parameter", start=_P.align_tolerance_deg, unit="deg", min=0.0, max=90.0),
        Var("target_mass", "parameter", start=_P.target_mass, unit="kg", min=1e-3),
        *(
            Var(f"base.{a}", "parameter", start=b, unit="m", description="arm base, vehicle frame")
            for a, b in zip("xyz", _P.base, strict=True)
        ),
        *(
            Var(
                f"basket.{a}",
                "parameter",
                start=b,
                unit="m",
                description="basket tray floor centre, vehicle frame",
            )
            for a, b in zip("xyz", _P.basket, strict=True)
        ),
    )

    def initialize(self):
        v = self.v
        params = ArmPhysicsParams(
            target=(v["target.n"], v["target.e"]),
            seafloor_depth=v["seafloor_depth"],
            holding_pressure=v["holding_pressure"],
            cup_radius=v["cup_radius"],
            max_approach_speed=v["max_approach_speed"],
            align_tolerance_deg=v["align_tolerance"],
            target_mass=v["target_mass"],
            base=tuple(v[f"base.{a}"] for a in "xyz"),
            basket=tuple(v[f"basket.{a}"] for a in "xyz"),
        )
        old = getattr(self, "arm", None)
        if old is not None:  # initialize is idempotent: a fresh scene from the latest parameters
            old.close()
        self.arm = ArmPhysics(params, q0=tuple(v[f"q0[{j}]"] for j in _J))
        self.arm.place(self._pose())
        self._target_placed = not v["target_from_landing"]
        if self._target_placed:  # a fixed site: the seabed's square goes under it now
            self.arm.place_target(*self._site())
        self._asleep = False
        self._publish()

    RESOURCES = ("arm",)

    def _site(self):
        """Where the starfish lies: target.n/e, off by the site error drawn from the seed."""
        v = self.v
        n, e = v["target.n"], v["target.e"]
        if v["site_error"] > 0.0:
            rng = np.random.default_rng(np.random.SeedSequence([int(v["seed"]), 2]))
            dn, de = rng.normal(0.0, v["site_error"], 2)
            n, e = n + float(dn), e + float(de)
        return n, e

    def retune(self, names):
        # the starfish's site may change while stepping (a branch of a study), until it is held
        if names & {"target.n", "target.e", "site_error", "seed"} and not self.v["target_from_landing"]:
            if self.arm.grasped:
                raise FmuInputError("the starfish is held by the cup: its site cannot change now")
            self.arm.place_target(*self._site())
            self._asleep = False

    def _pose(self):
        return np.array([self.v[f"eta.{n}"] for n, _ in _ETA])

    def _publish(self):
        v, a = self.v, self.arm
        if a.quiescent and self._asleep:  # joints and body-frame points are as cached
            face, obj = a.cup_pose()[0].tolist(), a.object_pose()
            ob = a.to_body(obj).tolist()
            for i, ax in enumerate("xyz"):
                v[f"ee.{ax}"] = face[i]
                v[f"object.{ax}"] = float(obj[i])
                v[f"object_body.{ax}"] = ob[i]
            for (n, _), x in zip(_TAU, a.wrench.tolist(), strict=True):
                v[f"tau_arm.{n}"] = x
            return
        self._asleep = a.quiescent
        q, qd, torque = a.joints()
        face, _ = a.cup_pose()
        obj = a.object_pose()
        for j in _J:
            v[f"q[{j}]"] = float(q[j - 1])
            v[f"qd[{j}]"] = float(qd[j - 1])
            v[f"torque[{j}]"] = float(torque[j - 1])
        for i, ax in enumerate("xyz"):
            v[f"ee.{ax}"] = float(face[i])
            v[f"object.{ax}"] = float(obj[i])
        fb, ob = a.to_body(face), a.to_body(obj)
        for i, ax in enumerate("xyz"):
            v[f"ee_body.{ax}"] = float(fb[i])
            v[f"object_body.{ax}"] = float(ob[i])
        for i, (n, _) in enumerate(_TAU):
            v[f"tau_arm.{n}"] = float(a.wrench[i])
        v["grasped"] = bool(a.grasped)
        v["in_basket"] = bool(a.in_basket())
        v["quiescent"] = bool(a.quiescent)

    def step(self, t, dt):
        v = self.v
        if not self._target_placed and v["eta.z"] >= v["seafloor_depth"] - v["landing_altitude"]:
            # the scenario's starfish lies at a given offset from the landing site (the
            # vehicle is not told where: it finds it with the camera)
            self.arm.place_target(v["eta.x"] + v["target.n"], v["eta.y"] + v["target.e"])
            self._target_placed = True
        a = self.arm
        if self._asleep and a.sleeping_through(_Q_DES(v), _QD_DES(v), bool(v["suction"])):
            # stowed and braked: the outputs follow the vehicle in plain floats (quiescent mode)
            ee, obj, ob, wrench = a.quiet_step(_POSE(v), v["rho"], v["g"])
            v.update(zip(_QUIET_OUT, (*ee, *obj, *ob, *wrench), strict=True))
            return
        # the setpoint's age at the start of this step: the servo tracks it at its own time,
        # q_des + qd_des (t - t_des): -dt when the controller has just stepped over the same
        # interval (Gauss-Seidel), 0 when it stepped the interval before (Jacobi)
        age = min(max(t - v["t_des"], -dt), 2 * dt) if v["t_des"] >= 0.0 else 0.0
        self.arm.step(
            dt,
            np.array([v[f"q_des[{j}]"] for j in _J]),
            np.array([v[f"qd_des[{j}]"] for j in _J]),
            bool(v["suction"]),
            self._pose(),
            v["rho"],
            v["g"],
            setpoint_age=age,
        )
        self._publish()

    def terminate(self):
        arm = getattr(self, "arm", None)
        if arm is not None:
            arm.close()
