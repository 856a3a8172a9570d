"""The full recovery mission, surface to basket: wall time against the 60 s target, and
where it goes (``cosim run --profile``: every FMU's do_step timed).

Two runs of scenarios/recovery.ssp with seed 1, as the user runs it: one plain (the
headline figure: the compiled transfer kernel steps the system), one profiled (each
component's share; the profiler uses the Python stepping path, so that run is slower).
Target (issue 7): under 60 s of wall time on this 2-core machine.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
COSIM = [sys.executable, "-m", "cosim.cli.main"]
TARGET_S = 60.0


def run(out: Path, *extra: str) -> tuple[float, dict]:
    t0 = time.perf_counter()
    subprocess.run(
        [
            *COSIM,
            "--quiet",
            "run",
            str(REPO / "scenarios" / "recovery.ssp"),
            "--seed",
            "1",
            "-o",
            str(out),
            *extra,
        ],
        check=True,
        stdout=subprocess.DEVNULL,
        cwd=REPO,
    )
    wall = time.perf_counter() - t0
    return wall, json.loads(out.with_name(out.stem + ".summary.json").read_text())


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        wall, s = run(Path(tmp) / "plain.mcap")
        pwall, ps = run(Path(tmp) / "profiled.mcap", "--profile")
    print("recovery mission (scenarios/recovery.ssp, seed 1), surface to basket")
    print(f"  success                  {s['success']}")
    print(f"  simulated                {s['sim_time_s']:10.1f} s")
    print(
        f"  stepping (engine)        {s['wall_time_s']:10.2f} s wall  "
        f"({s['real_time_factor']:.0f}x real time)"
    )
    print(f"  whole command            {wall:10.2f} s wall  (start-up, FMU loading, summary included)")
    print(f"  against the 60 s target  {wall / TARGET_S:10.2f}x  ({'met' if wall < TARGET_S else 'MISSED'})")
    print(f"profiled run: {pwall:.1f} s wall; per FMU (do_step only), most expensive first")
    print(f"  {'component':<20}{'wall s':>8}{'us/step':>10}{'ms/sim-s':>10}")
    sim = ps["sim_time_s"]
    total = 0.0
    for name, r in ps["profile"].items():
        total += r["seconds"]
        print(f"  {name:<20}{r['seconds']:>8.2f}{r['us_per_call']:>10.1f}{1e3 * r['seconds'] / sim:>10.3f}")
    print(
        f"  {'(all FMUs)':<20}{total:>8.2f}   of {ps['wall_time_s']:.2f} s stepping "
        "(the rest: master, transfer, MCAP)"
    )


if __name__ == "__main__":
    main()
