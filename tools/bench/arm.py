"""Arm physics FMU: wall time per simulated second at 10 Hz, stowed and manipulating.

Stowed: the default inputs (stow pose, pump off), so the FMU goes quiescent after about
1 s and computes the static wrench without stepping pybullet. Manipulating: the pump on
keeps the physics running (24 pybullet steps of 1/240 s per 0.1 s step), the same work as
while the arm moves. Both through cosim, against the same arm FMU run in full physics.
Target (issue 6): stowed under 0.2 ms per simulated second.
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from vehicle import best_of, timed  # noqa: E402

import cosim  # noqa: E402


def main() -> None:
    system = cosim.load(REPO / "build" / "fmus" / "arm.fmu")
    stop = 600.0
    best, median = best_of(system, stop, 0.1)
    stowed, stowed_median = best / stop * 1e3, median / stop * 1e3
    stop_full = 60.0
    full = timed(system, stop_full, 0.1, params={"arm.suction": True}) / stop_full * 1e3
    print("arm FMU, wall ms per simulated second at 10 Hz")
    print(
        f"  stowed (quiescent)     {stowed:8.3f}   ({stop:g} s simulated; "
        f"best of 5, median {stowed_median:.3f})"
    )
    print(f"  manipulating (physics) {full:8.3f}   ({stop_full:g} s simulated)")
    print(f"  quiescent speed-up     {full / stowed:8.1f}x")
    print("Target (issue 6): stowed under 0.2 ms per simulated second.")


if __name__ == "__main__":
    main()
