"""DVL FMU: bottom-track velocity and altitude, lock within range, sound-speed scale error."""

from components.sensors import Dvl, DvlParams
from fmus_src.common.runtime import ComponentFmu, Var

_P = DvlParams()


class DvlFmu(ComponentFmu):
    """Velocity over ground in the body frame and altitude, with a valid flag."""

    STEP_SIZE = 0.1
    VARIABLES = (
        Var("nu.u", "input", start=0.0, unit="m/s"),
        Var("nu.v", "input", start=0.0, unit="m/s"),
        Var("nu.w", "input", start=0.0, unit="m/s"),
        Var("eta.phi", "input", start=0.0, unit="rad"),
        Var("eta.theta", "input", start=0.0, unit="rad"),
        Var("altitude", "input", start=0.0, unit="m", description="true height above the seabed"),
        Var("c", "input", start=1500.0, unit="m/s", description="true sound speed at the transducer"),
        Var("v.x", "output", unit="m/s", description="measured velocity, body frame"),
        Var("v.y", "output", unit="m/s"),
        Var("v.z", "output", unit="m/s"),
        Var("altitude_meas", "output", unit="m", description="measured altitude (0 when not locked)"),
        Var("valid", "output", type="Boolean", description="bottom lock"),
        Var("beam_angle", "parameter", start=_P.beam_angle_deg, unit="deg", min=1.0, max=59.0),
        Var("min_range", "parameter", start=_P.min_range, unit="m", min=0.0),
        Var("max_range", "parameter", start=_P.max_range, unit="m", min=0.1),
        Var("beam_noise", "parameter", start=_P.beam_noise, unit="m/s", min=0.0),
        Var(
            "sound_speed_assumed",
            "parameter",
            start=_P.sound_speed_assumed,
            unit="m/s",
            min=1000.0,
            max=2000.0,
        ),
        Var(
            "scale_accuracy",
            "parameter",
            start=_P.scale_accuracy,
            unit="1",
            min=0.0,
            description="bound of the instrument's scale-factor error, drawn once",
        ),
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
        self.model = Dvl(
            DvlParams(
                v["beam_angle"],
                v["min_range"],
                v["max_range"],
                v["beam_noise"],
                v["sound_speed_assumed"],
                v["scale_accuracy"],
                int(v["seed"]),
            )
        )
        self._measure()

    def generators(self):
        return [self.model.rng]

    def _measure(self):
        v = self.v
        vel, alt, valid = self.model.measure_floats(
            v["nu.u"], v["nu.v"], v["nu.w"], v["eta.phi"], v["eta.theta"], v["altitude"], v["c"]
        )
        v["v.x"], v["v.y"], v["v.z"] = vel
        v["altitude_meas"] = alt
        v["valid"] = valid

    def step(self, t, dt):
        self._measure()
