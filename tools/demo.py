"""`make demo`: run the recovery mission from the surface to the basket and draw its figures.

The recording goes to runs/recovery/recovery.mcap, the summary beside it
(recovery.summary.json), the figures (the study's Figs. 3-5) into runs/recovery/.
Exit status: 0 when the mission succeeded.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ssp = REPO / "scenarios" / "recovery.ssp"
    if not ssp.exists():
        print("scenarios/recovery.ssp is not built: run `make fmus` (or `cosim build`) first.")
        return 2
    cosim = Path(sys.executable).with_name("cosim")
    out = REPO / "runs" / "recovery" / "recovery.mcap"
    out.parent.mkdir(parents=True, exist_ok=True)
    print(f"== {ssp.relative_to(REPO)}: descent to 6000 m, survey, detection, grasp, basket (about a minute)")
    code = subprocess.call([str(cosim), "--quiet", "run", str(ssp), "--seed", "1", "-o", str(out)])
    summary_path = out.with_name(out.stem + ".summary.json")
    if not summary_path.exists():
        return code or 1
    figures = subprocess.run([str(cosim), "plot", str(out)], capture_output=True, text=True, check=False)
    summary = json.loads(summary_path.read_text())
    rel = out.relative_to(REPO)
    print(f"\nsuccess: {str(summary['success']).lower()}")
    print(f"Recording: {rel} (all signals; opens in Foxglove)")
    print(f"Summary:   {summary_path.relative_to(REPO)}")
    if figures.returncode == 0:
        print(
            "Figures:   "
            + "\n           ".join(str(Path(p).relative_to(REPO)) for p in figures.stdout.split())
        )
    else:
        print(f"Figures could not be drawn: {figures.stderr.strip()}")
    return 0 if summary["success"] and figures.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
