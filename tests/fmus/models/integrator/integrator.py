"""x' = k*u, integrated exactly over each step with u held constant; y = x."""

from fmus_src.common.runtime import ComponentFmu, Var


class Integrator(ComponentFmu):
    VARIABLES = (
        Var("u", "input", start=0.0, unit="m/s", description="rate input"),
        Var("y", "output", unit="m", description="state", depends_on=()),
        Var("k", "parameter", start=1.0, description="gain"),
        Var("x0", "parameter", start=0.0, unit="m", description="initial state"),
        Var("x", "local", unit="m", start=0.0, description="state (local copy)"),
    )

    def initialize(self):
        self.v["x"] = self.v["x0"]
        self.v["y"] = self.v["x0"]

    def step(self, t, dt):
        self.v["x"] += self.v["k"] * self.v["u"] * dt
        self.v["y"] = self.v["x"]
