"""Build vehicle_controller.fmu in C: the CasADi expressions of components.control (the
study's world-frame PID) on the generic FMI layer (fmus_src/common/casadi_fmu.py), with the
contract of the Python FMU in vehicle_controller.py (its reference twin: ``--python``).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import casadi as ca

from components.control import casadi_controller
from fmus_src.common.casadi_fmu import Core, main
from fmus_src.vehicle_controller.vehicle_controller import _AX, VehicleControllerFmu

_TAU = ("X", "Y", "Z", "K", "M", "N")


def core() -> Core:
    """The controller as CasADi expressions of the FMU's variables."""
    c = Core(
        "vehicle_controller",
        VehicleControllerFmu.VARIABLES,
        n_states=12,
        step_size=VehicleControllerFmu.STEP_SIZE,
        description="Waypoint and navigation estimate in, body-frame wrench out (C, CasADi-generated)",
    )
    u, p = c.u, c.p
    gains = {
        ax: {k: p[f"{k}.{ax}"] for k in ("kp", "ki", "kd", "limit", "deadband", "integral_band")}
        for ax, _, _ in _AX
    }
    wp = ca.vertcat(*(u[f"wp.{a}"] for a, _, _ in _AX))
    pose = ca.vertcat(*(u[f"eta_hat.{a}"] for a, _, _ in _AX))
    c.initial(ca.SX.zeros(12), {f"tau.{n}": 0.0 for n in _TAU})
    wrench, x1 = casadi_controller(
        c.x, wp, pose, c.h, gains, p["anti_windup"], u["ff.Z"], u["free_xy"], u["free_z"]
    )
    c.update(x1, {f"tau.{n}": wrench[k] for k, n in enumerate(_TAU)})
    return c


if __name__ == "__main__":
    main(core, __file__)
