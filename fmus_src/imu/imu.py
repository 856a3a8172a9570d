"""IMU FMU: FOG-grade angular rate and specific force, with noise, biases and an AHRS attitude."""

import math

from components.noise import Noise
from components.sensors import DEG, Imu, ImuParams
from fmus_src.common.runtime import ComponentFmu, Var

#: the AHRS's noise: its own stream, seeded seed + this
AHRS_SEED_OFFSET = 7919

_P = ImuParams()
_NU = (("u", "m/s"), ("v", "m/s"), ("w", "m/s"), ("p", "rad/s"), ("q", "rad/s"), ("r", "rad/s"))
_ACC = {"m/s": "m/s2", "rad/s": "rad/s2"}
_EULER = ("phi", "theta", "psi")


class ImuFmu(ComponentFmu):
    """Angular rate and specific force in the body frame, at 10 Hz."""

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"nu.{n}", "input", start=0.0, unit=u, description="true body velocity") for n, u in _NU),
        *(
            Var(f"nudot.{n}", "input", start=0.0, unit=_ACC[u], description="true body acceleration")
            for n, u in _NU
        ),
        *(Var(f"eta.{a}", "input", start=0.0, unit="rad", description="true attitude") for a in _EULER),
        Var("g", "input", start=9.81, unit="m/s2", description="true gravity at the vehicle"),
        Var("T", "input", start=20.0, unit="degC", description="water temperature"),
        Var("p", "input", start=0.0, unit="Pa", description="sea pressure"),
        *(Var(f"omega.{a}", "output", unit="rad/s", description="measured angular rate") for a in "xyz"),
        *(Var(f"f.{a}", "output", unit="m/s2", description="measured specific force") for a in "xyz"),
        *(Var(f"attitude.{a}", "output", unit="rad", description="AHRS attitude") for a in _EULER),
        Var(
            "valid",
            "output",
            type="Boolean",
            start=True,
            description="every axis within its rated range (false: the sample is clipped there)",
        ),
        Var(
            "gyro_noise_density",
            "parameter",
            start=_P.gyro_arw,
            unit="rad/s",
            min=0.0,
            description="angle random walk, (rad/s)/sqrt(Hz) (0.005 deg/sqrt(h))",
        ),
        Var(
            "gyro_bias_sigma",
            "parameter",
            start=_P.gyro_bias_sigma,
            unit="rad/s",
            min=0.0,
            description="bias instability (Gauss-Markov sigma), 0.01 deg/h",
        ),
        Var("gyro_bias_tau", "parameter", start=_P.gyro_bias_tau, unit="s", min=1e-3),
        Var("gyro_turn_on", "parameter", start=_P.gyro_turn_on, unit="rad/s", min=0.0),
        Var(
            "accel_noise_density",
            "parameter",
            start=_P.accel_vrw,
            unit="m/s2",
            min=0.0,
            description="velocity random walk, (m/s^2)/sqrt(Hz) (20 ug/sqrt(Hz))",
        ),
        Var("accel_bias_sigma", "parameter", start=_P.accel_bias_sigma, unit="m/s2", min=0.0),
        Var("accel_bias_tau", "parameter", start=_P.accel_bias_tau, unit="s", min=1e-3),
        Var("accel_turn_on", "parameter", start=_P.accel_turn_on, unit="m/s2", min=0.0, description="50 ug"),
        Var("gyro_temp_coeff", "parameter", start=_P.gyro_temp_coeff, unit="rad/s", description="per degC"),
        Var("accel_temp_coeff", "parameter", start=_P.accel_temp_coeff, unit="m/s2", description="per degC"),
        Var(
            "accel_pressure_coeff",
            "parameter",
            start=_P.accel_pressure_coeff,
            unit="m/s2",
            description="per MPa",
        ),
        Var("t_cal", "parameter", start=_P.t_cal, unit="degC", description="calibration temperature"),
        Var("ahrs_roll_pitch_sigma", "parameter", start=0.01 * DEG, unit="rad", min=0.0),
        Var("ahrs_heading_sigma", "parameter", start=0.05 * DEG, unit="rad", min=0.0),
        Var(
            "seed",
            "parameter",
            type="Integer",
            start=0,
            variability="tunable",
            description="seed of the noise (set while stepping: new noise from here on)",
        ),
        Var(
            "rate_range",
            "parameter",
            start=_P.rate_range,
            unit="rad/s",
            min=0.0,
            description="rated, each axis",
        ),
        Var(
            "accel_range",
            "parameter",
            start=_P.accel_range,
            unit="m/s2",
            min=0.0,
            description="rated, each axis",
        ),
    )

    def initialize(self):
        v = self.v
        self.model = Imu(
            ImuParams(
                v["gyro_noise_density"],
                v["gyro_bias_sigma"],
                v["gyro_bias_tau"],
                v["gyro_turn_on"],
                v["accel_noise_density"],
                v["accel_bias_sigma"],
                v["accel_bias_tau"],
                v["accel_turn_on"],
                v["gyro_temp_coeff"],
                v["accel_temp_coeff"],
                v["accel_pressure_coeff"],
                v["t_cal"],
                int(v["seed"]),
                v["rate_range"],
                v["accel_range"],
            )
        )
        self.ahrs_rng = Noise(int(v["seed"]), offset=AHRS_SEED_OFFSET)
        self._sample(0.1)

    def generators(self):
        return [self.model.rng, self.ahrs_rng]

    def _sample(self, dt):
        v = self.v
        nu = (v["nu.u"], v["nu.v"], v["nu.w"], v["nu.p"], v["nu.q"], v["nu.r"])
        nud = (v["nudot.u"], v["nudot.v"], v["nudot.w"], v["nudot.p"], v["nudot.q"], v["nudot.r"])
        phi, theta, psi = v["eta.phi"], v["eta.theta"], v["eta.psi"]
        rate, force = self.model.sample_floats(nu, nud, phi, theta, v["g"], v["T"], v["p"], dt)
        rate, force, v["valid"] = self.model.clip(rate, force)
        v["omega.x"], v["omega.y"], v["omega.z"] = rate
        v["f.x"], v["f.y"], v["f.z"] = force
        n = self.ahrs_rng.normals(3)
        s_rp, s_h = v["ahrs_roll_pitch_sigma"], v["ahrs_heading_sigma"]
        v["attitude.phi"] = phi + s_rp * n[0]
        v["attitude.theta"] = theta + s_rp * n[1]
        v["attitude.psi"] = (psi + s_h * n[2] + math.pi) % (2 * math.pi) - math.pi

    def step(self, t, dt):
        self._sample(dt)
