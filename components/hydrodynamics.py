"""Fossen 6-DOF vehicle dynamics with depth-dependent buoyancy, density and currents.

    (M_RB + M_A) nu_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau + M_A nu_c_dot

with nu_r = nu - nu_c (the current, constant in NED over a step, seen in the body
frame), added mass and quadratic damping scaled with rho/rho_ref, restoring forces from
the buoyancy B and the centres r_B, r_G given by the compression model, and tau the
thruster wrench (from the thruster geometry) plus the arm's reaction wrench.

State: eta = (x, y, z, phi, theta, psi) in NED with ZYX Euler angles; nu = (u, v, w,
p, q, r) in the body frame FRD, about the body origin. The right-hand side is a CasADi
SX function (evaluated by CasADi's virtual machine, so one RK4 step costs a few
microseconds), integrated with classic RK4 at a fixed internal step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .codegen import CompiledFunction
from .frames import rotation

__all__ = ["HydroParams", "Hydrodynamics", "rotation", "kinetic_energy"]


@dataclass(frozen=True)
class HydroParams:
    """Rigid-body inertia, added mass and damping (PHYSICS.md: RexROV/Girona 500 scaled to 250 kg)."""

    inertia_cg: tuple[float, float, float] = (23.5, 77.7, 80.8)
    added_mass: tuple[float, ...] = (60.0, 130.0, 160.0, 15.0, 25.0, 20.0)
    linear_damping: tuple[float, ...] = (40.0, 60.0, 80.0, 30.0, 40.0, 30.0)
    quadratic_damping: tuple[float, ...] = (120.0, 250.0, 300.0, 60.0, 80.0, 60.0)
    rho_ref: float = 1025.0
    integration_step: float = 0.05


def _skew(v: ca.SX) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def _rotation_sx(phi: ca.SX, theta: ca.SX, psi: ca.SX) -> ca.SX:
    cf, sf, ct, st, cp, sp = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta), ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st),
        ca.horzcat(sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf),
        ca.horzcat(-st, ct * sf, ct * cf),
    )


def _build(params: HydroParams, substeps: int) -> ca.Function:
    x = ca.SX.sym("x", 12)  # eta (6), nu (6)
    tau = ca.SX.sym("tau", 6)  # total external wrench in the body frame (thrusters + arm)
    vc_ned = ca.SX.sym("vc", 3)
    m = ca.SX.sym("m")
    big_b = ca.SX.sym("B")
    rg = ca.SX.sym("rg", 3)
    rb = ca.SX.sym("rb", 3)
    rho = ca.SX.sym("rho")
    g = ca.SX.sym("g")
    h = ca.SX.sym("h")
    s = rho / params.rho_ref
    ma = ca.diag(ca.DM(params.added_mass)) * s
    dl = ca.DM(params.linear_damping)
    dq = ca.DM(params.quadratic_damping) * s
    ig = ca.diag(ca.DM(params.inertia_cg))
    srg = _skew(rg)
    io = ig - m * (srg @ srg)  # inertia about the body origin
    mrb = ca.vertcat(ca.horzcat(m * ca.DM.eye(3), -m * srg), ca.horzcat(m * srg, io))
    minv = ca.inv(mrb + ma)

    def f(xx: ca.SX) -> ca.SX:
        phi, theta, psi = xx[3], xx[4], xx[5]
        nu = xx[6:12]
        v1, v2 = nu[0:3], nu[3:6]
        r = _rotation_sx(phi, theta, psi)
        vc = r.T @ vc_ned
        nu_r = ca.vertcat(v1 - vc, v2)
        vc_dot = -_skew(v2) @ vc  # a current fixed in NED, seen from a rotating body
        crb = ca.vertcat(
            ca.horzcat(m * _skew(v2), -m * _skew(v2) @ srg),
            ca.horzcat(m * srg @ _skew(v2), -_skew(io @ v2)),
        )
        a1 = ma[0:3, 0:3] @ nu_r[0:3]
        a2 = ma[3:6, 3:6] @ nu_r[3:6]
        ca_m = ca.vertcat(
            ca.horzcat(ca.SX.zeros(3, 3), -_skew(a1)),
            ca.horzcat(-_skew(a1), -_skew(a2)),
        )
        damp = (dl + dq * ca.fabs(nu_r)) * nu_r
        w = m * g
        st, ct, sf, cf = ca.sin(theta), ca.cos(theta), ca.sin(phi), ca.cos(phi)
        geta = ca.vertcat(
            (w - big_b) * st,
            -(w - big_b) * ct * sf,
            -(w - big_b) * ct * cf,
            -(rg[1] * w - rb[1] * big_b) * ct * cf + (rg[2] * w - rb[2] * big_b) * ct * sf,
            (rg[2] * w - rb[2] * big_b) * st + (rg[0] * w - rb[0] * big_b) * ct * cf,
            -(rg[0] * w - rb[0] * big_b) * ct * sf - (rg[1] * w - rb[1] * big_b) * st,
        )
        rhs = tau - crb @ nu - ca_m @ nu_r - damp - geta + ma @ ca.vertcat(vc_dot, ca.SX.zeros(3))
        nu_dot = minv @ rhs
        tmat = ca.vertcat(
            ca.horzcat(1, sf * ca.tan(theta), cf * ca.tan(theta)),
            ca.horzcat(0, cf, -sf),
            ca.horzcat(0, sf / ct, cf / ct),
        )
        eta_dot = ca.vertcat(r @ v1, tmat @ v2)
        return ca.vertcat(eta_dot, nu_dot)

    def rk4(xx: ca.SX, hh: ca.SX) -> ca.SX:
        k1 = f(xx)
        k2 = f(xx + hh / 2 * k1)
        k3 = f(xx + hh / 2 * k2)
        k4 = f(xx + hh * k3)
        return xx + hh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    # one call advances `substeps` RK4 steps of h: the Python-to-CasADi call overhead,
    # not the arithmetic, dominates a step of a model this small
    xn = x
    for _ in range(substeps):
        xn = rk4(xn, h)
    u = ca.vertcat(tau, vc_ned, m, big_b, rg, rb, rho, g, h)
    return ca.Function("rk4", [x, u], [ca.vertcat(xn, f(xn)[6:12])], ["x", "u"], ["y"])


def kinetic_energy(
    params: HydroParams, m: float, rg: NDArray[np.float64], rho: float, nu: NDArray[np.float64]
) -> float:
    """0.5 nu^T (M_RB + M_A) nu, J (for energy-dissipation checks)."""
    srg = np.array([[0, -rg[2], rg[1]], [rg[2], 0, -rg[0]], [-rg[1], rg[0], 0]])
    io = np.diag(params.inertia_cg) - m * srg @ srg
    mrb = np.block([[m * np.eye(3), -m * srg], [m * srg, io]])
    ma = np.diag(params.added_mass) * rho / params.rho_ref
    return 0.5 * float(nu @ (mrb + ma) @ nu)


@dataclass
class Hydrodynamics:
    """The vehicle's state and its integrator."""

    params: HydroParams = field(default_factory=HydroParams)

    def __post_init__(self) -> None:
        p = self.params
        if not p.integration_step > 0:
            raise ValueError("integration_step must be positive")
        if min(p.inertia_cg) <= 0 or min(p.added_mass) < 0:
            raise ValueError("inertia must be positive and added mass non-negative")
        self._functions: dict[int, CompiledFunction] = {}
        self.x = np.zeros(12)
        self.nu_dot = np.zeros(6)
        self._u = np.zeros(23)

    def _function(self, substeps: int) -> CompiledFunction:
        f = self._functions.get(substeps)
        if f is None:
            f = self._functions[substeps] = CompiledFunction(_build(self.params, substeps))
        return f

    def reset(self, eta: NDArray[np.float64], nu: NDArray[np.float64] | None = None) -> None:
        """Set the pose (and velocity) of the vehicle."""
        self.x[:6] = eta
        self.x[6:] = 0.0 if nu is None else nu

    def step(
        self,
        dt: float,
        tau: NDArray[np.float64],
        current_ned: NDArray[np.float64],
        m: float,
        b: float,
        rg: NDArray[np.float64],
        rb: NDArray[np.float64],
        rho: float,
        g: float,
    ) -> None:
        """Advance ``dt`` seconds with the inputs held, in RK4 steps of at most ``integration_step``."""
        n = max(1, math.ceil(dt / self.params.integration_step - 1e-9))
        u = self._u
        u[0:6] = tau
        u[6:9] = current_ned
        u[9] = m
        u[10] = b
        u[11:14] = rg
        u[14:17] = rb
        u[17] = rho
        u[18] = g
        u[19] = dt / n
        (y,) = self._function(n)(self.x, u[:20])
        self.x = y[:12].copy()
        self.nu_dot = y[12:].copy()

    @property
    def eta(self) -> NDArray[np.float64]:
        """Pose (x, y, z, phi, theta, psi)."""
        return self.x[:6]

    @property
    def nu(self) -> NDArray[np.float64]:
        """Body velocity (u, v, w, p, q, r)."""
        return self.x[6:]
