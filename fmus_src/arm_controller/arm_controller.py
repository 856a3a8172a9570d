"""Arm controller FMU: IK (eqs. 1-3), quintic trajectory and acceleration feed-forward (eq. 4)."""

import numpy as np

from components.arm_control import STOW, ArmController, ArmGeometry
from fmus_src.common.runtime import ComponentFmu, Var

_G = ArmGeometry()
_J = (1, 2, 3)


class ArmControllerFmu(ComponentFmu):
    """Target in the vehicle frame and mode in; joint position and velocity setpoints out.

    mode: 0 hold the current setpoint, 1 move the end effector to the target, 2 stow.
    """

    STEP_SIZE = 0.1
    VARIABLES = (
        *(
            Var(f"target.{a}", "input", start=s, unit="m", description="end-effector target, vehicle frame")
            for a, s in zip("xyz", (0.6, 0.0, 0.7), strict=True)
        ),
        Var("mode", "input", type="Integer", start=2, description="0 hold, 1 target, 2 stow"),
        *(
            Var(f"q[{j}]", "input", start=STOW[j - 1], unit="rad", description="measured joint angle")
            for j in _J
        ),
        *(Var(f"qd[{j}]", "input", start=0.0, unit="rad/s", description="measured joint rate") for j in _J),
        *(Var(f"q_des[{j}]", "output", unit="rad", start=STOW[j - 1]) for j in _J),
        *(Var(f"qd_des[{j}]", "output", unit="rad/s", start=0.0) for j in _J),
        *(Var(f"qdd_cmd[{j}]", "output", unit="rad/s2", start=0.0, description="eq. 4") for j in _J),
        Var(
            "reachable",
            "output",
            type="Boolean",
            start=True,
            description="the target is inside the workspace",
        ),
        Var("done", "output", type="Boolean", start=True, description="the trajectory has ended"),
        Var(
            "t_des",
            "output",
            start=0.0,
            unit="s",
            description="the time q_des and qd_des hold for (the end of the last step): a timestamp, so "
            "the arm tracks them at the right time whatever order the master steps the two in",
        ),
        Var("l1", "parameter", start=_G.l1, unit="m", min=0.01),
        Var("l2", "parameter", start=_G.l2, unit="m", min=0.01),
        Var("tool", "parameter", start=_G.tool, unit="m", min=0.0, description="cup face from the wrist"),
        *(
            Var(f"base.{a}", "parameter", start=b, unit="m", description="arm base in the vehicle frame")
            for a, b in zip("xyz", _G.base, strict=True)
        ),
        *(Var(f"q_min[{j}]", "parameter", start=_G.q_min[j - 1], unit="rad") for j in _J),
        *(Var(f"q_max[{j}]", "parameter", start=_G.q_max[j - 1], unit="rad") for j in _J),
        *(Var(f"q_stow[{j}]", "parameter", start=STOW[j - 1], unit="rad") for j in _J),
        *(Var(f"kp[{j}]", "parameter", start=16.0, unit="1/s2", min=0.0, description="eq. 4 Kp") for j in _J),
        *(Var(f"kv[{j}]", "parameter", start=8.0, unit="1/s", min=0.0, description="eq. 4 Kv") for j in _J),
        Var("max_speed", "parameter", start=0.5, unit="rad/s", min=1e-3),
        Var("min_duration", "parameter", start=1.0, unit="s", min=0.0),
        Var("feed_forward", "parameter", type="Boolean", start=True),
        Var(
            "measured_feedback",
            "parameter",
            type="Boolean",
            start=False,
            description="eq. 4's PD on the measured joints (the loop then runs through the master's "
            "stepping order); false: on the setpoint it integrates, the arm's servo closing the loop",
        ),
        Var("substeps", "parameter", type="Integer", start=10, min=1, description="eq. 4 steps per step"),
    )

    def initialize(self):
        v = self.v
        self._input_names = [x.name for x in self.VARIABLES if x.causality == "input"]
        g = ArmGeometry(
            v["l1"],
            v["l2"],
            tuple(v[f"q_min[{j}]"] for j in _J),
            tuple(v[f"q_max[{j}]"] for j in _J),
            tuple(v[f"base.{a}"] for a in "xyz"),
            v["tool"],
        )
        self.model = ArmController(
            g,
            tuple(v[f"kp[{j}]"] for j in _J),
            tuple(v[f"kv[{j}]"] for j in _J),
            v["max_speed"],
            v["min_duration"],
            bool(v["feed_forward"]),
            feedback="measured" if v["measured_feedback"] else "setpoint",
        )
        self.model.reset(np.array([v[f"q[{j}]"] for j in _J]))
        self.mode = None
        self._inputs = ()
        self._resting = False
        self._publish(np.zeros(3))

    def _publish(self, qdd):
        v, m = self.v, self.model
        for j in _J:
            v[f"q_des[{j}]"] = float(m.q_des[j - 1])
            v[f"qd_des[{j}]"] = float(m.qd_des[j - 1])
            v[f"qdd_cmd[{j}]"] = float(qdd[j - 1])
        v["reachable"] = m.reachable
        v["done"] = m.done

    def step(self, t, dt):
        v, m = self.v, self.model
        v["t_des"] = t + dt
        # at rest: the trajectory is over, the last step changed no setpoint, and the inputs
        # are those of that step; the step is then a fixed point and is skipped (exact)
        inputs = tuple(v[n] for n in self._input_names)
        if self._resting and inputs == self._inputs:
            return
        before = (m.q_des.copy(), m.qd_des.copy())
        mode = int(v["mode"])
        if mode == 1:
            m.set_target(np.array([v["target.x"], v["target.y"], v["target.z"]]))
        elif mode != self.mode:
            m.target = None
            m.reachable = True
            if mode == 2:
                m.plan(np.array([v[f"q_stow[{j}]"] for j in _J]))
            else:
                m.plan(m.q_des.copy())
        self.mode = mode
        q = np.array([v[f"q[{j}]"] for j in _J])
        qd = np.array([v[f"qd[{j}]"] for j in _J])
        n = max(1, int(v["substeps"]))
        qdd = np.zeros(3)
        for _ in range(n):  # the measurement is held over the step
            qdd = m.step(q, qd, dt / n)
        self._resting = m.done and np.array_equal(before[0], m.q_des) and np.array_equal(before[1], m.qd_des)
        self._inputs = inputs
        self._publish(qdd)
