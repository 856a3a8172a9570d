"""Build thrusters.fmu in C: the CasADi expressions of components.thrusters on the generic
FMI layer (fmus_src/common/casadi_fmu.py), with the contract of the Python FMU in
thrusters.py (its reference twin: ``--python`` builds that one instead).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import casadi as ca

from components.thrusters import _PARAM_NAMES, casadi_step, casadi_thrust
from fmus_src.common.casadi_fmu import Core, main
from fmus_src.common.geometry import N_THRUSTERS
from fmus_src.thrusters.thrusters import _NU, ThrustersFmu

_IDX = range(1, N_THRUSTERS + 1)


def core() -> Core:
    """The thrusters as CasADi expressions of the FMU's variables."""
    c = Core(
        "thrusters",
        ThrustersFmu.VARIABLES,
        n_states=N_THRUSTERS,
        step_size=ThrustersFmu.STEP_SIZE,
        description="Thrust setpoints in, thrust out (C, CasADi-generated)",
        errors=("a thruster direction is the zero vector",),
    )
    u, p = c.u, c.p
    sp = ca.vertcat(*(u[f"thrust_sp[{i}]"] for i in _IDX))
    nu = ca.vertcat(*(u[n] for n in _NU))
    prm = {k: p[k] for k in _PARAM_NAMES}
    pos = ca.vertcat(*(ca.horzcat(*(p[f"pos[{i}].{a}"] for a in "xyz")) for i in _IDX))
    dirs = ca.vertcat(*(ca.horzcat(*(p[f"dir[{i}].{a}"] for a in "xyz")) for i in _IDX))

    def outputs(n, thrust, power):
        y = {f"thrust[{i}]": thrust[i - 1] for i in _IDX}
        y.update({f"n[{i}]": n[i - 1] for i in _IDX})
        y["power"] = ca.sum1(power)
        return y

    # at initialization the rotors stand still (the Python FMU's thrust(n = 0, ...))
    n0 = ca.SX.zeros(N_THRUSTERS)
    _, _, _, matrix, ok = casadi_step(n0, sp, u["rho"], nu, 0.0, prm, pos, dirs)
    f0 = casadi_thrust(n0, u["rho"], matrix.T @ nu, prm)
    q0 = u["rho"] * n0 * n0 * prm["diameter"] ** 5 * prm["kq"]
    c.initial(n0, outputs(n0, f0, 2 * ca.pi * ca.fabs(n0) * q0 / prm["efficiency"]), error=1 - ok)
    n1, f1, pw1, _, ok = casadi_step(c.x, sp, u["rho"], nu, c.h, prm, pos, dirs)
    c.update(n1, outputs(n1, f1, pw1), error=1 - ok)
    return c


if __name__ == "__main__":
    main(core, __file__)
