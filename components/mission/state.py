"""What every phase of the mission shares, and the few tests the phases are made of.

The commands, the clock of the phase, the seabed and the target as estimated so far.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .plan import MissionInputs, MissionOutputs, MissionParams, Phase

__all__ = ["MissionState"]


class MissionState:
    """The state the phases share (each phase's own state is with its handler)."""

    def __init__(self, params: MissionParams) -> None:
        self.params = params
        self.out = MissionOutputs()
        self.phase_start = 0.0
        #: since when the phase's "settled" condition has held (None: it does not)
        self.settled_since: float | None = None
        #: the target in the world (north, east), from the camera's detections
        self.target_world: NDArray[np.float64] | None = None
        #: the target in the vehicle frame, as last seen at hover
        self.target_vehicle: NDArray[np.float64] | None = None
        #: the seabed's depth in the INS frame (smoothed DVL altitude plus INS depth)
        self.seabed: float | None = None
        #: how often the target was lost over it and looked for again
        self.retries = 0
        self.last_seen: float | None = None
        self.history: list[tuple[int, float]] = [(Phase.INIT, 0.0)]

    def go(self, phase: int, t: float) -> None:
        """Enter ``phase`` at ``t``."""
        self.out.phase = phase
        self.phase_start = t
        self.settled_since = None
        self.history.append((phase, t))

    def fail(self, code: int, t: float) -> None:
        """End the mission as failed with ``code`` (a phase that timed out, or a FAILURES code)."""
        self.out.failure = code
        self.out.failed = True
        self.out.suction = False
        self.go(Phase.FAILED, t)

    def depth_at(self, altitude: float) -> float:
        """Return the depth ``altitude`` above the seabed."""
        assert self.seabed is not None
        return self.seabed - altitude

    @staticmethod
    def close(pose: NDArray[np.float64], wp: NDArray[np.float64], tol: float) -> bool:
        """Tell whether ``pose`` is within ``tol`` of ``wp`` horizontally and in depth."""
        return float(np.hypot(pose[0] - wp[0], pose[1] - wp[1])) < tol and abs(pose[2] - wp[2]) < tol

    def arm_arrived(self, i: MissionInputs, tolerance: float) -> bool:
        """Tell whether the arm trajectory has ended (after 0.5 s at least) with the cup at the target."""
        return (
            i.arm_done
            and i.t - self.phase_start > 0.5
            and float(np.linalg.norm(i.ee - self.out.arm_target)) < tolerance
        )

    def settled(self, ok: bool, t: float) -> bool:
        """Tell whether ``ok`` has held for the plan's ``settle_time`` (False resets the clock)."""
        if not ok:
            self.settled_since = None
            return False
        if self.settled_since is None:
            self.settled_since = t
        return t - self.settled_since >= self.params.settle_time
