"""Thrusters FMU: eight rotors with lag, density-scaled asymmetric thrust, inflow, power."""

import numpy as np

from components.thrusters import ThrusterParams, Thrusters
from fmus_src.common.geometry import N_THRUSTERS, geometry_arrays, geometry_vars
from fmus_src.common.runtime import ComponentFmu, Var

_P = ThrusterParams()
_NU = ("nu.u", "nu.v", "nu.w", "nu.p", "nu.q", "nu.r")
_IDX = range(1, N_THRUSTERS + 1)


class ThrustersFmu(ComponentFmu):
    """Thrust setpoints in, thrust out."""

    STEP_SIZE = 0.1
    VARIABLES = (
        *(
            Var(f"thrust_sp[{i}]", "input", start=0.0, unit="N", description=f"thrust setpoint {i}")
            for i in _IDX
        ),
        Var("rho", "input", start=1025.0, unit="kg/m3", description="water density"),
        *(
            Var(n, "input", start=0.0, unit="m/s" if n in _NU[:3] else "rad/s", description="body velocity")
            for n in _NU
        ),
        *(
            Var(f"thrust[{i}]", "output", unit="N", depends_on=("rho", *_NU), description=f"thrust {i}")
            for i in _IDX
        ),
        *(Var(f"n[{i}]", "output", unit="Hz", description=f"rotor speed {i}, rev/s") for i in _IDX),
        Var("power", "output", unit="W", depends_on=("rho",), description="electrical power of all eight"),
        Var("diameter", "parameter", start=_P.diameter, unit="m", min=1e-3),
        Var("kt_forward", "parameter", start=_P.kt_forward, unit="1", min=1e-6),
        Var("kt_reverse", "parameter", start=_P.kt_reverse, unit="1", min=1e-6),
        Var("kq", "parameter", start=_P.kq, unit="1", min=0.0),
        Var("j0", "parameter", start=_P.j0, unit="1", min=1e-3, description="advance ratio of zero thrust"),
        Var(
            "n_max", "parameter", start=_P.n_max, unit="Hz", min=1e-3, description="rotor speed limit, rev/s"
        ),
        Var("deadband", "parameter", start=_P.deadband, unit="N", min=0.0),
        Var("tau", "parameter", start=_P.tau, unit="s", min=0.0, description="rotor time constant"),
        Var("efficiency", "parameter", start=_P.efficiency, unit="1", min=1e-3, max=1.0),
        *geometry_vars(),
    )

    def initialize(self):
        v = self.v
        pos, dirs = geometry_arrays(v)
        params = ThrusterParams(
            v["diameter"],
            v["kt_forward"],
            v["kt_reverse"],
            v["kq"],
            v["j0"],
            v["n_max"],
            v["deadband"],
            v["tau"],
            v["efficiency"],
        )
        self.model = Thrusters(params, np.array(pos), np.array(dirs))
        self._publish(self.model.thrust(self.model.n, v["rho"], self.model.inflow(self._nu())), self.model.n)

    def _nu(self):
        return np.array([self.v[n] for n in _NU])

    def _publish(self, thrust, n, power=None):
        v = self.v
        for i in _IDX:
            v[f"thrust[{i}]"] = float(thrust[i - 1])
            v[f"n[{i}]"] = float(n[i - 1])
        v["power"] = float((self.model.power(n, v["rho"]) if power is None else power).sum())

    def step(self, t, dt):
        sp = np.array([self.v[f"thrust_sp[{i}]"] for i in _IDX])
        out = self.model.step(sp, self.v["rho"], self._nu(), dt)
        self._publish(out["thrust"], out["n"], out["power"])
