"""``cosim run``'s report: the summary beside the recording, and what is printed at the end.

``RUN.summary.json`` is written for every run that got as far as loading its system: the
engine's figures (outcome, times, steps, range and contract violations, faults, profile),
then the scenario's own summary function (``cosim:Master summary=``) adds its figures. A
broken summary function is reported, never lost with the run.
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path
from typing import Any

from ..errors import CosimError
from ..execution import Execution, RunResult
from ..system import SystemStructure
from .run_setup import RunPlan

__all__ = ["failed_summary", "write_summary", "print_outcome", "print_denials"]


def failed_summary(path: Path, out: Path, error: CosimError) -> None:
    """Write the summary of a run that failed before it could start stepping."""
    data = {
        "success": False,
        "stop_reason": "error",
        "sim_time_s": 0.0,
        "steps": 0,
        "recording": str(out) if out.exists() else None,
        "failure": str(error),
    }
    comp = getattr(error, "instance", None) or getattr(error, "component", None)
    if comp:
        data["component"] = comp
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n")
    except OSError:
        pass


def _engine_summary(res: RunResult, ex: Execution, plan: RunPlan) -> dict[str, Any]:
    """Return the engine's figures of a run."""
    summary: dict[str, Any] = {
        "success": res.success,
        "stop_reason": res.stop_reason,
        "sim_time_s": res.end_time - res.start_time,
        "steps": res.steps,
        "wall_time_s": res.wall_time,
        "real_time_factor": res.real_time_factor,
        "recording": str(plan.output),
        "failure": res.failure,
    }
    comp = getattr(res.error, "instance", None) or getattr(res.error, "component", None)
    if comp:
        summary["component"] = comp
    if res.notes:
        summary["notes"] = res.notes
    if plan.scene is not None and hasattr(plan.scene, "seconds"):
        # the 3-D scene's own wall time: making and queueing its messages, writing their chunks
        summary["scene_s"] = plan.scene.seconds + getattr(plan.recorder, "foreign_seconds", 0.0)
    prof = getattr(ex, "profile", None)
    if prof:
        summary["profile"] = profile_table(prof, res.steps)
    violations = getattr(ex, "range_violations", {})
    summary["range_violations"] = {
        k: {"first_time_s": a, "first_value": b, "steps": n} for k, (a, b, n) in violations.items()
    }
    if res.realtime is not None:
        summary["realtime"] = res.realtime
    if plan.options.faults:
        summary["faults"] = ex.fault_log
    summary["contract_violations"] = getattr(ex, "contract_violations", [])
    loops = ex.algorithm.loops if ex.algorithm is not None else []
    if loops:
        summary["algebraic_loops"] = [g.report() for g in loops]
    if ex.stepper is not None:
        summary["adaptive"] = ex.stepper.report()
    import os

    from ..numerics import PINNED

    # what decides the last bits besides the seed (cosim.numerics): pinned by cosim, or the user's
    summary["numerics"] = {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS",
                                                           "NPY_DISABLE_CPU_FEATURES")}  # fmt: skip
    summary["numerics"]["pinned_by_cosim"] = sorted(PINNED)
    if ex.sandboxes:
        summary["sandbox"] = {"host": ex.host.report() if getattr(ex, "host", None) else None, **ex.sandboxes}
    if ex.start_from is not None:
        summary["resumed_from"] = {"checkpoint": str(ex.start_from.path), "time_s": ex.start_from.time}
    if ex.checkpoints_written:
        summary["checkpoints"] = [{"time_s": t, "file": str(f)} for t, f in ex.checkpoints_written]
    return summary


def write_summary(ex: Execution, plan: RunPlan, structure: SystemStructure) -> str:
    """Write the run's summary (the engine's, then the scenario's); return the scenario's text."""
    res = ex.result
    summary = _engine_summary(res, ex, plan)
    plan.summary_path.write_text(json.dumps(summary, indent=2) + "\n")  # kept if the hook fails
    text = ""
    hook = structure.ssd.master.summary if structure.ssd is not None else None
    if hook and plan.output.suffix.lower() == ".mcap" and plan.output.exists():
        text = scenario_summary(hook, plan.output, summary)
        plan.summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    if not res.success:
        print(f"Recording up to t = {res.end_time:g} s kept in {plan.output}", file=sys.stderr)
    return text


def scenario_summary(hook: str, recording: Path, summary: dict[str, Any]) -> str:
    """Call the scenario's summary function; report (not raise) its failure."""
    module, _, func = hook.partition(":")
    try:
        fn = getattr(importlib.import_module(module), func)
        return str(fn(recording, summary) or "")
    except Exception as e:  # a broken report must not lose the run: say so and go on
        summary["summary_error"] = f"{hook}: {type(e).__name__}: {e}"
        print(
            f"The scenario's summary function '{hook}' failed ({type(e).__name__}: {e}); the recording "
            f"{recording} and the engine's summary are kept. Fix the function or remove the summary "
            "attribute of the cosim:Master annotation.",
            file=sys.stderr,
        )
        return ""


def print_outcome(ex: Execution, structure: SystemStructure, plan: RunPlan, text: str) -> None:
    """Print the scenario's summary, the profile and the one line that ends every run."""
    res = ex.result
    if text:
        print(text)
    prof = getattr(ex, "profile", None)
    if prof:
        print_profile(profile_table(prof, res.steps), res.wall_time, res.end_time - res.start_time)
    for note in res.notes:
        print(f"note: {note}", file=sys.stderr)
    print_denials(ex)
    print(
        f"{structure.name}: {res.stop_reason} at t = {res.end_time:g} s after {res.steps} steps, "
        f"{res.wall_time:.3f} s wall ({res.real_time_factor:.3g}x real time). Recording: {plan.output}"
    )


def print_denials(ex: Execution) -> None:
    """Say, per sandboxed component, what it tried and the sandbox denied (the summary has the detail)."""
    for name, entry in ex.sandboxes.items():
        acts = entry.get("denied") or {}
        if not acts:
            continue
        parts = []
        for act, d in acts.items():
            when = f", first at t = {d['first_time_s']:g} s" if d.get("first_time_s") is not None else ""
            example = f": {d['examples'][0]}" if d.get("examples") else ""
            parts.append(f"{act} x{d['count']}{when}{example}")
        print(f"sandbox: '{name}' tried and was denied: {'; '.join(parts)}", file=sys.stderr)
        if {"socket", "connect"} & set(acts) and not entry.get("allow_net"):
            print(f"  (if '{name}' must reach a server, a board for instance, grant that one endpoint: "
                  f"--allow-net {name}=HOST:PORT)", file=sys.stderr)  # fmt: skip


def profile_table(prof: dict[str, list[float]], steps: int) -> dict[str, dict[str, float]]:
    """Per component: wall seconds in do_step, calls, microseconds per call, by cost."""
    rows = sorted(prof.items(), key=lambda kv: -kv[1][0])
    return {
        name: {"seconds": sec, "calls": int(n), "us_per_call": 1e6 * sec / n if n else 0.0}
        for name, (sec, n) in rows
    }


def print_profile(table: dict[str, dict[str, float]], wall: float, sim: float) -> None:
    """Print the profile table: each component's wall time, share, calls and cost per call."""
    total = sum(r["seconds"] for r in table.values())
    print(f"{'component':<22}{'wall s':>9}{'share':>8}{'calls':>9}{'us/call':>10}{'ms/sim-s':>10}")
    for name, r in table.items():
        share = r["seconds"] / wall if wall > 0 else 0.0
        per_sim = 1e3 * r["seconds"] / sim if sim > 0 else 0.0
        print(
            f"{name:<22}{r['seconds']:>9.2f}{share:>8.1%}{r['calls']:>9d}{r['us_per_call']:>10.1f}{per_sim:>10.3f}"
        )
    other = wall - total
    print(f"{'(master, transfer, recording)':<31}{other:>0.2f} s of {wall:.2f} s wall")
