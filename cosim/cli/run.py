"""``cosim run``: simulate a system or a single FMU."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, UsageError
from ..execution import Execution, Observer, RunOptions
from ..observers import CsvRecorder, McapRecorder
from ..system import load_system

__all__ = ["register", "read_input_csv"]


def register(sub: Any) -> None:
    """Add the ``run`` subcommand."""
    p = sub.add_parser("run", help="simulate a system (.ssp, folder, .ssd) or a single FMU")
    p.add_argument("system", help="SYSTEM.ssp, a folder with SystemStructure.ssd, or MODEL.fmu")
    p.add_argument("--start-time", type=float)
    p.add_argument("--stop-time", type=float)
    p.add_argument("--step-size", type=float, help="base step in seconds")
    p.add_argument("--output", "-o", type=Path, help="recording: FILE.mcap (default) or FILE.csv")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="COMP.VAR=VALUE",
        help="set a parameter or input (repeatable); in a single-FMU run VAR=VALUE",
    )
    p.add_argument("--stop-when", metavar="COMP.VAR", help="stop when this Boolean output is true")
    p.add_argument("--seed", type=int, help="seed of every component's 'seed' parameter")
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"])
    p.add_argument(
        "--record",
        default="",
        metavar="NAMES",
        help="extra variables to record, comma-separated (globs; locals and states too)",
    )
    p.add_argument("--interval", type=float, help="recording interval in seconds")
    p.add_argument("--input", type=Path, metavar="IN.csv", help="drive inputs from a CSV table")
    p.add_argument("--no-check-finite", action="store_true", help="do not stop on NaN/Inf signals")
    p.set_defaults(func=run)


def read_input_csv(path: Path, prefix: str = "") -> dict[str, tuple[Any, Any]]:
    """Read a cross-check style input table: a ``time`` column, then one column per input."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise InputError(f"The input file '{path}' cannot be read ({e.strerror}).") from e
    if len(rows) < 2 or not rows[0] or rows[0][0].strip().lower() != "time":
        raise InputError(f"The input file '{path}' must start with a header whose first column is 'time'.")
    header = [h.strip() for h in rows[0]]
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
    except ValueError as e:
        raise InputError(f"The input file '{path}' has a non-numeric value ({e}).") from e
    if data.shape[1] != len(header):
        raise InputError(f"The input file '{path}' has rows of a different length than its header.")
    return {prefix + name: (data[:, 0], data[:, j]) for j, name in enumerate(header) if j > 0}


class _Progress:
    def __init__(self) -> None:
        self.last = -1

    def __call__(self, t: float, stop: float) -> None:
        pct = int(100 * t / stop) if stop else 100
        if pct == self.last:
            return
        self.last = pct
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        sys.stderr.write(f"\r[{bar}] {pct:3d}%  t = {t:.6g} s")
        sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    """Run the simulation and print a short summary."""
    structure = load_system(args.system)
    single = structure.ssd is None
    prefix = f"{next(iter(structure.components))}." if single else ""
    params: dict[str, str] = {}
    for item in args.param:
        if "=" not in item:
            raise UsageError(f"--param '{item}' must be written NAME=VALUE.")
        k, v = item.split("=", 1)
        key = k.strip()
        params[prefix + key if single and not key.startswith(prefix) else key] = v.strip()
    inputs = read_input_csv(args.input, prefix) if args.input else {}
    record = [
        prefix + r.strip() if single and not r.strip().startswith(prefix) else r.strip()
        for r in args.record.split(",")
        if r.strip()
    ]
    stop_when = args.stop_when
    if stop_when and single and not stop_when.startswith(prefix):
        stop_when = prefix + stop_when
    progress = _Progress() if sys.stderr.isatty() and not args.quiet else None
    options = RunOptions(
        start_time=args.start_time,
        stop_time=args.stop_time,
        step_size=args.step_size,
        algorithm=args.algorithm,
        params=params,
        stop_when=stop_when,
        seed=args.seed,
        inputs=inputs,
        check_finite=not args.no_check_finite,
        debug_logging=args.debug,
        progress=progress,
    )
    out: Path = args.output or Path(f"{Path(args.system).stem}.mcap")
    recorder: Observer
    if out.suffix.lower() == ".csv":
        recorder = CsvRecorder(out, record, args.interval)
    else:
        recorder = McapRecorder(
            out, record, args.interval, {"seed": "" if args.seed is None else str(args.seed)}
        )
    summary_path = out.with_name(out.stem + ".summary.json")
    ex = Execution(structure, options, [recorder])
    try:
        with ex:
            ex.run()
    finally:
        if progress is not None:
            sys.stderr.write("\n")
        res = getattr(ex, "result", None)
        if res is not None:
            summary = {
                "success": res.success,
                "stop_reason": res.stop_reason,
                "sim_time_s": res.end_time - res.start_time,
                "steps": res.steps,
                "wall_time_s": res.wall_time,
                "real_time_factor": res.real_time_factor,
                "recording": str(out),
                "failure": res.failure,
            }
            summary_path.write_text(json.dumps(summary, indent=2) + "\n")
            if not res.success:
                print(f"Recording up to t = {res.end_time:g} s kept in {out}", file=sys.stderr)
    res = ex.result
    print(
        f"{structure.name}: {res.stop_reason} at t = {res.end_time:g} s after {res.steps} steps, "
        f"{res.wall_time:.3f} s wall ({res.real_time_factor:.3g}x real time). Recording: {out}"
    )
    return 0
