"""USBL FMU: the support ship's acoustic position fixes of the vehicle, with their delay."""

import numpy as np

from components.sensors import Usbl, UsblParams
from fmus_src.common.runtime import ComponentFmu, Var

_P = UsblParams()


class UsblFmu(ComponentFmu):
    """True position in, a horizontal fix out (``fix.valid`` for the one step it arrives in).

    ``enable`` is the mission's: the ship tracks the vehicle while it descends and
    approaches the seabed; the survey and the grasp run on the DVL-aided INS alone.
    """

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"eta.{a}", "input", start=0.0, unit="m", description="true position, NED") for a in "xyz"),
        Var("enable", "input", type="Boolean", start=True, description="the ship tracks the vehicle"),
        Var("fix.n", "output", start=0.0, unit="m", description="fix, north (position at the ping)"),
        Var("fix.e", "output", start=0.0, unit="m", description="fix, east"),
        Var("fix.sigma", "output", start=_P.floor, unit="m", description="fix standard deviation per axis"),
        Var("fix.valid", "output", type="Boolean", start=False, description="a fix arrived this step"),
        *(Var(f"ship.{a}", "parameter", start=s, unit="m") for a, s in zip("xyz", _P.ship, strict=True)),
        Var("accuracy", "parameter", start=_P.accuracy, unit="1", min=0.0, description="of slant range"),
        Var("floor", "parameter", start=_P.floor, unit="m", min=1e-3),
        Var("sound_speed", "parameter", start=_P.sound_speed, unit="m/s", min=100.0),
        Var("min_interval", "parameter", start=_P.min_interval, unit="s", min=1e-3),
        Var(
            "seed",
            "parameter",
            type="Integer",
            start=0,
            variability="tunable",
            description="seed of the noise (set while stepping: new noise from here on)",
        ),
        Var("max_range", "parameter", start=_P.max_range, unit="m", min=1.0, description="rated slant range"),
        Var("dropout", "parameter", start=_P.dropout, unit="1", min=0.0, max=1.0, description="lost pings"),
        Var(
            "in_range",
            "output",
            type="Boolean",
            start=True,
            description="the vehicle is within the rated range",
        ),
    )

    def initialize(self):
        v = self.v
        self.model = Usbl(
            UsblParams(
                tuple(v[f"ship.{a}"] for a in "xyz"),
                v["accuracy"],
                v["floor"],
                v["sound_speed"],
                v["min_interval"],
                int(v["seed"]),
                v["max_range"],
                v["dropout"],
            )
        )
        v["fix.valid"] = False
        v["in_range"] = True

    def generators(self):
        return [self.model.rng]

    def step(self, t, dt):
        v = self.v
        if not v["enable"]:
            v["fix.valid"] = False
            return
        fix = self.model.step(t + dt, np.array([v["eta.x"], v["eta.y"], v["eta.z"]]))
        v["fix.valid"] = fix is not None
        v["in_range"] = self.model.in_range
        if fix is not None:
            v["fix.n"], v["fix.e"], v["fix.sigma"] = fix
