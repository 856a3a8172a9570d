"""Build ins.fmu in C: the CasADi expressions of components.ins_casadi (the error-state EKF,
the depth conversions and the profile table) on the generic FMI layer
(fmus_src/common/casadi_fmu.py), with the contract of the Python FMU in ins.py (its
reference twin: ``--python`` builds it).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import casadi as ca

from components.ins import SATURATED_QSCALE, InsParams
from components.ins_casadi import NX, PARAMS, depth_expression, functions, param_vector
from fmus_src.common.casadi_fmu import Core, main
from fmus_src.ins.ins import _EULER, InsFmu

#: FMU parameter of each filter parameter (the others keep InsParams' values)
_EXPOSED = {
    "latitude_deg": "latitude",
    "gyro_noise": "gyro_noise",
    "accel_noise": "accel_noise",
    "gyro_bias_sigma": "gyro_bias_sigma",
    "accel_bias_sigma": "accel_bias_sigma",
    "dvl_beam_noise": "dvl_beam_noise",
    "dvl_scale_sigma": "dvl_scale_sigma",
    "dvl_sound_speed_assumed": "dvl_sound_speed_assumed",
    "correct_sound_speed": "correct_sound_speed",
    "pressure_bias_sigma": "pressure_bias_sigma",
    "depth_method": "depth_method",
    "init_position_sigma": "init_position_sigma",
    "init_heading_sigma": "init_heading_sigma",
    "init_roll_pitch_sigma": "init_roll_pitch_sigma",
}
_NP = 17 * 17


def _outputs(xn, pv, depth, dvl_used):
    """The FMU's outputs from the filter state (InsFmu._publish)."""
    phi = ca.atan2(xn[13], xn[14])
    theta = -ca.asin(ca.fmax(-1.0, ca.fmin(1.0, xn[12])))
    psi = ca.atan2(xn[9], xn[6])
    y = {"eta_hat.x": xn[0], "eta_hat.y": xn[1], "eta_hat.z": xn[2]}
    y.update({"eta_hat.phi": phi, "eta_hat.theta": theta, "eta_hat.psi": psi})
    y.update({"vel.n": xn[3], "vel.e": xn[4], "vel.d": xn[5]})
    for k, a in enumerate("ned"):
        y[f"sigma.{a}"] = ca.sqrt(ca.fmax(pv[k * 17 + k], 0.0))
    y["sigma.psi"] = ca.sqrt(ca.fmax(pv[8 * 17 + 8], 0.0))
    vn, ve, vd = xn[3], xn[4], xn[5]
    y["nu_hat.u"] = xn[6] * vn + xn[9] * ve + xn[12] * vd
    y["nu_hat.v"] = xn[7] * vn + xn[10] * ve + xn[13] * vd
    y["nu_hat.w"] = xn[8] * vn + xn[11] * ve + xn[14] * vd
    y["depth_meas"] = depth
    y["dvl_in_use"] = dvl_used
    return y


def core() -> Core:
    """The navigation filter as CasADi expressions of the FMU's variables."""
    c = Core(
        "ins",
        InsFmu.VARIABLES,
        n_states=NX + _NP + 2,
        step_size=InsFmu.STEP_SIZE,
        description="Navigation estimate (pose, velocity, covariance) at 10 Hz (C, CasADi-generated)",
        mx=True,
    )
    u, p = c.u, c.p
    defaults = dict(zip(PARAMS, param_vector(InsParams()), strict=True))
    prm = ca.vertcat(*(p[_EXPOSED[k]] if k in _EXPOSED else defaults[k] for k in PARAMS))
    f = functions()
    # initialization: at rest at the surface fix, attitude from the AHRS
    x0, p0 = f["initial"](
        ca.vertcat(p["init.n"], p["init.e"], p["init.d"]),
        ca.vertcat(*(u[f"attitude.{a}"] for a in _EULER)),
        prm,
    )
    c.initial(ca.vertcat(x0, p0, 0.0, 0.0), publish(x0, p0, 0.0, 0.0))
    # a step: the depth conversion, predict, DVL (when locked), depth, fix (when valid), levelling
    xn, pv = c.x[0:NX], c.x[NX : NX + _NP]
    z = depth_expression(u["p_meas"], p["depth_method"], p["latitude"])
    sound = u["c"]
    correct = ca.logic_and(p["correct_sound_speed"], sound != 0)
    scale = ca.if_else(correct, sound / p["dvl_sound_speed_assumed"], 1.0)
    y = ca.vertcat(u["dvl.x"], u["dvl.y"], u["dvl.z"]) * scale
    qscale = ca.if_else(u["imu_valid"], 1.0, SATURATED_QSCALE)
    x1, p1, _ = f["step"](
        xn,
        pv,
        *(ca.vertcat(*(u[f"{s}.{a}"] for a in "xyz")) for s in ("omega", "f")),
        c.h,
        qscale,
        y,
        u["dvl.valid"],
        z,
        u["p_valid"],
        prm,
    )
    x2, p2 = f["position"](x1, p1, u["fix.n"], u["fix.e"], u["fix.sigma"])
    x2 = ca.if_else(u["fix.valid"], x2, x1, True)
    p2 = ca.if_else(u["fix.valid"], p2, p1, True)
    # levelling on whole periods of 1/level_rate (fmus_src/ins/ins.py level_due)
    s = (c.t + c.h) * p["level_rate"]
    due = ca.logic_and(p["level_rate"] > 0, ca.fabs(s - ca.floor(s + 0.5)) < 5e-7)
    x3, p3 = f["level"](x2, p2, u["attitude.phi"], u["attitude.theta"], p["level_sigma"])
    x3 = ca.if_else(due, x3, x2, True)
    p3 = ca.if_else(due, p3, p2, True)
    c.update(ca.vertcat(x3, p3, z, u["dvl.valid"]), publish(x3, p3, z, u["dvl.valid"]))
    return c


def _publish_function():
    xn, pv, z, valid = ca.SX.sym("xn", NX), ca.SX.sym("P", _NP), ca.SX.sym("z"), ca.SX.sym("valid")
    y = _outputs(xn, pv, z, valid)
    return ca.Function("ins_outputs", [xn, pv, z, valid], [ca.vertcat(*y.values())]), list(y)


def publish(xn, pv, z, valid):
    """The outputs through one SX function (one call in the MX graph)."""
    f, names = _publish_function()
    y = f(xn, pv, z, valid)
    return {n: y[k] for k, n in enumerate(names)}


if __name__ == "__main__":
    main(core, __file__)
