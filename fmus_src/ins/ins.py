"""INS FMU: error-state EKF over IMU, DVL and pressure, initialized from a surface fix."""

import math

import numpy as np

from components.ins import DEPTH_METHODS, Ins, InsParams
from fmus_src.common.runtime import ComponentFmu, Var

_P = InsParams()
_EULER = ("phi", "theta", "psi")


def level_due(t, dt, rate):
    """True when the step ending at t + dt ends a whole period of 1/rate (to 0.5 us of rate-time)."""
    if rate <= 0:
        return False
    s = (t + dt) * rate
    return abs(s - math.floor(s + 0.5)) < 5e-7


class InsFmu(ComponentFmu):
    """Navigation estimate (pose, velocity, covariance) at 10 Hz."""

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"omega.{a}", "input", start=0.0, unit="rad/s", description="IMU angular rate") for a in "xyz"),
        *(
            Var(
                f"f.{a}",
                "input",
                start=0.0 if a != "z" else -9.81,
                unit="m/s2",
                description="IMU specific force",
            )
            for a in "xyz"
        ),
        *(
            Var(
                f"attitude.{a}",
                "input",
                start=0.0,
                unit="rad",
                description="AHRS attitude, for initialization",
            )
            for a in _EULER
        ),
        *(
            Var(f"dvl.{a}", "input", start=0.0, unit="m/s", description="DVL velocity, body frame")
            for a in "xyz"
        ),
        Var("dvl.valid", "input", type="Boolean", start=False, description="DVL bottom lock"),
        Var("p_meas", "input", start=101325.0, unit="Pa", description="pressure sensor, absolute"),
        Var(
            "p_valid",
            "input",
            type="Boolean",
            start=True,
            description="the pressure sensor reads within its range (false: not fused)",
        ),
        Var(
            "imu_valid",
            "input",
            type="Boolean",
            start=True,
            description="the IMU sample is within its range (false: saturated, trusted far less)",
        ),
        Var("c", "input", start=1500.0, unit="m/s", description="sound speed (sound-velocity sensor)"),
        Var("fix.n", "input", start=0.0, unit="m"),
        Var("fix.e", "input", start=0.0, unit="m"),
        Var("fix.valid", "input", type="Boolean", start=False, description="a position fix is available"),
        Var(
            "fix.sigma", "input", start=2.0, unit="m", min=1e-3, description="fix standard deviation per axis"
        ),
        *(Var(f"eta_hat.{a}", "output", unit="m", description="estimated position, NED") for a in "xyz"),
        *(Var(f"eta_hat.{a}", "output", unit="rad", description="estimated attitude") for a in _EULER),
        *(Var(f"vel.{a}", "output", unit="m/s", description="estimated velocity, NED") for a in "ned"),
        *(
            Var(f"nu_hat.{a}", "output", unit="m/s", description="estimated velocity, body frame")
            for a in "uvw"
        ),
        *(Var(f"sigma.{a}", "output", unit="m", description="position standard deviation") for a in "ned"),
        Var("sigma.psi", "output", unit="rad", description="heading standard deviation"),
        Var("depth_meas", "output", unit="m", description="depth from pressure by depth_method"),
        Var("dvl_in_use", "output", type="Boolean", description="the last step fused a DVL velocity"),
        Var("init.n", "parameter", start=0.0, unit="m", description="surface position fix"),
        Var("init.e", "parameter", start=0.0, unit="m"),
        Var("init.d", "parameter", start=0.0, unit="m"),
        Var("latitude", "parameter", start=_P.latitude_deg, unit="deg", min=-90.0, max=90.0),
        Var(
            "depth_method",
            "parameter",
            type="Integer",
            start=DEPTH_METHODS.index(_P.depth_method),
            min=0,
            max=3,
            description="0 naive rho*g*z, 1 UNESCO 1983, 2 TEOS-10 z_from_p, 3 nominal-profile integration",
        ),
        Var(
            "gyro_noise", "parameter", start=_P.gyro_noise, unit="rad/s", min=0.0, description="per sqrt(Hz)"
        ),
        Var(
            "accel_noise", "parameter", start=_P.accel_noise, unit="m/s2", min=0.0, description="per sqrt(Hz)"
        ),
        Var("gyro_bias_sigma", "parameter", start=_P.gyro_bias_sigma, unit="rad/s", min=0.0),
        Var("accel_bias_sigma", "parameter", start=_P.accel_bias_sigma, unit="m/s2", min=0.0),
        Var("dvl_beam_noise", "parameter", start=_P.dvl_beam_noise, unit="m/s", min=1e-6),
        Var("dvl_scale_sigma", "parameter", start=_P.dvl_scale_sigma, unit="1", min=0.0),
        Var("dvl_sound_speed_assumed", "parameter", start=_P.dvl_sound_speed_assumed, unit="m/s", min=1000.0),
        Var("correct_sound_speed", "parameter", type="Boolean", start=True),
        Var("pressure_bias_sigma", "parameter", start=_P.pressure_bias_sigma, unit="Pa", min=0.0),
        Var("init_position_sigma", "parameter", start=_P.init_position_sigma, unit="m", min=1e-3),
        Var("init_heading_sigma", "parameter", start=_P.init_heading_sigma, unit="rad", min=1e-9),
        Var("init_roll_pitch_sigma", "parameter", start=_P.init_roll_pitch_sigma, unit="rad", min=1e-9),
        Var(
            "level_sigma",
            "parameter",
            start=0.02 * math.pi / 180,
            unit="rad",
            min=1e-9,
            description="roll/pitch accuracy assumed for the AHRS levelling (fused at level_rate)",
        ),
        Var("level_rate", "parameter", start=1.0, unit="Hz", min=0.0, description="0 turns levelling off"),
    )

    def initialize(self):
        v = self.v
        method = int(v["depth_method"])
        if not 0 <= method < len(DEPTH_METHODS):
            raise ValueError(f"depth_method = {method}; use 0..{len(DEPTH_METHODS) - 1}")
        self.model = Ins(
            InsParams(
                latitude_deg=v["latitude"],
                gyro_noise=v["gyro_noise"],
                accel_noise=v["accel_noise"],
                gyro_bias_sigma=v["gyro_bias_sigma"],
                accel_bias_sigma=v["accel_bias_sigma"],
                dvl_beam_noise=v["dvl_beam_noise"],
                dvl_scale_sigma=v["dvl_scale_sigma"],
                dvl_sound_speed_assumed=v["dvl_sound_speed_assumed"],
                correct_sound_speed=bool(v["correct_sound_speed"]),
                pressure_bias_sigma=v["pressure_bias_sigma"],
                depth_method=DEPTH_METHODS[method],
                init_position_sigma=v["init_position_sigma"],
                init_heading_sigma=v["init_heading_sigma"],
                init_roll_pitch_sigma=v["init_roll_pitch_sigma"],
            )
        )
        self.model.initialize(
            np.array([v["init.n"], v["init.e"], v["init.d"]]), np.array([v[f"attitude.{a}"] for a in _EULER])
        )
        v["depth_meas"] = 0.0
        self._publish()

    def _publish(self):
        v, m = self.v, self.model
        x = m.xn.tolist()
        phi = math.atan2(x[13], x[14])
        theta = -math.asin(max(-1.0, min(1.0, x[12])))
        psi = math.atan2(x[9], x[6])
        v["eta_hat.x"], v["eta_hat.y"], v["eta_hat.z"] = x[0], x[1], x[2]
        v["eta_hat.phi"], v["eta_hat.theta"], v["eta_hat.psi"] = phi, theta, psi
        v["vel.n"], v["vel.e"], v["vel.d"] = x[3], x[4], x[5]
        d = m.cov.diagonal().tolist()
        v["sigma.n"], v["sigma.e"], v["sigma.d"] = (math.sqrt(max(d[i], 0.0)) for i in range(3))
        v["sigma.psi"] = math.sqrt(max(d[8], 0.0))
        # body-frame velocity R^T v (R row-major in x[6:15])
        vn, ve, vd = x[3], x[4], x[5]
        v["nu_hat.u"] = x[6] * vn + x[9] * ve + x[12] * vd
        v["nu_hat.v"] = x[7] * vn + x[10] * ve + x[13] * vd
        v["nu_hat.w"] = x[8] * vn + x[11] * ve + x[14] * vd
        v["dvl_in_use"] = m.dvl_used

    def step(self, t, dt):
        v, m = self.v, self.model
        dvl = (v["dvl.x"], v["dvl.y"], v["dvl.z"]) if v["dvl.valid"] else None
        omega = (v["omega.x"], v["omega.y"], v["omega.z"])
        force = (v["f.x"], v["f.y"], v["f.z"])
        v["depth_meas"] = m.step(
            omega, force, dt, dvl, v["c"], v["p_meas"], bool(v["p_valid"]), bool(v["imu_valid"])
        )
        if v["fix.valid"]:
            m.update_position(v["fix.n"], v["fix.e"], v["fix.sigma"])
        if level_due(t, dt, v["level_rate"]):
            m.update_level(v["attitude.phi"], v["attitude.theta"], v["level_sigma"])
        self._publish()
