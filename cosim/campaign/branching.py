"""Studies that branch: run each trunk once, then every case from its trunk's checkpoint.

The cases of a study with ``[branch] at = T`` that agree on everything acting before T (the
seed, and the values of its fixed parameters) share a trunk: one run from the start to T,
checkpointed (``DIR/trunks/<trunk>.checkpoint``, recorded in ``DIR/trunks/trunks.jsonl``).
Every case then goes on from its trunk's checkpoint with what it sets at the branch (its
tunable parameters and inputs, its fault file). A trunk already done (``--resume``) is not
run again; a trunk that ends before T (its mission failed or finished) makes each of its
cases a failed row that says so. With ``[branch] from = FILE`` every case starts from that
one checkpoint, and a case's seed that is not the checkpoint's gives the noise a new stream.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .sampling import trunk_fault, trunk_values
from .study import Campaign

__all__ = ["execute_trunks", "read_trunks"]


def read_trunks(out: Path) -> dict[str, dict[str, Any]]:
    """Return the trunks done so far, by name (their checkpoint still there, or their failure)."""
    log = out / "trunks" / "trunks.jsonl"
    done: dict[str, dict[str, Any]] = {}
    if not log.exists():
        return done
    for line in log.read_text().splitlines():
        try:
            rec = json.loads(line)
        except ValueError:
            continue  # a line cut by a kill: that trunk runs again
        if rec.get("checkpoint") is None or Path(rec["checkpoint"]).exists():
            done[rec["trunk"]] = rec
    return done


def execute_trunks(
    c: Campaign,
    out: Path,
    cases: list[dict[str, Any]],
    execute: Callable[[Iterator[dict[str, Any]], Callable[[dict[str, Any]], None]], None],
    bar: Any = None,
) -> None:
    """Run the trunks ``cases`` need (on the campaign's executor); give each case its checkpoint."""
    if c.branch_from is not None:
        for case in cases:
            case["start_from"] = str(c.branch_from)
        return
    done = read_trunks(out)
    needed: dict[str, dict[str, Any]] = {}
    for case in cases:
        t = case["trunk"]
        if t not in done and t not in needed:
            needed[t] = {
                "kind": "trunk",
                "trunk": t,
                "seed": case["seed"],
                "values": trunk_values(c, case["values"]),
                "at": c.branch_at,
                "case": f"trunk-{t}",  # what an executor names a job by (and a crash row needs)
                "fault": trunk_fault(c, case["fault"]),
                "design": "",
                "row": 0,
                "sandbox": case.get("sandbox", []),
            }
    log = out / "trunks" / "trunks.jsonl"
    log.parent.mkdir(parents=True, exist_ok=True)
    if needed:
        if bar is not None:
            bar.write(f"{len(needed)} trunk(s) to t = {c.branch_at:g} s first, then the cases from them")

        def finished(rec: dict[str, Any]) -> None:
            if "at" not in rec:  # a crash row: the worker died on it twice (run again on --resume)
                why = f"its trunk's run crashed: {rec['failure']}"
                done[rec["trunk"]] = {"checkpoint": None, "failure": why}
                return
            with open(log, "a") as f:
                f.write(json.dumps(rec) + "\n")
            done[rec["trunk"]] = rec

        execute(iter(needed.values()), finished)
    for case in cases:
        rec = done.get(case["trunk"])
        if rec is not None and rec.get("checkpoint"):
            case["start_from"] = rec["checkpoint"]
        else:
            why = rec["failure"] if rec is not None else "its trunk's worker died twice"
            case["trunk_failure"] = why
            case["trunk_phase"] = rec.get("phase_reached") if rec is not None else None
