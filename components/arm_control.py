"""Manipulator control of the study (section 3.1).

Geometric IK (eqs. 1-3), a quintic joint trajectory and the acceleration-level
feed-forward law (eq. 4).

The arm base frame is parallel to the vehicle body frame (FRD: x forward, y starboard,
z down) at the base's mounting point; the vehicle-frame target is shifted into it. With
shoulder yaw theta1, shoulder pitch theta2 and elbow theta3 the forward kinematics are

    r = l1 cos(theta2) + l2 cos(theta2 + theta3),   x = r cos(theta1),   y = r sin(theta1),
    z = l1 sin(theta2) + l2 sin(theta2 + theta3),

which equations 1-3 invert on the branch theta3 = -acos(...) (the paper's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["ArmGeometry", "ik", "fk", "Quintic", "ArmController"]


#: the stowed, braked configuration (rad): folded under the hull
STOW: tuple[float, float, float] = (0.0, -1.2, -2.6)


@dataclass(frozen=True)
class ArmGeometry:
    """Link lengths (m), joint limits (rad) and the base position in the body frame (m)."""

    l1: float = 0.50
    l2: float = 0.40
    q_min: tuple[float, float, float] = (-math.pi, -math.pi / 2, -math.radians(170))
    q_max: tuple[float, float, float] = (math.pi, math.pi / 2 + 0.6, 0.0)
    base: tuple[float, float, float] = (0.45, 0.0, 0.30)
    #: the end effector (suction cup face) sits ``tool`` m from the wrist, at right angles
    #: to the forearm (towards +z, down, when the forearm is level); 0 puts it at the wrist
    tool: float = 0.0


def ik(target: NDArray[np.float64], g: ArmGeometry) -> tuple[NDArray[np.float64], bool]:
    """Joint angles for ``target`` (arm base frame), and whether it is reachable within limits.

    Unreachable targets return the nearest stretched configuration and False (never NaN).
    """
    x, y, z = (float(v) for v in target)
    # a tool at right angles to the forearm is a longer forearm turned by delta (the norms as
    # sqrt of the sum of squares, which C computes alike: math.hypot rounds otherwise)
    l2 = math.sqrt(g.l2 * g.l2 + g.tool * g.tool)
    delta = math.atan2(g.tool, g.l2)
    c3 = (x * x + y * y + z * z - g.l1**2 - l2**2) / (2 * g.l1 * l2)
    reachable = -1.0 <= c3 <= 1.0
    t3 = -math.acos(min(1.0, max(-1.0, c3)))  # eq. 2
    t1 = math.atan2(y, x)  # eq. 1
    t2 = math.atan2(z, math.sqrt(x * x + y * y)) - math.atan2(
        l2 * math.sin(t3), g.l1 + l2 * math.cos(t3)
    )  # eq. 3
    q = np.array([t1, t2, t3 - delta])
    within = all(lo - 1e-12 <= v <= hi + 1e-12 for v, lo, hi in zip(q, g.q_min, g.q_max, strict=True))
    return q, bool(reachable and within)


def fk(q: NDArray[np.float64], g: ArmGeometry) -> NDArray[np.float64]:
    """End-effector position in the arm base frame."""
    t1, t2, t3 = (float(v) for v in q)
    f = t2 + t3  # forearm pitch; the tool is at right angles to it
    r = g.l1 * math.cos(t2) + g.l2 * math.cos(f) - g.tool * math.sin(f)
    z = g.l1 * math.sin(t2) + g.l2 * math.sin(f) + g.tool * math.cos(f)
    return np.array([r * math.cos(t1), r * math.sin(t1), z])


@dataclass
class Quintic:
    """A rest-to-rest quintic from q0 to q1 over ``duration`` s: position, velocity, acceleration."""

    q0: NDArray[np.float64]
    q1: NDArray[np.float64]
    duration: float

    def at(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(q, qd, qdd) at ``t`` seconds from the start (held at the end)."""
        if self.duration <= 0:
            return self.q1.copy(), np.zeros(3), np.zeros(3)
        s = min(max(t / self.duration, 0.0), 1.0)
        d = self.q1 - self.q0
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        v = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.duration
        a = (60 * s - 180 * s**2 + 120 * s**3) / self.duration**2
        if t >= self.duration:
            v, a = 0.0, 0.0
        return self.q0 + d * p, d * v, d * a


@dataclass
class ArmController:
    """IK, quintic planning and eq. 4, integrated to joint velocity and position setpoints."""

    geometry: ArmGeometry = field(default_factory=ArmGeometry)
    kp: tuple[float, float, float] = (16.0, 16.0, 16.0)
    kv: tuple[float, float, float] = (8.0, 8.0, 8.0)
    max_speed: float = 0.5
    min_duration: float = 1.0
    feed_forward: bool = True
    #: anti-windup of eq. 4: the setpoint leads the measured joint by at most this (rad),
    #: so a blocked arm (in contact, at a stop) does not integrate an ever larger push
    max_lead: float = 0.2
    #: what eq. 4's PD acts on: "setpoint" (the joint state it integrates; the arm's own
    #: servo closes the loop on the measurement, so the result is the same whatever order a
    #: master steps the controller and the arm in) or "measured" (the measured joint state:
    #: the loop then runs through the master and gains one step of delay under Jacobi)
    feedback: str = "setpoint"
    #: the brake: once the trajectory is over and the joints are within ``brake_tolerance``
    #: (rad, and rad/s) of the goal at rest, the setpoint is the goal itself and stops
    #: moving, so a parked or stowed arm comes to rest (and the physics can sleep) instead
    #: of eq. 4 integrating the last micro-radian of servo error for ever
    brake_tolerance: float = 1e-4

    def __post_init__(self) -> None:
        if self.feedback not in ("setpoint", "measured"):
            raise ValueError(f"feedback = {self.feedback!r}; use 'setpoint' or 'measured'")
        self.q_des = np.zeros(3)
        self.qd_des = np.zeros(3)
        self.trajectory: Quintic | None = None
        self.t_traj = 0.0
        self.target: NDArray[np.float64] | None = None
        self.reachable = True
        self.q_goal = np.zeros(3)

    def reset(self, q: NDArray[np.float64]) -> None:
        """Start from the measured configuration ``q``, at rest."""
        self.q_des = np.array(q, dtype=float)
        self.qd_des = np.zeros(3)
        self.trajectory = None
        self.q_goal = self.q_des.copy()

    def to_base(self, target_body: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return a body-frame point in the arm base frame."""
        return np.asarray(target_body, dtype=float) - np.array(self.geometry.base)

    def set_target(self, target_body: NDArray[np.float64]) -> bool:
        """Plan a move to ``target_body`` (vehicle frame); return whether it is reachable."""
        t = np.asarray(target_body, dtype=float)
        if self.target is not None and np.array_equal(t, self.target):
            return self.reachable
        self.target = t.copy()
        q, ok = ik(self.to_base(t), self.geometry)
        self.reachable = ok
        if not ok:
            return False
        self.plan(q)
        return True

    def plan(self, q_goal: NDArray[np.float64]) -> None:
        """Plan a quintic from the current setpoint to ``q_goal`` at the speed limit."""
        delta = float(np.max(np.abs(q_goal - self.q_des)))
        duration = max(self.min_duration, 1.875 * delta / self.max_speed)  # quintic peak speed 1.875 d/T
        self.trajectory = Quintic(self.q_des.copy(), np.array(q_goal, dtype=float), duration)
        self.t_traj = 0.0
        self.q_goal = np.array(q_goal, dtype=float)

    def step(self, q: NDArray[np.float64], qd: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        """Eq. 4 against the measured ``q``, ``qd``; integrate; return the commanded acceleration."""
        if self.done and self.braked(q, qd):
            self.q_des = self.q_goal.copy()
            self.qd_des = np.zeros(3)
            if self.trajectory is not None:
                self.t_traj = max(self.t_traj, self.trajectory.duration)
            return np.zeros(3)
        if self.trajectory is None:
            qt, qdt, qddt = self.q_goal, np.zeros(3), np.zeros(3)
        else:
            qt, qdt, qddt = self.trajectory.at(self.t_traj)  # the reference at the start of the step
            self.t_traj += dt
        ff = qddt if self.feed_forward else 0.0
        qf, qdf = (q, qd) if self.feedback == "measured" else (self.q_des, self.qd_des)
        qdd = ff + np.array(self.kv) * (qdt - qdf) + np.array(self.kp) * (qt - qf)  # eq. 4
        self.qd_des = self.qd_des + qdd * dt
        q_des = self.q_des + self.qd_des * dt
        g = self.geometry
        lo = np.maximum(np.asarray(q) - self.max_lead, g.q_min)
        hi = np.minimum(np.asarray(q) + self.max_lead, g.q_max)
        self.q_des = np.clip(q_des, lo, hi)
        clamped = self.q_des != q_des
        self.qd_des[clamped] = 0.0
        return qdd

    def braked(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> bool:
        """Whether the joints rest at the goal within the brake tolerance."""
        tol = self.brake_tolerance
        return bool(np.max(np.abs(self.q_goal - q)) < tol and np.max(np.abs(qd)) < tol)

    @property
    def done(self) -> bool:
        """The trajectory has ended."""
        return self.trajectory is None or self.t_traj >= self.trajectory.duration
