"""Build dvl.fmu in C: the Janus DVL of components.sensors as CasADi expressions on the
generic FMI layer (fmus_src/common/casadi_fmu.py), its noise drawn in C from cosim's shared
generator (components/noise.py), with the contract of the Python FMU in dvl.py, its
reference twin (``--python`` builds that one instead): the same variables, and the same
numbers from the same seed (tests/fmus/test_c_fmus.py).
"""

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import casadi as ca

from fmus_src.common.casadi_fmu import Core, main
from fmus_src.dvl.dvl import DvlFmu

_AZ = [math.radians(d) for d in (45.0, 135.0, 225.0, 315.0)]


def _measure(c, scale_error, n):
    """components.sensors.Dvl.measure_floats: velocity (body), altitude, bottom lock."""
    u, p = c.u, c.p
    a = p["beam_angle"] * (math.pi / 180.0)  # math.radians
    s, co = ca.sin(a), ca.cos(a)
    beams = [(s * math.cos(z), s * math.sin(z), co) for z in _AZ]
    pinv = [
        [math.cos(z) / (2 * s) for z in _AZ],
        [math.sin(z) / (2 * s) for z in _AZ],
        [0.25 / co for _ in _AZ],
    ]
    phi, theta, alt = u["eta.phi"], u["eta.theta"], u["altitude"]
    ct = ca.cos(theta)
    r0, r1, r2 = -ca.sin(theta), ct * ca.sin(phi), ct * ca.cos(phi)
    down = [b0 * r0 + b1 * r1 + b2 * r2 for b0, b1, b2 in beams]
    ranges = [alt / d for d in down]
    lowest = ca.fmin(ca.fmin(down[0], down[1]), ca.fmin(down[2], down[3]))
    nearest = ca.fmin(ca.fmin(ranges[0], ranges[1]), ca.fmin(ranges[2], ranges[3]))
    farthest = ca.fmax(ca.fmax(ranges[0], ranges[1]), ca.fmax(ranges[2], ranges[3]))
    valid = ca.logic_and(ca.logic_and(alt > 0, lowest > 1e-6),
                         ca.logic_and(nearest >= p["min_range"], farthest <= p["max_range"]))  # fmt: skip
    c_ratio = p["sound_speed_assumed"] / u["c"]
    bn = p["beam_noise"]
    vel_b = (u["nu.u"], u["nu.v"], u["nu.w"])
    vb = [b0 * vel_b[0] + b1 * vel_b[1] + b2 * vel_b[2] + bn * n[i] for i, (b0, b1, b2) in enumerate(beams)]
    k = c_ratio * (1.0 + scale_error)
    vel = [(q[0] * vb[0] + q[1] * vb[1] + q[2] * vb[2] + q[3] * vb[3]) * k for q in pinv]
    y = {f"v.{a}": ca.if_else(valid, vel[i], 0.0) for i, a in enumerate("xyz")}
    y["altitude_meas"] = ca.if_else(valid, alt * c_ratio, 0.0)
    y["valid"] = valid
    return y


def core() -> Core:
    """The DVL as CasADi expressions of the FMU's variables; its noise from one stream."""
    c = Core(
        "dvl",
        DvlFmu.VARIABLES,
        n_states=1,
        step_size=DvlFmu.STEP_SIZE,
        description="Bottom-track velocity and altitude, lock within range, sound-speed scale error "
        "(C, CasADi-generated)",
    )
    p = c.p
    # at initialization the scale-factor error (uniform within its bound) and the first
    # sample's four beams; a step, four normals (drawn locked or not)
    w0, w = c.noise("unnnn", "nnnn")
    lo, hi = -p["scale_accuracy"], p["scale_accuracy"]
    scale_error = lo + (hi - lo) * w0[0]
    c.initial(scale_error, _measure(c, scale_error, w0[1:5]))
    c.update(c.x[0], _measure(c, c.x[0], w))
    return c


if __name__ == "__main__":
    main(core, __file__)
