"""The vehicle controller of the study (section 3): world-frame PID on x, y, z and yaw.

For each axis ``u = Kp e + Ki integral(e) - Kd d(measurement)/dt`` with the error
``e = setpoint - measurement`` (yaw error wrapped to (-pi, pi]), the derivative taken
on the measurement (no kick when the waypoint jumps), output limits, anti-windup by
conditional integration (the integrator does not grow while the output is saturated
in the direction of the error, and, per axis, only within an error band), and a
deadband: inside it, proportional and derivative action are off and the integrator is
held, so the output is constant.
The world-frame forces are rotated into the body frame with R(psi)^T, as in the
paper; heave is along z for a level vehicle. The known net buoyancy may be fed forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["PidAxis", "Pid", "VehicleController", "wrap_angle"]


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
        if not (self.anti_windup and saturated) and abs(e) <= a.integral_band:
            self.integral = float(np.clip(self.integral + e * dt, -a.integral_limit, a.integral_limit))
        return out


#: default gains for the 250 kg vehicle (mass + added mass ~ 310-410 kg, PHYSICS.md)
DEFAULT_AXES = {
    "x": PidAxis(kp=120.0, ki=4.0, kd=400.0, limit=300.0, deadband=0.02),
    "y": PidAxis(kp=120.0, ki=4.0, kd=400.0, limit=300.0, deadband=0.02),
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
