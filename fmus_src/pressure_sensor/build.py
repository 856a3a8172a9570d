"""Build pressure_sensor.fmu in C: the quartz gauge of components.sensors as CasADi
expressions on the generic FMI layer (fmus_src/common/casadi_fmu.py), its noise drawn in C
from cosim's shared generator (components/noise.py), with the contract of the Python FMU in
pressure_sensor.py, its reference twin (``--python`` builds that one instead): the same
variables, and the same numbers from the same seed (tests/fmus/test_c_fmus.py).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import casadi as ca

from fmus_src.common.casadi_fmu import Core, main
from fmus_src.pressure_sensor.pressure_sensor import PressureSensorFmu

_YEAR = 365.25 * 86400


def _round_half_even(y):
    """Python's round(y) for |y| < 2**52: to the nearest integer, a tie to the even one."""
    r = ca.floor(y + 0.5)
    return ca.if_else(ca.logic_and(r - y == 0.5, ca.fmod(r, 2) != 0), r - 1, r)


def _reading(c, offset, z, t):
    """components.sensors.PressureSensor.measure and in_range: the reading and whether it is valid."""
    u, p = c.u, c.p
    fs = p["full_scale"]
    drift = p["drift_per_year"] * fs * t / _YEAR
    x = u["p_abs"] + offset + drift + p["noise"] * fs * z
    q = p["resolution"] * fs
    x = ca.if_else(q > 0, _round_half_even(x / q) * q, x)
    return {
        "p_meas": ca.fmin(ca.fmax(x, 0.0), fs),
        "valid": ca.logic_and(u["p_abs"] >= 0.0, u["p_abs"] <= fs),
    }


def core() -> Core:
    """The pressure sensor as CasADi expressions of the FMU's variables; its noise from one stream."""
    c = Core(
        "pressure_sensor",
        PressureSensorFmu.VARIABLES,
        n_states=1,
        step_size=PressureSensorFmu.STEP_SIZE,
        description="Quartz pressure gauge: accuracy class, resolution, noise and drift "
        "(C, CasADi-generated)",
    )
    p = c.p
    # at initialization the offset (uniform within the accuracy class) and the first reading's
    # noise; a step, one normal
    w0, w = c.noise("un", "n")
    lo, hi = -p["accuracy"], p["accuracy"]
    offset = (lo + (hi - lo) * w0[0]) * p["full_scale"]
    c.initial(offset, _reading(c, offset, w0[1], 0.0))
    c.update(c.x[0], _reading(c, c.x[0], w[0], c.t + c.h))
    return c


if __name__ == "__main__":
    main(core, __file__)
