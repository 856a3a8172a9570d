"""The INS filter steps as CasADi expressions, compiled to C (see components.codegen).

The same mathematics as the numpy reference in components.ins (tests check that the
two agree to rounding), written once more in CasADi symbols so that one predict or
update costs microseconds instead of a few hundred numpy calls.
"""

from __future__ import annotations

import casadi as ca

from .codegen import CompiledFunction

__all__ = ["build_functions"]

N, NX = 17, 23


def _skew(v: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def _exp(w: ca.SX) -> ca.SX:
    th2 = ca.dot(w, w)
    th = ca.sqrt(th2 + 1e-300)
    k = _skew(w)
    small = th2 < 1e-18
    a = ca.if_else(small, 1.0, ca.sin(th) / th)
    b = ca.if_else(small, 0.5, (1 - ca.cos(th)) / (th2 + 1e-300))
    return ca.SX.eye(3) + a * k + b * (k @ k)


def _unpack(xn: ca.SX) -> tuple[ca.SX, ...]:
    rot = ca.reshape(xn[6:15], 3, 3).T  # row-major storage
    return xn[0:3], xn[3:6], rot, xn[15:18], xn[18:21], xn[21], xn[22]


def _pack(pos: ca.SX, vel: ca.SX, rot: ca.SX, bg: ca.SX, ba: ca.SX, s: ca.SX, bz: ca.SX) -> ca.SX:
    return ca.vertcat(pos, vel, ca.reshape(rot.T, 9, 1), bg, ba, s, bz)


def _inject(xn: ca.SX, dx: ca.SX) -> ca.SX:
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


def _update(xn: ca.SX, pc: ca.SX, res: ca.SX, h: ca.SX, rm: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    s = h @ pc @ h.T + rm
    sinv = ca.inv(s)  # 1x1 or 3x3: explicit inverse is cheap and exact enough
    k = pc @ h.T @ sinv
    dx = k @ res
    ikh = ca.SX.eye(N) - k @ h
    p_new = ikh @ pc @ ikh.T + k @ rm @ k.T
    nis = res.T @ sinv @ res
    return _inject(xn, dx), p_new, nis


def build_functions(params) -> dict[str, CompiledFunction]:  # type: ignore[no-untyped-def]
    """Compile predict, DVL update and depth update for these filter parameters."""
    p = params
    xn = ca.SX.sym("xn", NX)
    pv = ca.SX.sym("P", N * N)
    pc = ca.reshape(pv, N, N).T  # row-major
    # -- predict ---------------------------------------------------------------------------
    u = ca.SX.sym("u", 8)  # omega (3), force (3), dt, g
    pos, vel, rot, bg, ba, s, bz = _unpack(xn)
    w = u[0:3] - bg
    f = u[3:6] - ba
    dt, g = u[6], u[7]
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
    fm[9:12, 9:12] = -ca.SX.eye(3) / p.gyro_bias_tau
    fm[12:15, 12:15] = -ca.SX.eye(3) / p.accel_bias_tau
    fdt = fm * dt
    phi = ca.SX.eye(N) + fdt + 0.5 * fdt @ fdt
    q = ca.vertcat(
        ca.SX.zeros(3),
        ca.SX.ones(3) * p.accel_noise**2,
        ca.SX.ones(3) * p.gyro_noise**2,
        ca.SX.ones(3) * 2 * p.gyro_bias_sigma**2 / p.gyro_bias_tau,
        ca.SX.ones(3) * 2 * p.accel_bias_sigma**2 / p.accel_bias_tau,
        ca.SX.zeros(2),
    )
    p_n = phi @ pc @ phi.T + ca.diag(q * dt)
    p_n = 0.5 * (p_n + p_n.T)
    predict = ca.Function(
        "ins_predict", [xn, pv, u], [_pack(pos_n, vel_n, rot_n, bg, ba, s, bz), ca.reshape(p_n.T, N * N, 1)]
    )
    # -- DVL update --------------------------------------------------------------------------
    y = ca.SX.sym("y", 3)
    vb = rot.T @ vel
    k = 1.0 + s
    h = ca.SX.zeros(3, N)
    h[:, 3:6] = k * rot.T
    h[:, 6:9] = k * _skew(vb)
    h[:, 15] = vb
    import math

    ang = math.radians(p.dvl_beam_angle_deg)
    sxy = p.dvl_beam_noise / (math.sqrt(2.0) * math.sin(ang))
    sz = p.dvl_beam_noise / (2.0 * math.cos(ang))
    rm = ca.diag(ca.vertcat(sxy**2, sxy**2, sz**2))
    x_d, p_d, nis = _update(xn, pc, y - k * vb, h, rm)
    dvl = ca.Function("ins_dvl", [xn, pv, y], [x_d, ca.reshape(p_d.T, N * N, 1), nis])
    # -- depth update ------------------------------------------------------------------------
    zm = ca.SX.sym("z", 2)  # measured depth, variance
    hz = ca.SX.zeros(1, N)
    hz[0, 2] = 1.0
    hz[0, 16] = 1.0
    x_z, p_z, _ = _update(xn, pc, zm[0] - (pos[2] + bz), hz, zm[1])
    depth = ca.Function("ins_depth", [xn, pv, zm], [x_z, ca.reshape(p_z.T, N * N, 1)])
    # -- one whole step: predict, the DVL update if ``valid``, the depth update -------------
    flag = ca.SX.sym("valid")
    x1, p1 = predict(xn, pv, u)
    x2, p2, nis2 = dvl(x1, p1, y)
    x2 = ca.if_else(flag, x2, x1)
    p2 = ca.if_else(flag, p2, p1)
    x3, p3 = depth(x2, p2, zm)
    step = ca.Function("ins_step", [xn, pv, u, y, flag, zm], [x3, p3, ca.if_else(flag, nis2, 0.0)])
    return {
        "predict": CompiledFunction(predict),
        "dvl": CompiledFunction(dvl),
        "depth": CompiledFunction(depth),
        "step": CompiledFunction(step),
    }
