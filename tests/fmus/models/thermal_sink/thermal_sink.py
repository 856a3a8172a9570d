"""Takes a temperature in K and a pressure in Pa, and echoes them."""

from fmus_src.common.runtime import ComponentFmu, Var


class ThermalSink(ComponentFmu):
    VARIABLES = (
        Var("T_in", "input", start=0.0, unit="K"),
        Var("p_in", "input", start=0.0, unit="Pa"),
        Var("T_seen", "output", unit="K", depends_on=("T_in",)),
        Var("p_seen", "output", unit="Pa", depends_on=("p_in",)),
    )

    def initialize(self):
        self.v["T_seen"] = self.v["T_in"]
        self.v["p_seen"] = self.v["p_in"]

    def step(self, t, dt):
        self.v["T_seen"] = self.v["T_in"]
        self.v["p_seen"] = self.v["p_in"]
