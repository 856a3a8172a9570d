"""Emits a temperature in degC: T = T0 + rate*t."""

from fmus_src.common.runtime import ComponentFmu, Var


class ThermalSource(ComponentFmu):
    VARIABLES = (
        Var("T", "output", unit="degC", description="temperature", depends_on=()),
        Var("p", "output", unit="bar", description="pressure", depends_on=()),
        Var("T0", "parameter", start=20.0, unit="degC"),
        Var("rate", "parameter", start=1.0, description="K/s"),
        Var("p0", "parameter", start=1.0, unit="bar"),
    )

    def initialize(self):
        self.v["T"] = self.v["T0"]
        self.v["p"] = self.v["p0"]

    def step(self, t, dt):
        self.v["T"] = self.v["T0"] + self.v["rate"] * (t + dt)
        self.v["p"] = self.v["p0"]
