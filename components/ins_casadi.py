"""The INS filter in CasADi expressions: the source of the INS C FMU and of :class:`~components.ins.Ins`.

The same mathematics as the numpy reference in components.ins (tests check that the
two agree to rounding), written once more in CasADi symbols with the filter's
parameters as symbols too: fmus_src/ins/build.py generates the INS C FMU from these
expressions, and :class:`~components.ins.Ins` evaluates them with CasADi.

The nominal state ``xn`` (23) is position, velocity, the body-to-NED rotation (9,
row-major), gyro and accelerometer biases, the DVL scale error and the depth bias; the
covariance ``pv`` of the 17-element error state is stored row-major (289).
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

from .depth import DEPTH_METHODS, P_ATM, profile_interpolant

__all__ = ["N", "NX", "PARAMS", "param_vector", "functions", "depth_expression", "profile_interpolant"]

N, NX = 17, 23

#: the filter's parameters, in the order of the CasADi functions' parameter vector
#: (InsParams' fields; ``depth_method`` as its index in DEPTH_METHODS)
PARAMS = (
    "latitude_deg",
    "gyro_noise",
    "accel_noise",
    "gyro_bias_sigma",
    "gyro_bias_tau",
    "accel_bias_sigma",
    "accel_bias_tau",
    "dvl_beam_noise",
    "dvl_beam_angle_deg",
    "dvl_scale_sigma",
    "dvl_sound_speed_assumed",
    "correct_sound_speed",
    "pressure_noise",
    "depth_sigma_floor",
    "pressure_bias_sigma",
    "depth_method",
    "init_position_sigma",
    "init_velocity_sigma",
    "init_roll_pitch_sigma",
    "init_heading_sigma",
    "gravity0",
    "gravity_gradient",
)


def param_vector(params: Any) -> list[float]:
    """Return the numbers of an InsParams in the order of :data:`PARAMS`."""
    out = []
    for name in PARAMS:
        v = getattr(params, name)
        out.append(float(DEPTH_METHODS.index(v)) if name == "depth_method" else float(v))
    return out


def _skew(v: Any) -> Any:
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def _exp(w: Any) -> Any:
    th2 = ca.dot(w, w)
    th = ca.sqrt(th2 + 1e-300)
    k = _skew(w)
    small = th2 < 1e-18
    a = ca.if_else(small, 1.0, ca.sin(th) / th)
    b = ca.if_else(small, 0.5, (1 - ca.cos(th)) / (th2 + 1e-300))
    return ca.SX.eye(3) + a * k + b * (k @ k)


def _unpack(xn: Any) -> tuple[Any, ...]:
    rot = ca.reshape(xn[6:15], 3, 3).T  # row-major storage
    return xn[0:3], xn[3:6], rot, xn[15:18], xn[18:21], xn[21], xn[22]


def _pack(pos: Any, vel: Any, rot: Any, bg: Any, ba: Any, s: Any, bz: Any) -> Any:
    return ca.vertcat(pos, vel, ca.reshape(rot.T, 9, 1), bg, ba, s, bz)


def _inject(xn: Any, dx: Any) -> Any:
    pos, vel, rot, bg, ba, s, bz = _unpack(xn)
    return _pack(
        pos + dx[0:3],
        vel + dx[3:6],
        rot @ _exp(dx[6:9]),
        bg + dx[9:12],
        ba + dx[12:15],
        s + dx[15],
        bz + dx[16],
    )


def _update(xn: Any, pc: Any, res: Any, h: Any, rm: Any) -> tuple[Any, Any, Any]:
    s = h @ pc @ h.T + rm
    sinv = ca.inv(s)  # 1x1, 2x2 or 3x3: an explicit inverse is cheap and exact enough
    k = pc @ h.T @ sinv
    dx = k @ res
    ikh = ca.SX.eye(N) - k @ h
    p_new = ikh @ pc @ ikh.T + k @ rm @ k.T  # Joseph form
    nis = res.T @ sinv @ res
    return _inject(xn, dx), p_new, nis


def _cov(pv: Any) -> Any:
    return ca.reshape(pv, N, N).T  # row-major


def _flat(pc: Any) -> Any:
    return ca.reshape(pc.T, N * N, 1)


def depth_expression(p_abs: Any, method: Any, latitude: Any) -> Any:
    """Depth (m) from absolute pressure (Pa) by ``method`` (0..3), as components.ins.depth_from_pressure."""
    p = p_abs - P_ATM
    naive = p / (1025.0 * 9.81)
    # UNESCO 1983 (Fofonoff & Millard eq. 25)
    pd = p / 1e4
    s2 = ca.sin(latitude * (math.pi / 180.0)) ** 2
    g = 9.780318 * (1.0 + (5.2788e-3 + 2.36e-5 * s2) * s2) + 1.092e-6 * pd
    unesco = (((-1.82e-15 * pd + 2.279e-10) * pd - 2.2512e-5) * pd + 9.72659) * pd / g
    # TEOS-10 gsw_z_from_p (geo_strf_dyn_height = sea_surface_geopotential = 0), GSW-C's formula
    teos = -_z_from_p(pd, latitude)
    profile = profile_interpolant()(ca.vertcat(latitude, p))
    return ca.if_else(
        method == 0, naive, ca.if_else(method == 1, unesco, ca.if_else(method == 2, teos, profile))
    )


def _z_from_p(p_dbar: Any, lat: Any) -> Any:
    h006, h007 = -2.1078768810e-9, 2.8019291329e-10
    z = p_dbar * 1.0e-4
    dyn = z * (
        9.726613854843870e-4
        + z
        * (
            -2.252956605630465e-5
            + z
            * (
                2.376909655387404e-6
                + z * (-1.664294869986011e-7 + z * (-5.988108894465758e-9 + z * (h006 + h007 * z)))
            )
        )
    )
    enthalpy = dyn * 1e4 * 1.0e4
    x = ca.sin(lat * (math.pi / 180.0))
    sin2 = x * x
    b = 9.780327 * (1.0 + (5.2792e-3 + (2.32e-5 * sin2)) * sin2)
    a = -0.5 * 2.26e-7 * b
    return -2.0 * enthalpy / (b + ca.sqrt(b * b - 4.0 * a * enthalpy))


def _sym(name: str, n: int = 1) -> Any:
    return ca.SX.sym(name, n)


def functions() -> dict[str, ca.Function]:
    """Return the filter's steps as CasADi functions of (state, covariance, measurements, parameters).

    predict(xn, P, omega, force, dt, qscale, prm) (qscale multiplies the process noise:
    1, or more while the IMU is saturated); dvl(xn, P, y, prm) (y already corrected for
    sound speed); depth(xn, P, z, prm); position(xn, P, north, east, sigma);
    level(xn, P, roll, pitch, sigma); step(xn, P, omega, force, dt, qscale, y, valid, z,
    zvalid, prm) (predict, the DVL update when valid, the depth update when zvalid);
    initial(position, euler, prm).
    """
    if _FUNCTIONS:
        return _FUNCTIONS
    xn, pv, prm = _sym("xn", NX), _sym("P", N * N), _sym("prm", len(PARAMS))
    p = {k: prm[i] for i, k in enumerate(PARAMS)}
    pc = _cov(pv)
    pos, vel, rot, bg, ba, s, bz = _unpack(xn)
    # -- predict ---------------------------------------------------------------------------
    omega, force, dt, qscale = _sym("omega", 3), _sym("force", 3), _sym("dt"), _sym("qscale")
    # the gravity model at the estimated depth, held to the ocean's (an unaided vertical
    # channel must not feed a runaway depth back into gravity without bound)
    g = p["gravity0"] + p["gravity_gradient"] * ca.fmin(ca.fmax(pos[2], 0.0), 11000.0)
    w = omega - bg
    f = force - ba
    a = rot @ f + ca.vertcat(0, 0, g)
    pos_n = pos + vel * dt + 0.5 * a * dt * dt
    vel_n = vel + a * dt
    rot_n = rot @ _exp(w * dt)
    fm = ca.SX.zeros(N, N)
    fm[0:3, 3:6] = ca.SX.eye(3)
    fm[3:6, 6:9] = -rot @ _skew(f)
    fm[3:6, 12:15] = -rot
    fm[6:9, 6:9] = -_skew(w)
    fm[6:9, 9:12] = -ca.SX.eye(3)
    fm[9:12, 9:12] = -ca.SX.eye(3) / p["gyro_bias_tau"]
    fm[12:15, 12:15] = -ca.SX.eye(3) / p["accel_bias_tau"]
    fdt = fm * dt
    phi = ca.SX.eye(N) + fdt + 0.5 * fdt @ fdt
    q = ca.vertcat(
        ca.SX.zeros(3),
        ca.SX.ones(3) * p["accel_noise"] ** 2,
        ca.SX.ones(3) * p["gyro_noise"] ** 2,
        ca.SX.ones(3) * 2 * p["gyro_bias_sigma"] ** 2 / p["gyro_bias_tau"],
        ca.SX.ones(3) * 2 * p["accel_bias_sigma"] ** 2 / p["accel_bias_tau"],
        ca.SX.zeros(2),
    )
    p_n = phi @ pc @ phi.T + ca.diag(q * (dt * qscale))
    p_n = 0.5 * (p_n + p_n.T)
    predict = ca.Function(
        "ins_predict",
        [xn, pv, omega, force, dt, qscale, prm],
        [_pack(pos_n, vel_n, rot_n, bg, ba, s, bz), _flat(p_n)],
    )
    # -- DVL update --------------------------------------------------------------------------
    y = _sym("y", 3)
    vb = rot.T @ vel
    k = 1.0 + s
    h = ca.SX.zeros(3, N)
    h[:, 3:6] = k * rot.T
    h[:, 6:9] = k * _skew(vb)
    h[:, 15] = vb
    ang = p["dvl_beam_angle_deg"] * (math.pi / 180.0)
    sxy = p["dvl_beam_noise"] / (math.sqrt(2.0) * ca.sin(ang))
    sz = p["dvl_beam_noise"] / (2.0 * ca.cos(ang))
    rm = ca.diag(ca.vertcat(sxy**2, sxy**2, sz**2))
    x_d, p_d, nis = _update(xn, pc, y - k * vb, h, rm)
    dvl = ca.Function("ins_dvl", [xn, pv, y, prm], [x_d, _flat(p_d), nis])
    # -- depth update ------------------------------------------------------------------------
    zm = _sym("z")
    hz = ca.SX.zeros(1, N)
    hz[0, 2] = 1.0
    hz[0, 16] = 1.0
    sp = p["pressure_noise"] / (1030.0 * 9.8)
    x_z, p_z, _ = _update(xn, pc, zm - (pos[2] + bz), hz, sp**2 + p["depth_sigma_floor"] ** 2)
    depth = ca.Function("ins_depth", [xn, pv, zm, prm], [x_z, _flat(p_z)])
    # -- position fix --------------------------------------------------------------------------
    north, east, sigma = _sym("north"), _sym("east"), _sym("sigma")
    hp = ca.SX.zeros(2, N)
    hp[0, 0] = 1.0
    hp[1, 1] = 1.0
    x_p, p_p, _ = _update(xn, pc, ca.vertcat(north, east) - pos[0:2], hp, ca.SX.eye(2) * sigma**2)
    position = ca.Function("ins_position", [xn, pv, north, east, sigma], [x_p, _flat(p_p)])
    # -- levelling against the AHRS (roll, pitch) ------------------------------------------------
    roll, pitch = _sym("roll"), _sym("pitch")
    e_phi = ca.atan2(rot[2, 1], rot[2, 2])
    e_theta = -ca.asin(ca.fmax(-1.0, ca.fmin(1.0, rot[2, 0])))
    hl = ca.SX.zeros(2, N)
    for j in range(3):  # d(roll, pitch) / d(rotation error j): R' = R (I + [e_j]x)
        e = ca.SX.zeros(3)
        e[j] = 1.0
        d = rot[2, :] @ _skew(e)
        hl[0, 6 + j] = (rot[2, 2] * d[1] - rot[2, 1] * d[2]) / (rot[2, 1] ** 2 + rot[2, 2] ** 2)
        hl[1, 6 + j] = -d[0] / ca.sqrt(1.0 - rot[2, 0] ** 2)
    res = ca.vertcat(roll - e_phi, pitch - e_theta)
    x_l, p_l, _ = _update(xn, pc, res, hl, ca.SX.eye(2) * sigma**2)
    level = ca.Function("ins_level", [xn, pv, roll, pitch, sigma], [x_l, _flat(p_l)])
    # -- one whole step: predict, the DVL update if ``valid``, the depth update -------------
    valid, zvalid = _sym("valid"), _sym("zvalid")
    x1, p1 = predict(xn, pv, omega, force, dt, qscale, prm)
    x2, p2, nis2 = dvl(x1, p1, y, prm)
    x2 = ca.if_else(valid, x2, x1)
    p2 = ca.if_else(valid, p2, p1)
    x3, p3 = depth(x2, p2, zm, prm)
    x3 = ca.if_else(zvalid, x3, x2)
    p3 = ca.if_else(zvalid, p3, p2)
    step = ca.Function(
        "ins_step",
        [xn, pv, omega, force, dt, qscale, y, valid, zm, zvalid, prm],
        [x3, p3, ca.if_else(valid, nis2, 0.0)],
    )
    # -- initialization: at rest at a position fix, attitude from the AHRS -------------------------
    p0, eu = _sym("position", 3), _sym("euler", 3)
    from .hydrodynamics import _rotation_sx

    r0 = _rotation_sx(eu[0], eu[1], eu[2])
    x0 = _pack(p0, ca.SX.zeros(3), r0, ca.SX.zeros(3), ca.SX.zeros(3), 0.0, 0.0)
    dzdp = 1.0 / (1030.0 * 9.8)
    sig = ca.vertcat(
        *([p["init_position_sigma"]] * 3),
        *([p["init_velocity_sigma"]] * 3),
        *([p["init_roll_pitch_sigma"]] * 2),
        p["init_heading_sigma"],
        *([p["gyro_bias_sigma"]] * 3),
        *([p["accel_bias_sigma"]] * 3),
        p["dvl_scale_sigma"],
        p["pressure_bias_sigma"] * dzdp,
    )
    initial = ca.Function("ins_initial", [p0, eu, prm], [x0, _flat(ca.diag(sig**2))])
    _FUNCTIONS.update(
        predict=predict, dvl=dvl, depth=depth, position=position, level=level, step=step, initial=initial
    )
    return _FUNCTIONS


_FUNCTIONS: dict[str, ca.Function] = {}
