"""One case, run in the process that is given it: a worker of the pool, or of a Dask cluster.

:func:`run_case` turns every outcome into a result row, a failed or refused run included:
only cosim's own bugs escape it.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from ..errors import CosimError
from .results import METRICS

__all__ = ["run_case", "base_row"]

_LOADED: dict[str, Any] = {}
#: one case at a time per process: a Dask worker with several threads must not run two
#: systems' FMUs (which keep process-wide state) side by side
_LOCK = threading.Lock()


def _structure(system: str) -> Any:
    """Load (and unpack) the system once per worker process."""
    from ..system import load_system

    s = _LOADED.get(system)
    if s is None:
        s = _LOADED[system] = load_system(system)
    return s


def base_row(case: dict[str, Any]) -> dict[str, Any]:
    """Return the columns of a result row that say which case it is."""
    return {
        "case": case["case"],
        "seed": case["seed"],
        "fault": Path(case["fault"]).name if case["fault"] else None,
        "design": case["design"],
        "row": case["row"],
        **case["values"],
    }


def run_case(system: str, case: dict[str, Any], out_dir: str, keep: str, stop_time: Any, step: Any) -> dict:
    """Run one case in this process; return its result row (a failed run is a row, not an error)."""
    with _LOCK:
        return _run_case(system, case, out_dir, keep, stop_time, step)


def _run_case(system: str, case: dict[str, Any], out_dir: str, keep: str, stop_time: Any, step: Any) -> dict:
    from ..execution import Execution, RunOptions
    from ..observers.mcap import McapRecorder

    t0 = time.perf_counter()
    row = base_row(case)
    runs = Path(out_dir) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    rec = runs / f"{case['case']}.mcap"
    summary: dict[str, Any] = {}
    error: CosimError | None = None
    ex = None
    try:
        structure = _structure(system)
        hook = structure.ssd.master.summary if structure.ssd is not None else None
        options = RunOptions(
            stop_time=stop_time,
            step_size=step,
            params=dict(case["values"]),
            seed=case["seed"],
            faults=[case["fault"]] if case["fault"] else [],
        )
        record = hook or keep != "none"
        observers = [McapRecorder(rec, (), None, {"seed": str(case["seed"])})] if record else []
        ex = Execution(structure, options, observers)
        with ex:
            ex.run()
    except CosimError as e:
        error = e
    result = getattr(ex, "result", None)
    if result is not None:
        summary = {
            "success": bool(result.success),
            "stop_reason": result.stop_reason,
            "sim_time_s": result.end_time - result.start_time,
            "failure": result.failure,
        }
        if hook and rec.exists():
            import importlib

            module, _, func = hook.partition(":")
            try:
                getattr(importlib.import_module(module), func)(rec, summary)
            except Exception as e:  # a broken report must not lose the row
                summary["success"] = False
                summary["failure"] = f"the summary function {hook} failed: {type(e).__name__}: {e}"
    elif error is not None:  # it never started (a bad value, an FMU that will not instantiate)
        summary = {"success": False, "failure": f"{type(error).__name__}: {str(error).splitlines()[0]}"}
    failure = summary.get("failure")
    row["success"] = bool(summary.get("success")) and error is None
    if isinstance(failure, dict):
        row["failure"] = failure.get("reason")
        code = failure.get("code")
        row["failure_code"] = code if isinstance(code, int) and not isinstance(code, bool) else None
        row["phase_reached"] = failure.get("phase")
    else:
        row["failure"] = str(failure) if failure else (str(error).splitlines()[0] if error else None)
        row["failure_code"] = None
        phases = summary.get("phases") or []
        row["phase_reached"] = phases[-1]["name"] if phases else summary.get("stop_reason")
    if row["success"]:
        row["failure"] = None
    row["sim_time_s"] = float(summary["sim_time_s"]) if summary.get("sim_time_s") is not None else None
    row["wall_time_s"] = time.perf_counter() - t0
    for m in METRICS:
        x = summary.get(m)
        row[m] = float(x) if isinstance(x, int | float) and not isinstance(x, bool) else None
    if rec.exists() and not (keep == "all" or (keep == "failed" and not row["success"])):
        rec.unlink()
    return row
