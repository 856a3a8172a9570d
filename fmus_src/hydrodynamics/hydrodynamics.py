"""Hydrodynamics FMU: Fossen 6-DOF with depth-dependent buoyancy and density, currents, arm wrench."""

import numpy as np

from components.hydrodynamics import Hydrodynamics, HydroParams
from components.thrusters import Thrusters
from fmus_src.common.geometry import N_THRUSTERS, geometry_arrays, geometry_vars
from fmus_src.common.runtime import ComponentFmu, Var

_P = HydroParams()
_ETA = (("x", "m"), ("y", "m"), ("z", "m"), ("phi", "rad"), ("theta", "rad"), ("psi", "rad"))
_NU = (("u", "m/s"), ("v", "m/s"), ("w", "m/s"), ("p", "rad/s"), ("q", "rad/s"), ("r", "rad/s"))
_ACC = {"m/s": "m/s2", "rad/s": "rad/s2"}
_TAU = (("X", "N"), ("Y", "N"), ("Z", "N"), ("K", "N.m"), ("M", "N.m"), ("N", "N.m"))
_DOF = ("surge", "sway", "heave", "roll", "pitch", "yaw")
_LIN = ("kg",) * 3 + ("kg.m2",) * 3  # added mass
_DL = ("kg/s",) * 3 + ("kg.m2/s",) * 3  # linear damping: N/(m/s), N.m/(rad/s)
_DQ = ("kg/m",) * 3 + ("kg.m2",) * 3  # quadratic damping: N/(m/s)^2, N.m/(rad/s)^2


class HydrodynamicsFmu(ComponentFmu):
    """Vehicle pose, velocity and acceleration from thrust, arm wrench, buoyancy and current."""

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"thrust[{i}]", "input", start=0.0, unit="N") for i in range(1, N_THRUSTERS + 1)),
        *(
            Var(
                f"tau_arm.{n}",
                "input",
                start=0.0,
                unit=u,
                description="arm reaction on the vehicle, body frame",
            )
            for n, u in _TAU
        ),
        Var("current.n", "input", start=0.0, unit="m/s"),
        Var("current.e", "input", start=0.0, unit="m/s"),
        Var("current.d", "input", start=0.0, unit="m/s"),
        Var("rho", "input", start=1025.0, unit="kg/m3"),
        Var("g", "input", start=9.81, unit="m/s2"),
        Var("m", "input", start=250.0, unit="kg", description="mass (from the compression model)"),
        Var("B", "input", start=2452.5, unit="N", description="buoyancy (from the compression model)"),
        *(Var(f"rB.{a}", "input", start=0.0, unit="m") for a in "xyz"),
        *(Var(f"rG.{a}", "input", start=0.05 if a == "z" else 0.0, unit="m") for a in "xyz"),
        Var(
            "seafloor_depth",
            "input",
            start=11000.0,
            unit="m",
            description="the seabed's depth (connect the ocean's): the hull cannot pass it",
        ),
        *(Var(f"eta.{n}", "output", unit=u, start=0.0) for n, u in _ETA),
        *(Var(f"nu.{n}", "output", unit=u, start=0.0) for n, u in _NU),
        *(
            Var(
                f"nudot.{n}",
                "output",
                unit=_ACC[u],
                start=0.0,
                depends_on=None,
                description="body-frame derivative of nu",
            )
            for n, u in _NU
        ),
        Var(
            "seabed_force",
            "output",
            unit="N",
            start=0.0,
            description="the sediment's normal force on the keel",
        ),
        Var(
            "seabed_penetration",
            "output",
            unit="m",
            start=0.0,
            description="the keel's depth into the sediment",
        ),
        Var(
            "seabed_contact", "output", type="Boolean", start=False, description="the keel touches the seabed"
        ),
        *(Var(f"eta0.{n}", "parameter", start=0.0, unit=u, description="initial pose") for n, u in _ETA),
        *(
            Var(f"inertia.{a}", "parameter", start=i, unit="kg.m2", min=1e-6, description="about the CG")
            for a, i in zip("xyz", _P.inertia_cg, strict=True)
        ),
        *(
            Var(f"added_mass.{d}", "parameter", start=x, min=0.0, unit=u)
            for d, x, u in zip(_DOF, _P.added_mass, _LIN, strict=True)
        ),
        *(
            Var(f"damping_linear.{d}", "parameter", start=x, min=0.0, unit=u)
            for d, x, u in zip(_DOF, _P.linear_damping, _DL, strict=True)
        ),
        *(
            Var(f"damping_quadratic.{d}", "parameter", start=x, min=0.0, unit=u)
            for d, x, u in zip(_DOF, _P.quadratic_damping, _DQ, strict=True)
        ),
        Var(
            "rho_ref",
            "parameter",
            start=_P.rho_ref,
            unit="kg/m3",
            min=1.0,
            description="density at which added mass and quadratic damping hold",
        ),
        Var("integration_step", "parameter", start=_P.integration_step, unit="s", min=1e-5, max=1.0),
        Var(
            "seabed_stiffness",
            "parameter",
            start=_P.seabed_stiffness,
            unit="N/m",
            min=0.0,
            description="soft sediment under the keel (Kelvin-Voigt, compression only)",
        ),
        Var("seabed_damping", "parameter", start=_P.seabed_damping, unit="N.s/m", min=0.0),
        Var("seabed_friction", "parameter", start=_P.seabed_friction, unit="1", min=0.0),
        Var(
            "seabed_slip",
            "parameter",
            start=_P.seabed_slip,
            unit="m/s",
            min=1e-6,
            description="friction regularization",
        ),
        Var(
            "keel",
            "parameter",
            start=_P.keel,
            unit="m",
            min=0.0,
            description="the hull's lowest point below the origin",
        ),
        *geometry_vars(),
    )

    def initialize(self):
        v = self.v
        params = HydroParams(
            tuple(v[f"inertia.{a}"] for a in "xyz"),
            tuple(v[f"added_mass.{d}"] for d in _DOF),
            tuple(v[f"damping_linear.{d}"] for d in _DOF),
            tuple(v[f"damping_quadratic.{d}"] for d in _DOF),
            v["rho_ref"],
            v["integration_step"],
            v["seabed_stiffness"],
            v["seabed_damping"],
            v["seabed_friction"],
            v["seabed_slip"],
            v["keel"],
        )
        if getattr(self, "_params", None) != params:
            self.model = Hydrodynamics(params)
            self._params = params
        pos, dirs = geometry_arrays(v)
        self.geometry = Thrusters(positions=np.array(pos), directions=np.array(dirs))
        self.model.reset(np.array([v[f"eta0.{n}"] for n, _ in _ETA]))
        self.model._u[19] = v["seafloor_depth"]  # for the initial seabed outputs
        self._publish()

    def _publish(self):
        v = self.v
        for (n, _), x in zip(_ETA, self.model.eta, strict=True):
            v[f"eta.{n}"] = float(x)
        for (n, _), x, a in zip(_NU, self.model.nu, self.model.nu_dot, strict=True):
            v[f"nu.{n}"] = float(x)
            v[f"nudot.{n}"] = float(a)
        force, depth = self.model.seabed()
        v["seabed_force"], v["seabed_penetration"] = force, depth
        v["seabed_contact"] = depth > 0.0

    def step(self, t, dt):
        v = self.v
        thrust = np.array([v[f"thrust[{i}]"] for i in range(1, N_THRUSTERS + 1)])
        tau = self.geometry.wrench(thrust) + np.array([v[f"tau_arm.{n}"] for n, _ in _TAU])
        cur = np.array([v["current.n"], v["current.e"], v["current.d"]])
        rg = np.array([v["rG.x"], v["rG.y"], v["rG.z"]])
        rb = np.array([v["rB.x"], v["rB.y"], v["rB.z"]])
        self.model.step(dt, tau, cur, v["m"], v["B"], rg, rb, v["rho"], v["g"], v["seafloor_depth"])
        x = self.model.x
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"the vehicle state became {x.tolist()} at t = {t + dt:g} s")
        self._publish()
