"""Build hydrodynamics.fmu in C: the CasADi expressions of components.hydrodynamics (Fossen
6-DOF, RK4 substeps) on the generic FMI layer (fmus_src/common/casadi_fmu.py), with the
contract of the Python FMU in hydrodynamics.py (its reference twin: ``--python`` builds it).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import casadi as ca

from components.hydrodynamics import casadi_rhs, casadi_rk4, casadi_seabed
from components.thrusters import casadi_step
from fmus_src.common.casadi_fmu import Core, main
from fmus_src.common.geometry import N_THRUSTERS
from fmus_src.hydrodynamics.hydrodynamics import _DOF, _ETA, _NU, _TAU, HydrodynamicsFmu

_IDX = range(1, N_THRUSTERS + 1)


def core() -> Core:
    """The vehicle dynamics as CasADi expressions of the FMU's variables."""
    c = Core(
        "hydrodynamics",
        HydrodynamicsFmu.VARIABLES,
        n_states=12,
        step_size=HydrodynamicsFmu.STEP_SIZE,
        description="Vehicle pose, velocity and acceleration from thrust, arm wrench, buoyancy and current"
        " (C, CasADi-generated)",
        substep="integration_step",
        errors=("a thruster direction is the zero vector", "the vehicle state became non-finite"),
    )
    u, p = c.u, c.p
    prm = ca.vertcat(
        *(p[f"inertia.{a}"] for a in "xyz"),
        *(p[f"added_mass.{d}"] for d in _DOF),
        *(p[f"damping_linear.{d}"] for d in _DOF),
        *(p[f"damping_quadratic.{d}"] for d in _DOF),
        p["rho_ref"],
        p["seabed_stiffness"],
        p["seabed_damping"],
        p["seabed_friction"],
        p["seabed_slip"],
        p["keel"],
    )
    pos = ca.vertcat(*(ca.horzcat(*(p[f"pos[{i}].{a}"] for a in "xyz")) for i in _IDX))
    dirs = ca.vertcat(*(ca.horzcat(*(p[f"dir[{i}].{a}"] for a in "xyz")) for i in _IDX))
    # the thruster geometry's configuration matrix B, as the thrusters model builds it
    zero = ca.SX.zeros(N_THRUSTERS)
    unit = {"diameter": 1.0, "kt_forward": 1.0, "kt_reverse": 1.0, "kq": 0.0, "j0": 1.0}
    unit.update({"n_max": 1.0, "deadband": 0.0, "tau": 1.0, "efficiency": 1.0})
    _, _, _, matrix, ok = casadi_step(zero, zero, 1.0, ca.SX.zeros(6), 0.0, unit, pos, dirs)
    thrust = ca.vertcat(*(u[f"thrust[{i}]"] for i in _IDX))
    tau = matrix @ thrust + ca.vertcat(*(u[f"tau_arm.{n}"] for n, _ in _TAU))
    uu = ca.vertcat(
        tau,
        u["current.n"],
        u["current.e"],
        u["current.d"],
        u["m"],
        u["B"],
        *(u[f"rG.{a}"] for a in "xyz"),
        *(u[f"rB.{a}"] for a in "xyz"),
        u["rho"],
        u["g"],
        u["seafloor_depth"],
    )

    def outputs(x, nudot):
        y = {f"eta.{n}": x[k] for k, (n, _) in enumerate(_ETA)}
        y.update({f"nu.{n}": x[6 + k] for k, (n, _) in enumerate(_NU)})
        y.update({f"nudot.{n}": nudot[k] for k, (n, _) in enumerate(_NU)})
        _, normal, depth = casadi_seabed(x, u["seafloor_depth"], prm)
        y.update({"seabed_force": normal, "seabed_penetration": depth, "seabed_contact": depth > 0})
        return y

    x0 = ca.vertcat(*(p[f"eta0.{n}"] for n, _ in _ETA), ca.SX.zeros(6))
    c.initial(x0, outputs(x0, ca.SX.zeros(6)), error=1 - ok)
    x1 = casadi_rk4(c.x, uu, prm, c.h)
    finite = 1
    for k in range(12):
        finite = ca.logic_and(finite, ca.fabs(x1[k]) < ca.inf)
    c.update(x1, outputs(x1, casadi_rhs(x1, uu, prm)[6:12]), error=ca.if_else(finite, 1 - ok, 2))
    return c


if __name__ == "__main__":
    main(core, __file__)
