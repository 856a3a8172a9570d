"""Ocean FMU: seawater properties (TEOS-10 exact Gibbs function) and currents at the vehicle."""

import numpy as np

from components.ocean import Ocean, OceanParams
from fmus_src.common.runtime import ComponentFmu, Var

_P = OceanParams()
_Z = ("eta.z",)


class OceanFmu(ComponentFmu):
    """Sea pressure, density, temperature, salinity, sound speed, gravity and current."""

    STEP_SIZE = 1.0
    VARIABLES = (
        Var("eta.x", "input", start=0.0, unit="m", description="vehicle north"),
        Var("eta.y", "input", start=0.0, unit="m", description="vehicle east"),
        Var("eta.z", "input", start=0.0, unit="m", description="vehicle depth (NED down)"),
        Var("p", "output", unit="Pa", depends_on=_Z, description="sea pressure (absolute - 101325 Pa)"),
        Var("p_abs", "output", unit="Pa", depends_on=_Z, description="absolute pressure"),
        Var("rho", "output", unit="kg/m3", depends_on=_Z, description="in-situ density"),
        Var("T", "output", unit="degC", depends_on=_Z, description="in-situ temperature"),
        Var("S", "output", unit="1", depends_on=_Z, description="practical salinity"),
        Var("c", "output", unit="m/s", depends_on=_Z, description="sound speed"),
        Var("g", "output", unit="m/s2", depends_on=_Z, description="gravity"),
        Var("current.n", "output", unit="m/s", depends_on=_Z, description="current, north"),
        Var("current.e", "output", unit="m/s", depends_on=_Z, description="current, east"),
        Var("current.d", "output", unit="m/s", depends_on=_Z, description="current, down"),
        Var("altitude", "output", unit="m", depends_on=_Z, description="height above the seafloor"),
        Var(
            "seafloor",
            "output",
            unit="m",
            start=_P.seafloor_depth,
            variability="discrete",
            description="the seabed's depth (the seafloor_depth parameter), for the models that meet it",
        ),
        Var(
            "extrapolated",
            "output",
            type="Boolean",
            depends_on=_Z,
            description="deeper than the Gibbs function's fitted range (100 MPa)",
        ),
        Var("latitude", "parameter", start=_P.latitude_deg, unit="deg", min=-90.0, max=90.0),
        Var("longitude", "parameter", start=_P.longitude_deg, unit="deg", min=-180.0, max=360.0),
        Var("seafloor_depth", "parameter", start=_P.seafloor_depth, unit="m", min=1.0, max=11000.0),
        Var(
            "current_surface",
            "parameter",
            start=_P.current_surface,
            unit="m/s",
            min=0.0,
            variability="tunable",
        ),
        Var("current_deep", "parameter", start=_P.current_deep, unit="m/s", min=0.0, variability="tunable"),
        Var("current_decay_depth", "parameter", start=_P.current_decay_depth, unit="m", min=1.0),
        Var(
            "current_direction",
            "parameter",
            start=_P.current_direction_deg,
            unit="deg",
            variability="tunable",
        ),
        Var("tide_amplitude", "parameter", start=_P.tide_amplitude, unit="m/s", min=0.0),
        Var("tide_direction", "parameter", start=_P.tide_direction_deg, unit="deg"),
        Var("tide_phase", "parameter", start=_P.tide_phase_deg, unit="deg"),
        Var("turbulence_sigma", "parameter", start=_P.turbulence_sigma, unit="m/s", min=0.0),
        Var("turbulence_tau", "parameter", start=_P.turbulence_tau, unit="s", min=1e-3),
        Var(
            "seed",
            "parameter",
            type="Integer",
            start=0,
            variability="tunable",
            description="seed of the turbulence (set while stepping: new turbulence from here on)",
        ),
    )

    def initialize(self):
        v = self.v
        self.ocean = Ocean(
            OceanParams(
                latitude_deg=v["latitude"],
                longitude_deg=v["longitude"],
                seafloor_depth=v["seafloor_depth"],
                current_surface=v["current_surface"],
                current_deep=v["current_deep"],
                current_decay_depth=v["current_decay_depth"],
                current_direction_deg=v["current_direction"],
                tide_amplitude=v["tide_amplitude"],
                tide_direction_deg=v["tide_direction"],
                tide_phase_deg=v["tide_phase"],
                turbulence_sigma=v["turbulence_sigma"],
                turbulence_tau=v["turbulence_tau"],
                seed=int(v["seed"]),
            )
        )
        self.state = self.ocean.new_state()
        self._publish(0.0)

    def retune(self, names):
        # the current's profile may change while stepping (a branch of a study): the rest of
        # the ocean (its tables) is fixed at initialization
        v = self.v
        if names & {"current_surface", "current_deep", "current_direction"}:
            self.ocean.retune_current(v["current_surface"], v["current_deep"], v["current_direction"])
        if "seed" in names:
            self.state.reseed(int(v["seed"]))

    def _publish(self, t):
        v = self.v
        z = v["eta.z"]
        props = self.ocean.properties(z)
        for k in ("p", "rho", "T", "S", "c", "g"):
            v[k] = props[k]
        v["p_abs"] = props["p"] + 101325.0
        v["extrapolated"] = bool(props["extrapolated"])
        cur = self.ocean.current(z, t, self.state)
        v["current.n"], v["current.e"], v["current.d"] = (float(c) for c in cur)
        v["altitude"] = self.ocean.params.seafloor_depth - z
        v["seafloor"] = self.ocean.params.seafloor_depth

    def step(self, t, dt):
        self.ocean.step_turbulence(self.state, dt)
        self._publish(t + dt)


_ = np
