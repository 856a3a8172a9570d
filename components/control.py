"""The vehicle controller of the study (section 3): world-frame PID on x, y, z and yaw.

For each axis ``u = Kp e + Ki integral(e) - Kd d(measurement)/dt`` with the error
``e = setpoint - measurement`` (yaw error wrapped to (-pi, pi]), the derivative taken
on the measurement (no kick when the waypoint jumps), output limits, anti-windup by
conditional integration (the integrator does not grow while the output is saturated
in the direction of the error, and, per axis, only within an error band; a stalled axis
unwinds, integrating an error of the other sign than its own, so a value held from before
cannot keep the vehicle still off its setpoint), and a
deadband: inside it, proportional and derivative action are off and the integrator is
held, so the output is constant.
The world-frame forces are rotated into the body frame with R(psi)^T, as in the
paper; heave is along z for a level vehicle. The known net buoyancy may be fed forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["PidAxis", "Pid", "VehicleController", "wrap_angle"]


#: below this rate of the measurement (m/s, rad/s) an axis is stalled: its integral may unwind
#: outside the integral band (see :meth:`Pid.step`)
STALL_RATE = 0.005


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2 * math.pi)
    if w <= 0:
        w += 2 * math.pi
    return w - math.pi


@dataclass(frozen=True)
class PidAxis:
    """Gains and limits of one axis (SI: N per m, N.m per rad, ...)."""

    kp: float
    ki: float
    kd: float
    limit: float
    deadband: float = 0.0
    integral_limit: float = math.inf
    #: integral separation: the integrator runs only while |error| is within this band, so
    #: a moving setpoint (a ramp the PD lags behind) does not wind it up
    integral_band: float = math.inf


@dataclass
class Pid:
    """A discrete PID with derivative on measurement, anti-windup and deadband."""

    axis: PidAxis
    anti_windup: bool = True
    angular: bool = False
    integral: float = 0.0
    previous: float | None = None

    def step(self, setpoint: float, measurement: float, dt: float) -> float:
        """Return the output after a step of ``dt`` s."""
        a = self.axis
        e = setpoint - measurement
        if self.angular:
            e = wrap_angle(e)
        if self.previous is None:
            rate = 0.0
        else:
            dm = measurement - self.previous
            rate = (wrap_angle(dm) if self.angular else dm) / dt
        self.previous = measurement
        if abs(e) <= a.deadband:
            return float(np.clip(a.ki * self.integral, -a.limit, a.limit))
        unclamped = a.kp * e + a.ki * self.integral - a.kd * rate
        out = float(np.clip(unclamped, -a.limit, a.limit))
        saturated = out != unclamped and (unclamped > 0) == (e > 0)
        # a stalled axis unwinds an integral held from before: frozen outside the band, it
        # could hold the vehicle still off its setpoint for good, its push and the proportional
        # pull balanced against a current just outside the band (recovery seed 20: 0.55 m off
        # in sway for 300 s). Only when stalled: while the vehicle moves (a ramp it lags, a
        # descent), the band keeps the integral (in heave, the trim it has learned) as it was
        unwinding = e * self.integral < 0.0 and abs(rate) < STALL_RATE
        if (not (self.anti_windup and saturated) and abs(e) <= a.integral_band) or unwinding:
            self.integral = float(np.clip(self.integral + e * dt, -a.integral_limit, a.integral_limit))
        return out


#: default gains for the 250 kg vehicle (mass + added mass ~ 310-410 kg, PHYSICS.md)
DEFAULT_AXES = {
    # the horizontal integrators run within 0.5 m only: a moving carrot waypoint (survey,
    # transit) keeps the error at its lead, which an integrator would wind up into speed
    "x": PidAxis(kp=120.0, ki=4.0, kd=400.0, limit=300.0, deadband=0.02, integral_band=0.5),
    "y": PidAxis(kp=120.0, ki=4.0, kd=400.0, limit=300.0, deadband=0.02, integral_band=0.5),
    "z": PidAxis(kp=200.0, ki=8.0, kd=500.0, limit=400.0, deadband=0.02, integral_band=0.25),
    "psi": PidAxis(kp=80.0, ki=2.0, kd=120.0, limit=120.0, deadband=math.radians(0.2)),
}


@dataclass
class VehicleController:
    """World-frame PID on (x, y, z, psi) producing the body-frame wrench (X, Y, Z, N)."""

    axes: dict[str, PidAxis] = field(default_factory=lambda: dict(DEFAULT_AXES))
    anti_windup: bool = True

    def __post_init__(self) -> None:
        self.pid = {k: Pid(a, self.anti_windup, angular=(k == "psi")) for k, a in self.axes.items()}

    def step(
        self,
        waypoint: NDArray[np.float64],
        pose: NDArray[np.float64],
        dt: float,
        feed_forward_z: float = 0.0,
        free_xy: bool = False,
        free_z: bool = False,
    ) -> NDArray[np.float64]:
        """Wrench [X, Y, Z, K, M, N] (body frame) toward ``waypoint`` (x, y, z, psi) from ``pose``.

        ``free_xy`` / ``free_z`` release the horizontal / vertical axes (no force, the PID
        reset so it takes over without a kick), as in a free-fall descent on the weight.
        """
        fx = self._axis("x", waypoint[0], pose[0], dt, free_xy)
        fy = self._axis("y", waypoint[1], pose[1], dt, free_xy)
        fz = self._axis("z", waypoint[2], pose[2], dt, free_z) + (0.0 if free_z else feed_forward_z)
        mz = self.pid["psi"].step(waypoint[3], pose[3], dt)
        c, s = math.cos(pose[3]), math.sin(pose[3])
        return np.array([c * fx + s * fy, -s * fx + c * fy, fz, 0.0, 0.0, mz])  # R(psi)^T F_w

    def _axis(self, name: str, setpoint: float, measurement: float, dt: float, free: bool) -> float:
        pid = self.pid[name]
        if free:
            pid.integral, pid.previous = 0.0, None
            return 0.0
        return pid.step(setpoint, measurement, dt)


def casadi_wrap(a: Any) -> Any:
    """:func:`wrap_angle` in CasADi symbols."""
    import casadi as ca

    w = ca.fmod(a + math.pi, 2 * math.pi)
    w = ca.if_else(w <= 0, w + 2 * math.pi, w)
    return w - math.pi


def casadi_pid(
    state: Any,
    setpoint: Any,
    measurement: Any,
    dt: Any,
    gains: dict[str, Any],
    anti_windup: Any,
    angular: bool,
) -> tuple[Any, Any]:
    """:meth:`Pid.step` in CasADi symbols (without an integral limit).

    ``state`` is (integral, previous measurement, 1 if there is one); ``gains`` maps
    kp, ki, kd, limit, deadband, integral_band to symbols or numbers. Returns the output
    and the new state. The vehicle controller C FMU is built from these expressions.
    """
    import casadi as ca

    integral, previous, has_previous = state[0], state[1], state[2]
    e = setpoint - measurement
    dm = measurement - previous
    if angular:
        e = casadi_wrap(e)
        dm = casadi_wrap(dm)
    rate = ca.if_else(has_previous, dm / dt, 0.0)
    lim = gains["limit"]
    held = ca.fmin(ca.fmax(gains["ki"] * integral, -lim), lim)
    unclamped = gains["kp"] * e + gains["ki"] * integral - gains["kd"] * rate
    out = ca.fmin(ca.fmax(unclamped, -lim), lim)
    saturated = ca.logic_and(out != unclamped, (unclamped > 0) == (e > 0))
    in_band = ca.fabs(e) <= gains["integral_band"]
    grow = ca.logic_or(
        ca.logic_and(ca.logic_not(ca.logic_and(anti_windup, saturated)), in_band),
        # a stalled axis unwinds an integral held from before (see Pid.step)
        ca.logic_and(e * integral < 0, ca.fabs(rate) < STALL_RATE),
    )
    inside = ca.fabs(e) <= gains["deadband"]
    new_integral = ca.if_else(inside, integral, ca.if_else(grow, integral + e * dt, integral))
    return ca.if_else(inside, held, out), ca.vertcat(new_integral, measurement, 1.0)


def casadi_controller(
    state: Any,
    waypoint: Any,
    pose: Any,
    dt: Any,
    gains: dict[str, dict[str, Any]],
    anti_windup: Any,
    feed_forward_z: Any,
    free_xy: Any,
    free_z: Any,
) -> tuple[Any, Any]:
    """:meth:`VehicleController.step` in CasADi symbols: (wrench (6), new state (12)).

    ``state`` holds the (integral, previous, has previous) of x, y, z and psi in turn.
    """
    import casadi as ca

    outs, states = [], []
    for k, (name, free) in enumerate((("x", free_xy), ("y", free_xy), ("z", free_z), ("psi", None))):
        out, new = casadi_pid(
            state[3 * k : 3 * k + 3], waypoint[k], pose[k], dt, gains[name], anti_windup, name == "psi"
        )
        if free is not None:  # a released axis: no force, the PID reset
            out = ca.if_else(free, 0.0, out)
            new = ca.if_else(free, ca.vertcat(0.0, 0.0, 0.0), new)
        outs.append(out)
        states.append(new)
    fx, fy, fz, mz = outs
    fz = fz + ca.if_else(free_z, 0.0, feed_forward_z)
    c, s = ca.cos(pose[3]), ca.sin(pose[3])
    wrench = ca.vertcat(c * fx + s * fy, -s * fx + c * fy, fz, 0.0, 0.0, mz)
    return wrench, ca.vertcat(*states)
