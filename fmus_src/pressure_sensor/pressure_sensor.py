"""Pressure sensor FMU: quartz gauge, accuracy class, resolution, noise and drift."""

from components.sensors import PressureParams, PressureSensor
from fmus_src.common.runtime import ComponentFmu, Var

_P = PressureParams()


class PressureSensorFmu(ComponentFmu):
    """Absolute pressure reading."""

    STEP_SIZE = 0.1
    VARIABLES = (
        Var("p_abs", "input", start=101325.0, unit="Pa", description="true absolute pressure"),
        Var(
            "p_meas", "output", unit="Pa", description="measured absolute pressure (saturates at full scale)"
        ),
        Var(
            "valid",
            "output",
            type="Boolean",
            start=True,
            description="the pressure is within the rated range (false: p_meas is the saturated full scale)",
        ),
        Var("full_scale", "parameter", start=_P.full_scale, unit="Pa", min=1e3),
        Var(
            "accuracy",
            "parameter",
            start=_P.accuracy,
            unit="1",
            min=0.0,
            description="bound of the offset, of FS",
        ),
        Var("resolution", "parameter", start=_P.resolution, unit="1", min=0.0, description="fraction of FS"),
        Var("noise", "parameter", start=_P.noise, unit="1", min=0.0, description="sigma per sample, of FS"),
        Var("drift_per_year", "parameter", start=_P.drift_per_year, unit="1", description="fraction of FS"),
        Var(
            "seed",
            "parameter",
            type="Integer",
            start=0,
            variability="tunable",
            description="seed of the noise (set while stepping: new noise from here on)",
        ),
    )

    def initialize(self):
        v = self.v
        self.model = PressureSensor(
            PressureParams(
                v["full_scale"],
                v["accuracy"],
                v["resolution"],
                v["noise"],
                v["drift_per_year"],
                int(v["seed"]),
            )
        )
        v["p_meas"] = self.model.measure(v["p_abs"], 0.0)
        v["valid"] = self.model.in_range(v["p_abs"])

    def generators(self):
        return [self.model.rng]

    def step(self, t, dt):
        v = self.v
        v["p_meas"] = self.model.measure(v["p_abs"], t + dt)
        v["valid"] = self.model.in_range(v["p_abs"])
