"""Robustness of the recovery mission: a campaign over seeds, the success rate and why it fails.

``python tools/bench/robustness.py [--seeds 20|101-200|11,21-40] [--scenario recovery]
[--jobs N] [--resume]`` runs ``scenarios/campaigns/robustness.toml`` (one case per seed of
scenarios/<scenario>.ssp, as shipped; ``cosim campaign`` does the work: a local process pool,
results as they finish, a crashed case a row of its own) and prints one line per seed, the
success rate with its 95 % Wilson interval and the failures grouped by phase and code. The
results folder is runs/robustness/<scenario>-<seeds> (``report.md`` there); the table is also
written to build/robustness-<scenario>.json. Target (issue 28): at least 99 in 100.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from cosim.campaign import load_campaign, read_results, run, wilson  # noqa: E402
from cosim.campaign.study import parse_seeds  # noqa: E402


def table(rows: list[dict]) -> list[str]:
    """Return the per-seed lines."""

    def f(x: object, fmt: str) -> str:
        return format(x, fmt) if isinstance(x, int | float) else "-"

    out = [f"  {'seed':>4}  {'ok':<4}{'sim s':>8}{'wall s':>8}{'hold m':>8}{'ee m':>8}{'obj m':>8}"
           f"{'INS %':>7}  failure"]  # fmt: skip
    for r in sorted(rows, key=lambda r: r["seed"]):
        why = "" if r["success"] else f"{r.get('failure') or ''} (phase {r.get('phase_reached') or '-'})"
        out.append(
            f"  {r['seed']:>4}  {'yes' if r['success'] else 'NO':<4}{f(r.get('sim_time_s'), '8.0f')}"
            f"{f(r.get('wall_time_s'), '8.1f')}{f(r.get('station_keeping_rms_m'), '8.3f')}"
            f"{f(r.get('ee_error_pregrasp_m'), '8.4f')}{f(r.get('object_final_position_error_m'), '8.3f')}"
            f"{f(r.get('ins_error_pct_distance'), '7.2f')}  {why[:120]}"
        )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="20", help="a count (20), a range (101-200) or a list (11,21-40)")
    ap.add_argument("--scenario", default="recovery")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--resume", action="store_true", help="keep the seeds the results folder already has")
    a = ap.parse_args()
    seeds = parse_seeds(a.seeds)
    study = REPO / "scenarios" / "campaigns" / "robustness.toml"
    with tempfile.TemporaryDirectory() as tmp:
        # a copy: a rebuild of scenarios/ while this runs must not mix two builds
        ssp = Path(tmp) / f"{a.scenario}.ssp"
        shutil.copy(REPO / "scenarios" / f"{a.scenario}.ssp", ssp)
        text = study.read_text().replace('"../recovery.ssp"', json.dumps(str(ssp)))
        f = Path(tmp) / "robustness.toml"
        f.write_text(text)
        c = load_campaign(f)
        c.seeds = seeds
        out = REPO / "runs" / "robustness" / f"{a.scenario}-{a.seeds.replace(',', '_')}"
        run(c, out, workers=a.jobs, resume=a.resume, progress=False)
    rows = [r for r in read_results(out).to_pylist() if r["seed"] in set(seeds)]
    print(f"{a.scenario}: {len(rows)} seeds ({a.seeds}), {a.jobs} at a time")
    print("\n".join(table(rows)))
    ok = sum(bool(r["success"]) for r in rows)
    lo, hi = wilson(ok, len(rows))
    print(f"succeeded: {ok} of {len(rows)} = {100 * ok / max(1, len(rows)):.1f} % "
          f"(95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %; target: at least 99 in 100)")  # fmt: skip
    fails = Counter((r.get("phase_reached") or "-", r.get("failure_code")) for r in rows if not r["success"])
    for (phase, code), n in fails.most_common():
        seeds_of = [r["seed"] for r in rows if not r["success"] and (r.get("phase_reached") or "-") == phase
                    and r.get("failure_code") == code]  # fmt: skip
        print(f"  failed in {phase} (code {code}): {n} — seeds {', '.join(map(str, seeds_of))}")
    print(f"report: {out / 'report.md'}")
    target = REPO / "build" / f"robustness-{a.scenario}.json"
    target.parent.mkdir(exist_ok=True)
    target.write_text(json.dumps(rows, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
