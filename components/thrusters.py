"""Eight thrusters.

Rotor dynamics, a density-scaled asymmetric thrust map with deadband and saturation,
the inflow (advance ratio) effect, and power draw. Thrust of one propeller
(Stonefish's fixed-pitch model, PHYSICS.md): ``T = rho n|n| D^4 Kt (1 - J/J0)`` with
``n`` in rev/s, advance ratio ``J = u_a / (|n| D)`` from the inflow speed ``u_a``
along the thruster axis, ``Kt = Kt_fwd`` for n > 0 and ``Kt_rev`` (about 75 % of it)
for n < 0. The rotor follows its command with a first-order lag (tau ~ 0.2 s),
integrated exactly for a command held over the step. The command is the speed that
gives the thrust setpoint in still water at the current density, so thrust scales with
density only through the map (a real ESC controls speed, not thrust). Setpoints inside
the deadband give zero speed; speeds are limited to ``n_max``.

Power: the shaft power 2 pi n Q with Q = rho n^2 D^5 Kq, divided by the motor and
driver efficiency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ThrusterParams", "Thrusters", "DEFAULT_GEOMETRY"]

_S45 = math.sqrt(0.5)
#: RexROV-like layout: 4 horizontal vectored at +-45/+-135 deg, 4 vertical (body frame
#: FRD, m; unit axes along which positive thrust pushes the vehicle).
DEFAULT_GEOMETRY: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((0.70, 0.30, 0.0), (_S45, -_S45, 0.0)),
    ((0.70, -0.30, 0.0), (_S45, _S45, 0.0)),
    ((-0.70, 0.30, 0.0), (_S45, _S45, 0.0)),
    ((-0.70, -0.30, 0.0), (_S45, -_S45, 0.0)),
    ((0.50, 0.30, -0.10), (0.0, 0.0, 1.0)),
    ((0.50, -0.30, -0.10), (0.0, 0.0, 1.0)),
    ((-0.50, 0.30, -0.10), (0.0, 0.0, 1.0)),
    ((-0.50, -0.30, -0.10), (0.0, 0.0, 1.0)),
)


@dataclass(frozen=True)
class ThrusterParams:
    """One thruster type (all 8 alike). SI units; speeds in rev/s."""

    diameter: float = 0.10
    kt_forward: float = 0.585
    kt_reverse: float = 0.439
    kq: float = 0.06
    j0: float = 1.0
    n_max: float = 50.0
    deadband: float = 1.0
    tau: float = 0.2
    efficiency: float = 0.6
    rho_cal: float = 1025.0


@dataclass
class Thrusters:
    """The eight thrusters' state and map."""

    params: ThrusterParams = field(default_factory=ThrusterParams)
    positions: NDArray[np.float64] = field(default_factory=lambda: np.array([g[0] for g in DEFAULT_GEOMETRY]))
    directions: NDArray[np.float64] = field(
        default_factory=lambda: np.array([g[1] for g in DEFAULT_GEOMETRY])
    )

    def __post_init__(self) -> None:
        p = self.params
        if not (p.diameter > 0 and p.n_max > 0 and p.tau >= 0 and p.kt_forward > 0 and p.kt_reverse > 0):
            raise ValueError("thruster diameter, n_max, kt_* must be positive and tau >= 0")
        self.positions = np.asarray(self.positions, dtype=float).reshape(-1, 3)
        self.directions = np.asarray(self.directions, dtype=float).reshape(-1, 3)
        self._raw_directions = self.directions.copy()
        norms = np.linalg.norm(self.directions, axis=1)
        if np.any(norms == 0):
            raise ValueError("a thruster direction is the zero vector")
        self.directions = self.directions / norms[:, None]
        self.n = np.zeros(len(self.positions))
        # the configuration matrix B (6 x N): wrench = B @ thrust, inflow = B.T @ nu
        self.matrix = np.vstack([self.directions.T, np.cross(self.positions, self.directions).T])
        self._params = np.array([getattr(p, k) for k in _PARAM_NAMES])

    def max_thrust(self, rho: float) -> tuple[float, float]:
        """Largest forward and reverse still-water thrust at density ``rho`` (N)."""
        p = self.params
        base = rho * p.n_max**2 * p.diameter**4
        return base * p.kt_forward, base * p.kt_reverse

    def command_speed(self, setpoint: NDArray[np.float64], rho: float) -> NDArray[np.float64]:
        """Rotor speed (rev/s) that gives ``setpoint`` (N) in still water at ``rho``."""
        p = self.params
        d4 = rho * p.diameter**4
        kt = np.where(setpoint >= 0, p.kt_forward, p.kt_reverse)
        n = np.sign(setpoint) * np.sqrt(np.abs(setpoint) / (kt * d4))
        n[np.abs(setpoint) < p.deadband] = 0.0
        return np.clip(n, -p.n_max, p.n_max)

    def inflow(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Inflow speed along each thruster axis (m/s) from the body velocity ``nu``."""
        # (v + w x r) . d = v . d + w . (r x d)
        return self.matrix.T @ nu

    def thrust(self, n: NDArray[np.float64], rho: float, u_a: NDArray[np.float64]) -> NDArray[np.float64]:
        """Thrust (N) of rotors at speeds ``n`` with inflow ``u_a``."""
        p = self.params
        kt = np.where(n >= 0, p.kt_forward, p.kt_reverse)
        an = np.abs(n)
        j = u_a * np.sign(n) / (np.maximum(an, 1e-9) * p.diameter)  # 0 where the rotor stands still
        factor = np.clip(1.0 - j / p.j0, 0.0, 1.5)
        return rho * n * an * p.diameter**4 * kt * factor

    def power(self, n: NDArray[np.float64], rho: float) -> NDArray[np.float64]:
        """Electrical power draw (W) of each thruster."""
        p = self.params
        q = rho * n * n * p.diameter**5 * p.kq
        return 2 * math.pi * np.abs(n) * q / p.efficiency

    def step(
        self, setpoint: NDArray[np.float64], rho: float, nu: NDArray[np.float64], dt: float
    ) -> dict[str, NDArray[np.float64]]:
        """Advance the rotors by ``dt`` s toward ``setpoint`` (N); return thrust, speed, power.

        Evaluates :func:`casadi_step` (the expressions of the C FMU; the same mathematics as
        :meth:`step_reference`).
        """
        if len(self.positions) != 8:
            raise ValueError("the CasADi thruster step is built for 8 thrusters; use step_reference")
        n, f, pw = _step_function()(
            self.n, setpoint, rho, nu, dt, self._params, self.positions, self._raw_directions
        )
        self.n = np.asarray(n, dtype=float).ravel()
        return {
            "thrust": np.asarray(f, dtype=float).ravel(),
            "n": self.n.copy(),
            "power": np.asarray(pw, dtype=float).ravel(),
        }

    def step_reference(
        self, setpoint: NDArray[np.float64], rho: float, nu: NDArray[np.float64], dt: float
    ) -> dict[str, NDArray[np.float64]]:
        """Do :meth:`step` in numpy: the readable reference the compiled version is tested against."""
        cmd = self.command_speed(np.asarray(setpoint, dtype=float), rho)
        a = math.exp(-dt / self.params.tau) if self.params.tau > 0 else 0.0
        self.n = cmd + (self.n - cmd) * a
        f = self.thrust(self.n, rho, self.inflow(np.asarray(nu, dtype=float)))
        return {"thrust": f, "n": self.n.copy(), "power": self.power(self.n, rho)}

    def wrench(self, thrust: NDArray[np.float64]) -> NDArray[np.float64]:
        """Body-frame force and moment [X, Y, Z, K, M, N] of the given thrusts."""
        return self.matrix @ thrust


_PARAM_NAMES = ("diameter", "kt_forward", "kt_reverse", "kq", "j0", "n_max", "deadband", "tau", "efficiency")


def casadi_thrust(n: Any, rho: Any, u_a: Any, p: dict[str, Any]) -> Any:
    """:meth:`Thrusters.thrust` in CasADi symbols (``p`` maps parameter names to symbols or numbers)."""
    import casadi as ca

    an = ca.fabs(n)
    kt = ca.if_else(n >= 0, p["kt_forward"], p["kt_reverse"])
    j = u_a * ca.sign(n) / (ca.fmax(an, 1e-9) * p["diameter"])
    factor = ca.fmin(ca.fmax(1.0 - j / p["j0"], 0.0), 1.5)
    return rho * n * an * p["diameter"] ** 4 * kt * factor


def casadi_step(
    n: Any, setpoint: Any, rho: Any, nu: Any, dt: Any, p: dict[str, Any], pos: Any, dirs: Any
) -> Any:
    """:meth:`Thrusters.step_reference` in CasADi symbols: returns (speed, thrust, power, B, ok).

    ``pos`` and ``dirs`` are N x 3 (the directions need not be unit vectors: they are
    normalized here, as :class:`Thrusters` does); ``ok`` is 0 when a direction is the zero
    vector. The same expressions are the thrusters C FMU (fmus_src/thrusters/build.py) and,
    evaluated by CasADi, :meth:`Thrusters.step`.
    """
    import casadi as ca

    norms = ca.sqrt(dirs[:, 0] ** 2 + dirs[:, 1] ** 2 + dirs[:, 2] ** 2)
    ok = 1
    for k in range(dirs.shape[0]):
        ok = ca.logic_and(ok, norms[k] > 0)
    d = ca.horzcat(dirs[:, 0] / norms, dirs[:, 1] / norms, dirs[:, 2] / norms)
    moment = ca.horzcat(
        pos[:, 1] * d[:, 2] - pos[:, 2] * d[:, 1],
        pos[:, 2] * d[:, 0] - pos[:, 0] * d[:, 2],
        pos[:, 0] * d[:, 1] - pos[:, 1] * d[:, 0],
    )
    matrix = ca.vertcat(d.T, moment.T)  # B (6 x N): wrench = B thrust, inflow = B^T nu
    d4 = rho * p["diameter"] ** 4
    kt_sp = ca.if_else(setpoint >= 0, p["kt_forward"], p["kt_reverse"])
    cmd = ca.sign(setpoint) * ca.sqrt(ca.fabs(setpoint) / (kt_sp * d4))
    cmd = ca.if_else(ca.fabs(setpoint) < p["deadband"], 0.0, cmd)
    cmd = ca.fmin(ca.fmax(cmd, -p["n_max"]), p["n_max"])
    decay = ca.if_else(p["tau"] > 0, ca.exp(-dt / p["tau"]), 0.0)
    n_new = cmd + (n - cmd) * decay
    thrust = casadi_thrust(n_new, rho, matrix.T @ nu, p)
    q = rho * n_new * n_new * p["diameter"] ** 5 * p["kq"]
    power = 2 * math.pi * ca.fabs(n_new) * q / p["efficiency"]
    return n_new, thrust, power, matrix, ok


_STEP: Any = None


def _step_function() -> Any:
    """Return :func:`casadi_step` as one CasADi function (built once, evaluated by CasADi)."""
    global _STEP
    if _STEP is None:
        import casadi as ca

        n, sp = ca.SX.sym("n", 8), ca.SX.sym("sp", 8)
        rho, nu, dt = ca.SX.sym("rho"), ca.SX.sym("nu", 6), ca.SX.sym("dt")
        prm = ca.SX.sym("p", len(_PARAM_NAMES))
        pos, dirs = ca.SX.sym("pos", 8, 3), ca.SX.sym("dir", 8, 3)
        p = {k: prm[i] for i, k in enumerate(_PARAM_NAMES)}
        n_new, thrust, power, _, _ = casadi_step(n, sp, rho, nu, dt, p, pos, dirs)
        _STEP = ca.Function("thruster_step", [n, sp, rho, nu, dt, prm, pos, dirs], [n_new, thrust, power])
    return _STEP
