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
        **({"trunk": case["trunk"]} if "trunk" in case else {}),
        **case["values"],
    }


def run_case(
    system: str,
    case: dict[str, Any],
    out_dir: str,
    keep: str,
    stop_time: Any,
    step: Any,
    checkpoint: bytes | None = None,
) -> dict:
    """Run one case in this process; return its result row (a failed run is a row, not an error).

    A case of a study that branches starts from ``case["start_from"]`` (its trunk's checkpoint
    file), or from ``checkpoint``, the file's bytes (sent to a Dask worker elsewhere). A
    ``{"kind": "trunk"}`` job runs a trunk instead (:func:`run_trunk`).
    """
    with _LOCK:
        if case.get("kind") == "trunk":
            return run_trunk(system, case, out_dir, step)
        return _run_case(system, case, out_dir, keep, stop_time, step, checkpoint)


def _sandboxed(case: dict[str, Any]) -> tuple[str, ...] | str:
    """Return the components a case (or trunk) runs sandboxed: the campaign's ``sandbox = [...]``."""
    names = case.get("sandbox") or []
    return "all" if "all" in names else tuple(names)


def run_trunk(system: str, trunk: dict[str, Any], out_dir: str, step: Any) -> dict[str, Any]:
    """Run a trunk to its branch time and write its checkpoint; return its record.

    A trunk that ends before the branch (its mission failed or finished) has no checkpoint:
    its record says why, and each of its cases is a failed row.
    """
    from ..execution import Execution, RunOptions
    from ..observers.mcap import McapRecorder

    t0 = time.perf_counter()
    folder = Path(out_dir) / "trunks"
    folder.mkdir(parents=True, exist_ok=True)
    at = float(trunk["at"])
    path = folder / f"{trunk['trunk']}.checkpoint"
    rec = folder / f"{trunk['trunk']}.mcap"
    record = {"trunk": trunk["trunk"], "seed": trunk["seed"], "values": trunk["values"], "at": at}
    try:
        structure = _structure(system)
        options = RunOptions(
            stop_time=at,
            step_size=step,
            params=dict(trunk["values"]),
            seed=trunk["seed"],
            checkpoint_at=[at],
            checkpoint_dir=folder,
            checkpoint_stem=trunk["trunk"],
            faults=[trunk["fault"]] if trunk.get("fault") else [],
            sandbox=_sandboxed(trunk),
        )
        # no recording: nothing reads a trunk's but the summary of a trunk that failed, and a
        # trunk that reaches its branch (the usual case) is spared the cost of writing one
        ex = Execution(structure, options, [])
        with ex:
            result = ex.run()
        written = [f for _, f in ex.checkpoints_written]
        if written:
            Path(written[0]).replace(path)
            record.update(checkpoint=str(path), success=True, failure=None, phase_reached=None)
        else:
            # it ended before the branch: flown again (the same bits), recorded, to say why
            ex = Execution(structure, options, [McapRecorder(rec, (), None, {"seed": str(trunk["seed"])})])
            with ex:
                result = ex.run()
            summary = _summary(structure, rec, result)
            record.update(checkpoint=None, success=False, phase_reached=_phase(summary),
                          failure=f"the trunk ended at t = {result.end_time:g} s, before the branch at "
                          f"{at:g} s: {_failure_text(summary) or result.stop_reason}")  # fmt: skip
    except CosimError as e:
        record.update(checkpoint=None, success=False, phase_reached=None,
                      failure=f"the trunk failed: {type(e).__name__}: {str(e).splitlines()[0]}")  # fmt: skip
    rec.unlink(missing_ok=True)
    record["wall_time_s"] = time.perf_counter() - t0
    return record


def _summary(structure: Any, rec: Path, result: Any) -> dict[str, Any]:
    """Return the run's summary, with the system's summary function's figures when it has one."""
    summary: dict[str, Any] = {
        "success": bool(result.success),
        "stop_reason": result.stop_reason,
        "sim_time_s": result.end_time - result.start_time,
        "failure": result.failure,
    }
    hook = structure.ssd.master.summary if structure.ssd is not None else None
    if hook and rec.exists():
        import importlib

        module, _, func = hook.partition(":")
        try:
            getattr(importlib.import_module(module), func)(rec, summary)
        except Exception as e:  # a broken report must not lose the row
            summary["success"] = False
            summary["failure"] = f"the summary function {hook} failed: {type(e).__name__}: {e}"
    return summary


def _failure_text(summary: dict[str, Any]) -> str | None:
    f = summary.get("failure")
    return (f.get("reason") if isinstance(f, dict) else str(f)) if f else None


def _phase(summary: dict[str, Any]) -> str | None:
    f = summary.get("failure")
    if isinstance(f, dict):
        return f.get("phase")
    phases = summary.get("phases") or []
    return phases[-1]["name"] if phases else summary.get("stop_reason")


def _run_case(
    system: str,
    case: dict[str, Any],
    out_dir: str,
    keep: str,
    stop_time: Any,
    step: Any,
    checkpoint: bytes | None = None,
) -> dict:
    from ..checkpoint import read_checkpoint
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
        if case.get("trunk_failure"):  # its trunk never reached the branch: nothing to run
            raise CosimError(case["trunk_failure"])
        start = case.get("start_from")
        if checkpoint is not None:
            start = read_checkpoint(checkpoint)
        options = RunOptions(
            stop_time=stop_time,
            step_size=None if start is not None else step,
            params=dict(case["values"]),
            seed=case["seed"],
            faults=[case["fault"]] if case["fault"] else [],
            start_from=start,
            sandbox=_sandboxed(case),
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
        summary = _summary(structure, rec, result)
    elif case.get("trunk_failure"):
        summary = {"success": False, "failure": case["trunk_failure"], "stop_reason": case.get("trunk_phase")}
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
        row["phase_reached"] = _phase(summary)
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
