"""Build imu.fmu in C: the IMU of components.sensors (and the AHRS attitude of imu.py) as
CasADi expressions on the generic FMI layer (fmus_src/common/casadi_fmu.py), its noise
drawn in C from cosim's shared generator (components/noise.py), with the contract of the
Python FMU in imu.py, its reference twin (``--python`` builds that one instead): the same
variables, and the same numbers from the same seed (tests/fmus/test_c_twins.py).
"""

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import casadi as ca

from fmus_src.common.casadi_fmu import Core, main
from fmus_src.imu.imu import _NU, AHRS_SEED_OFFSET, ImuFmu

_TWO_PI = 2 * math.pi


def _sample(c, gm_g, gm_a, on_g, on_a, n, dt):
    """One sample (components.sensors.Imu.sample_floats and clip): the new biases, rate, force, valid."""
    u, p = c.u, c.p
    pg, pa = ca.exp(-dt / p["gyro_bias_tau"]), ca.exp(-dt / p["accel_bias_tau"])
    qg = p["gyro_bias_sigma"] * ca.sqrt(1 - pg * pg)
    qa = p["accel_bias_sigma"] * ca.sqrt(1 - pa * pa)
    ng, na = p["gyro_noise_density"] / ca.sqrt(dt), p["accel_noise_density"] / ca.sqrt(dt)
    gg = [gm_g[i] * pg + qg * n[i] for i in range(3)]
    ga = [gm_a[i] * pa + qa * n[3 + i] for i in range(3)]
    dt_c = u["T"] - p["t_cal"]
    tg = p["gyro_temp_coeff"] * dt_c
    tc, pc = p["accel_temp_coeff"] * dt_c, p["accel_pressure_coeff"] * u["p"] / 1e6
    vu, vv, vw, pr, q, r = (u[f"nu.{a}"] for a, _ in _NU)
    nd = [u[f"nudot.{a}"] for a, _ in _NU]
    phi, theta, g = u["eta.phi"], u["eta.theta"], u["g"]
    ct, st = ca.cos(theta), ca.sin(theta)
    sf = (
        nd[0] + q * vw - r * vv + g * st,
        nd[1] + r * vu - pr * vw - g * ct * ca.sin(phi),
        nd[2] + pr * vv - q * vu - g * ct * ca.cos(phi),
    )
    nu_rate = (pr, q, r)
    rate = [nu_rate[i] + ((on_g[i] + gg[i]) + tg) + ng * n[6 + i] for i in range(3)]
    force = [sf[i] + (((on_a[i] + ga[i]) + tc) + pc) + na * n[9 + i] for i in range(3)]
    rr, ar = p["rate_range"], p["accel_range"]
    big = lambda xs: ca.fmax(ca.fmax(ca.fabs(xs[0]), ca.fabs(xs[1])), ca.fabs(xs[2]))  # noqa: E731
    valid = ca.logic_and(big(rate) <= rr, big(force) <= ar)
    # clipping changes nothing within the range, so it is applied always
    rate = [ca.fmin(ca.fmax(x, -rr), rr) for x in rate]
    force = [ca.fmin(ca.fmax(x, -ar), ar) for x in force]
    return gg, ga, rate, force, valid


def _attitude(c, nb):
    """The AHRS attitude: the truth with its noise, heading wrapped to [-pi, pi) (Python's %)."""
    u, p = c.u, c.p
    s_rp, s_h = p["ahrs_roll_pitch_sigma"], p["ahrs_heading_sigma"]
    x = u["eta.psi"] + s_h * nb[2] + math.pi
    m = ca.fmod(x, _TWO_PI)
    m = ca.if_else(m < 0, m + _TWO_PI, m)
    return {
        "attitude.phi": u["eta.phi"] + s_rp * nb[0],
        "attitude.theta": u["eta.theta"] + s_rp * nb[1],
        "attitude.psi": m - math.pi,
    }


def _outputs(rate, force, valid, att):
    y = {f"omega.{a}": rate[i] for i, a in enumerate("xyz")}
    y.update({f"f.{a}": force[i] for i, a in enumerate("xyz")})
    y.update(att)
    y["valid"] = valid
    return y


def core() -> Core:
    """The IMU as CasADi expressions of the FMU's variables; its noise from two streams."""
    c = Core(
        "imu",
        ImuFmu.VARIABLES,
        n_states=12,
        step_size=ImuFmu.STEP_SIZE,
        description="FOG-grade angular rate and specific force, with noise, biases and an AHRS attitude "
        "(C, CasADi-generated)",
    )
    p = c.p
    # the model's stream: at initialization the turn-on biases, the Gauss-Markov biases and
    # the first sample (12 + 12); a step, 12. The AHRS's: 3 and 3.
    w0, w = c.noise("n" * 24, "n" * 12)
    b0, b = c.noise("nnn", "nnn", seed_offset=AHRS_SEED_OFFSET)
    on_g = [p["gyro_turn_on"] * w0[i] for i in range(3)]
    on_a = [p["accel_turn_on"] * w0[3 + i] for i in range(3)]
    gm_g = [p["gyro_bias_sigma"] * w0[6 + i] for i in range(3)]
    gm_a = [p["accel_bias_sigma"] * w0[9 + i] for i in range(3)]
    gg, ga, rate, force, valid = _sample(c, gm_g, gm_a, on_g, on_a, w0[12:24], 0.1)
    c.initial(ca.vertcat(*gg, *ga, *on_g, *on_a), _outputs(rate, force, valid, _attitude(c, b0)))
    x = c.x
    gg, ga, rate, force, valid = _sample(c, x[0:3], x[3:6], x[6:9], x[9:12], w, c.h)
    c.update(ca.vertcat(*gg, *ga, x[6:9], x[9:12]), _outputs(rate, force, valid, _attitude(c, b)))
    return c


if __name__ == "__main__":
    main(core, __file__)
