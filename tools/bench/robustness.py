"""Robustness of the recovery mission: run it for many seeds, count the successes.

``python tools/bench/robustness.py [--seeds 20] [--scenario recovery] [--jobs N]`` runs
scenarios/<scenario>.ssp once per seed (the seed changes every sensor's noise, the INS
initialization, the turbulence of the current and the camera's noise), as many at a time
as there are cores, and prints one line per seed and the count. Target (issue 7): at
least 19 of 20 seeds succeed. Writes the table to build/robustness-<scenario>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def one(ssp: Path, seed: int, tmp: Path) -> dict:
    out = tmp / f"{ssp.stem}-{seed}.mcap"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.cli.main",
            "--quiet",
            "run",
            str(ssp),
            "--seed",
            str(seed),
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    summary = out.with_name(out.stem + ".summary.json")
    if not summary.is_file():
        return {
            "seed": seed,
            "success": False,
            "failure": f"no summary (exit {proc.returncode}): {proc.stderr[-300:]}",
        }
    s = json.loads(summary.read_text())
    keep = ("success", "failure", "sim_time_s", "wall_time_s", "station_keeping_rms_m", "ee_error_pregrasp_m")
    row = {"seed": seed, **{k: s.get(k) for k in keep}}
    row["object_final_position_error_m"] = s.get("object_final_position_error_m")
    row["ins_error_pct_distance"] = s.get("ins_error_pct_distance")
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--scenario", default="recovery")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    seeds = list(range(a.first, a.first + a.seeds))
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(a.jobs) as pool:
        # a copy: a rebuild of scenarios/ while this runs must not mix two builds
        ssp = Path(tmp) / f"{a.scenario}.ssp"
        shutil.copy(REPO / "scenarios" / f"{a.scenario}.ssp", ssp)
        rows = list(pool.map(lambda s: one(ssp, s, Path(tmp)), seeds))
    print(f"{a.scenario}: {len(seeds)} seeds, {a.jobs} at a time")
    print(
        f"  {'seed':>4}  {'ok':<4}{'sim s':>8}{'wall s':>8}{'hold m':>8}{'ee m':>8}{'obj m':>8}"
        f"{'INS %':>7}  failure"
    )

    def f(x: object, fmt: str) -> str:
        return format(x, fmt) if isinstance(x, int | float) else "-"

    for r in rows:
        fail = r.get("failure")
        why = (
            ""
            if not fail
            else (fail["reason"] + " in " + fail["phase"] if isinstance(fail, dict) else str(fail))
        )
        print(
            f"  {r['seed']:>4}  {'yes' if r['success'] else 'NO':<4}{f(r.get('sim_time_s'), '8.0f')}"
            f"{f(r.get('wall_time_s'), '8.1f')}{f(r.get('station_keeping_rms_m'), '8.3f')}"
            f"{f(r.get('ee_error_pregrasp_m'), '8.4f')}{f(r.get('object_final_position_error_m'), '8.3f')}"
            f"{f(r.get('ins_error_pct_distance'), '7.2f')}  {why}"
        )
    ok = sum(bool(r["success"]) for r in rows)
    print(f"succeeded: {ok} of {len(rows)} (target: at least 19 of 20)")
    out = REPO / "build" / f"robustness-{a.scenario}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
