"""y = rate * t, declared within [0, 1] m: it leaves its range after 1/rate seconds."""

from fmus_src.common.runtime import ComponentFmu, Var


class Ranged(ComponentFmu):
    VARIABLES = (
        Var("y", "output", unit="m", min=0.0, max=1.0, description="ramp", depends_on=()),
        Var("rate", "parameter", start=1.0, unit="m/s"),
    )

    def initialize(self):
        self.v["y"] = 0.0

    def step(self, t, dt):
        self.v["y"] = self.v["rate"] * (t + dt)
