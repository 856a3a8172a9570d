"""Fossen 6-DOF vehicle dynamics with depth-dependent buoyancy, density and currents.

    (M_RB + M_A) nu_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau + M_A nu_c_dot

with nu_r = nu - nu_c (the current, constant in NED over a step, seen in the body
frame), added mass and quadratic damping scaled with rho/rho_ref, restoring forces from
the buoyancy B and the centres r_B, r_G given by the compression model, and tau the
thruster wrench (from the thruster geometry) plus the arm's reaction wrench.

State: eta = (x, y, z, phi, theta, psi) in NED with ZYX Euler angles; nu = (u, v, w,
p, q, r) in the body frame FRD, about the body origin. The right-hand side is a CasADi
SX function, integrated with classic RK4 at a fixed internal step; the same expressions
are compiled into the hydrodynamics C FMU (fmus_src/hydrodynamics/build.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import NDArray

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
    #: the seabed (soft deep-sea sediment, Kelvin-Voigt in compression only): stiffness N/m,
    #: damping N.s/m (damping ratio ~0.5 for the vehicle's heave inertia), Coulomb friction
    #: (regularized below ``seabed_slip`` m/s), and the hull's lowest point below the body
    #: origin (m, body z), where the sediment pushes
    seabed_stiffness: float = 2.0e4
    seabed_damping: float = 2.9e3
    seabed_friction: float = 0.5
    seabed_slip: float = 0.01
    keel: float = 0.45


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


#: the CasADi functions' parameters: inertia (3), added mass, linear and quadratic
#: damping (6 each), rho_ref, and the seabed's stiffness, damping, friction, slip speed and keel
N_PARAMS = 27


def param_vector(params: HydroParams) -> list[float]:
    """Return the parameters in the order :func:`casadi_rhs` reads them."""
    return [
        *params.inertia_cg,
        *params.added_mass,
        *params.linear_damping,
        *params.quadratic_damping,
        params.rho_ref,
        params.seabed_stiffness,
        params.seabed_damping,
        params.seabed_friction,
        params.seabed_slip,
        params.keel,
    ]


def casadi_seabed(x: ca.SX, seafloor: ca.SX, prm: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Return the seabed's wrench on the vehicle (body frame, origin), its normal force and penetration.

    The sediment pushes at the keel (the hull's lowest point, ``keel`` below the origin):
    with penetration d = z_keel - seafloor > 0 the normal force is max(0, k d + c d'),
    upwards (Kelvin-Voigt, compression only: the sediment does not hold the hull down), and
    friction mu N opposes the keel's horizontal velocity (regularized Coulomb).
    """
    k, c, mu, slip, keel = prm[22], prm[23], prm[24], prm[25], prm[26]
    r = _rotation_sx(x[3], x[4], x[5])
    v1, v2 = x[6:9], x[9:12]
    r_keel = ca.vertcat(0, 0, keel)
    depth = x[2] + r[2, 2] * keel - seafloor
    v_keel = r @ (v1 + ca.cross(v2, r_keel))  # NED
    normal = ca.if_else(depth > 0, ca.fmax(0.0, k * depth + c * v_keel[2]), 0.0)
    speed = ca.sqrt(v_keel[0] ** 2 + v_keel[1] ** 2 + slip**2)
    f_ned = ca.vertcat(-mu * normal * v_keel[0] / speed, -mu * normal * v_keel[1] / speed, -normal)
    f_body = r.T @ f_ned
    return ca.vertcat(f_body, ca.cross(r_keel, f_body)), normal, ca.fmax(depth, 0.0)


def casadi_rhs(x: ca.SX, u: ca.SX, prm: ca.SX) -> ca.SX:
    """Return the state derivative in CasADi symbols.

    ``x``: eta (6), nu (6); ``u``: tau (6, the total external wrench in the body frame),
    the current in NED (3), m, B, r_G (3), r_B (3), rho, g, the seafloor depth;
    ``prm``: :func:`param_vector`.
    The same expressions are the hydrodynamics C FMU and, evaluated by CasADi,
    :meth:`Hydrodynamics.step`.
    """
    tau, vc_ned, m, big_b = u[0:6], u[6:9], u[9], u[10]
    rg, rb, rho, g = u[11:14], u[14:17], u[17], u[18]
    s = rho / prm[21]
    ma = ca.diag(prm[3:9]) * s
    dl = prm[9:15]
    dq = prm[15:21] * s
    ig = ca.diag(prm[0:3])
    srg = _skew(rg)
    io = ig - m * (srg @ srg)  # inertia about the body origin
    mrb = ca.vertcat(ca.horzcat(m * ca.DM.eye(3), -m * srg), ca.horzcat(m * srg, io))
    minv = ca.inv(mrb + ma)
    phi, theta, psi = x[3], x[4], x[5]
    nu = x[6:12]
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
    seabed, _, _ = casadi_seabed(x, u[19], prm)
    rhs = tau + seabed - crb @ nu - ca_m @ nu_r - damp - geta + ma @ ca.vertcat(vc_dot, ca.SX.zeros(3))
    nu_dot = minv @ rhs
    tmat = ca.vertcat(
        ca.horzcat(1, sf * ca.tan(theta), cf * ca.tan(theta)),
        ca.horzcat(0, cf, -sf),
        ca.horzcat(0, sf / ct, cf / ct),
    )
    eta_dot = ca.vertcat(r @ v1, tmat @ v2)
    return ca.vertcat(eta_dot, nu_dot)


def casadi_rk4(x: ca.SX, u: ca.SX, prm: ca.SX, h: ca.SX) -> ca.SX:
    """One classic RK4 step of :func:`casadi_rhs` over ``h`` with the inputs held."""
    k1 = casadi_rhs(x, u, prm)
    k2 = casadi_rhs(x + h / 2 * k1, u, prm)
    k3 = casadi_rhs(x + h / 2 * k2, u, prm)
    k4 = casadi_rhs(x + h * k3, u, prm)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


_FUNCTIONS: dict[str, ca.Function] = {}


def _functions() -> dict[str, ca.Function]:
    """``rk4(x, u, p, h)`` and ``rhs(x, u, p)`` as CasADi functions (built once)."""
    if not _FUNCTIONS:
        x, u, prm, h = ca.SX.sym("x", 12), ca.SX.sym("u", 20), ca.SX.sym("p", N_PARAMS), ca.SX.sym("h")
        _FUNCTIONS["rk4"] = ca.Function("hydro_rk4", [x, u, prm, h], [casadi_rk4(x, u, prm, h)])
        _FUNCTIONS["rhs"] = ca.Function("hydro_rhs", [x, u, prm], [casadi_rhs(x, u, prm)])
        _, normal, depth = casadi_seabed(x, u[19], prm)
        _FUNCTIONS["seabed"] = ca.Function("hydro_seabed", [x, u, prm], [normal, depth])
    return _FUNCTIONS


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
        self.x = np.zeros(12)
        self.nu_dot = np.zeros(6)
        self._u = np.zeros(20)
        self._u[19] = math.inf  # no seabed unless given
        self._p = np.array(param_vector(p))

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
        seafloor: float = math.inf,
    ) -> None:
        """Advance ``dt`` seconds with the inputs held, in RK4 steps of at most ``integration_step``.

        ``seafloor`` is the seabed's depth (m; inf: none).
        """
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
        u[19] = seafloor
        f = _functions()
        h = dt / n
        x = self.x
        for _ in range(n):
            x = f["rk4"](x, u, self._p, h)
        self.x = np.asarray(x, dtype=float).ravel()
        self.nu_dot = np.asarray(f["rhs"](x, u, self._p), dtype=float).ravel()[6:12]

    def seabed(self) -> tuple[float, float]:
        """Return the seabed's normal force (N) and the keel's penetration (m) in the present state."""
        n, d = _functions()["seabed"](self.x, self._u, self._p)
        return float(n), float(d)

    @property
    def eta(self) -> NDArray[np.float64]:
        """Pose (x, y, z, phi, theta, psi)."""
        return self.x[:6]

    @property
    def nu(self) -> NDArray[np.float64]:
        """Body velocity (u, v, w, p, q, r)."""
        return self.x[6:]
