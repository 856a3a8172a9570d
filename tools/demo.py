"""`make demo`: run the recovery mission, or, until it exists, every packed scenario.

Recordings go to runs/<scenario>/<scenario>.mcap with a summary beside each.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    scenarios = REPO / "scenarios"
    mission = scenarios / "recovery.ssp"
    todo = [mission] if mission.exists() else sorted(scenarios.glob("*.ssp"))
    if not todo:
        print("No scenario is packed yet (scenarios/*/SystemStructure.ssd): nothing to run.")
        return 0
    if not mission.exists():
        print(
            "The recovery mission (scenarios/recovery.ssp) is not built yet; running the scenarios that are."
        )
    cosim = Path(sys.executable).with_name("cosim")
    for ssp in todo:
        out = REPO / "runs" / ssp.stem / f"{ssp.stem}.mcap"
        out.parent.mkdir(parents=True, exist_ok=True)
        print(f"\n== {ssp.relative_to(REPO)}")
        code = subprocess.call([str(cosim), "run", str(ssp), "--seed", "1", "-o", str(out)])
        if code != 0:
            return code
        print(
            f"Recording: {out.relative_to(REPO)} (open it in Foxglove); summary: "
            f"{out.with_name(out.stem + '.summary.json').relative_to(REPO)}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
