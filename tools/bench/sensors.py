"""Sensor and navigation FMUs: wall time per simulated second at 10 Hz.

Each alone through cosim (inputs at their start values; the DVL in bottom lock and the
INS fusing it). Target (issue 4): the four together under 1 ms per simulated second.
"""

from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from vehicle import best_of  # noqa: E402

import cosim  # noqa: E402

CASES = {
    "imu": {},
    "dvl": {"dvl.altitude": 10.0, "dvl.nu.u": 0.5},
    "pressure_sensor": {"pressure_sensor.p_abs": 61.4e6},
    "ins": {"ins.dvl.valid": True, "ins.dvl.x": 0.5, "ins.p_meas": 61.4e6},
}


def main() -> None:
    stop = 300.0
    print(f"wall ms per simulated second at 10 Hz ({stop:g} s simulated)")
    total = total_median = 0.0
    for name, params in CASES.items():
        system = cosim.load(REPO / "build" / "fmus" / f"{name}.fmu")
        best, median = best_of(system, stop, 0.1, params=params)
        ms, med = best / stop * 1e3, median / stop * 1e3
        total += ms
        total_median += med
        print(f"  {name:16} {ms:7.3f}   (median {med:.3f})")
    print(f"  {'sum':16} {total:7.3f}   (median {total_median:.3f}; best of 5 runs each)")
    print("Target (issue 4): the four together under 1 ms per simulated second at 10 Hz.")


if __name__ == "__main__":
    main()
