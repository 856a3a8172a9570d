"""Vehicle controller FMU: the study's world-frame PID on x, y, z and yaw."""

import numpy as np

from components.control import DEFAULT_AXES, PidAxis, VehicleController
from fmus_src.common.runtime import ComponentFmu, Var

_AX = (("x", "m", "N"), ("y", "m", "N"), ("z", "m", "N"), ("psi", "rad", "N.m"))


def _gain_vars():
    out = []
    for ax, unit, force in _AX:
        a = DEFAULT_AXES[ax]
        per = "rad" if ax == "psi" else "m"
        u_p, u_i, u_d = (
            ("N.m/rad", "N.m/(rad.s)", "N.m.s/rad") if ax == "psi" else ("N/m", "N/(m.s)", "N.s/m")
        )
        out += [
            Var(
                f"kp.{ax}",
                "parameter",
                start=a.kp,
                unit=u_p,
                min=0.0,
                description=f"proportional, {force}/{per}",
            ),
            Var(f"ki.{ax}", "parameter", start=a.ki, unit=u_i, min=0.0, description="integral gain"),
            Var(f"kd.{ax}", "parameter", start=a.kd, unit=u_d, min=0.0, description="derivative gain"),
            Var(f"limit.{ax}", "parameter", start=a.limit, unit=force, min=0.0, description="output limit"),
            Var(f"deadband.{ax}", "parameter", start=a.deadband, unit=unit, min=0.0),
            Var(
                f"integral_band.{ax}",
                "parameter",
                start=min(a.integral_band, 1e6),
                unit=unit,
                min=0.0,
                description="the integrator runs only while |error| is within this",
            ),
        ]
    return tuple(out)


class VehicleControllerFmu(ComponentFmu):
    """Waypoint and navigation estimate in, body-frame wrench out."""

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"wp.{a}", "input", start=0.0, unit=u, description="waypoint, NED") for a, u, _ in _AX),
        *(
            Var(f"eta_hat.{a}", "input", start=0.0, unit=u, description="navigation estimate")
            for a, u, _ in _AX
        ),
        Var("ff.Z", "input", start=0.0, unit="N", description="feed-forward heave force (net buoyancy)"),
        Var("free_xy", "input", type="Boolean", start=False, description="no horizontal position control"),
        Var("free_z", "input", type="Boolean", start=False, description="no depth control (free fall)"),
        *(
            Var(f"tau.{n}", "output", unit=u, description="wrench, body frame")
            for n, u in (("X", "N"), ("Y", "N"), ("Z", "N"), ("K", "N.m"), ("M", "N.m"), ("N", "N.m"))
        ),
        Var("anti_windup", "parameter", type="Boolean", start=True),
        *_gain_vars(),
    )

    def initialize(self):
        v = self.v
        axes = {
            ax: PidAxis(
                v[f"kp.{ax}"],
                v[f"ki.{ax}"],
                v[f"kd.{ax}"],
                v[f"limit.{ax}"],
                v[f"deadband.{ax}"],
                integral_band=v[f"integral_band.{ax}"],
            )
            for ax, _, _ in _AX
        }
        self.model = VehicleController(axes, bool(v["anti_windup"]))
        for n in ("X", "Y", "Z", "K", "M", "N"):
            v[f"tau.{n}"] = 0.0

    def step(self, t, dt):
        v = self.v
        wp = np.array([v["wp.x"], v["wp.y"], v["wp.z"], v["wp.psi"]])
        pose = np.array([v["eta_hat.x"], v["eta_hat.y"], v["eta_hat.z"], v["eta_hat.psi"]])
        tau = self.model.step(wp, pose, dt, v["ff.Z"], bool(v["free_xy"]), bool(v["free_z"]))
        for n, x in zip(("X", "Y", "Z", "K", "M", "N"), tau, strict=True):
            v[f"tau.{n}"] = float(x)
