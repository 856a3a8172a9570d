"""``cosim run``: simulate a system or a single FMU."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..contracts import validate
from ..errors import CosimError, InputError, UsageError
from ..execution import Execution, Observer, RunOptions
from ..observers import CsvRecorder, McapRecorder
from ..replace import parse_replacements
from ..system import load_system

__all__ = ["register", "read_input_csv"]


def register(sub: Any) -> None:
    """Add the ``run`` subcommand."""
    p = sub.add_parser("run", help="simulate a system (.ssp, folder, .ssd) or a single FMU")
    p.add_argument("system", help="SYSTEM.ssp, a folder with SystemStructure.ssd, or MODEL.fmu")
    p.add_argument("--start-time", type=_finite, metavar="T")
    p.add_argument("--stop-time", type=_finite, metavar="T")
    p.add_argument("--step-size", type=_positive, metavar="H", help="base step in seconds (> 0)")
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
    p.add_argument("--interval", type=_positive, metavar="S", help="recording interval in seconds (> 0)")
    p.add_argument(
        "--tolerance",
        type=_positive,
        metavar="RTOL",
        help="relative tolerance of the model-exchange FMUs' integrator (default: the SSD's annotation, "
        "the FMU's DefaultExperiment, or 1e-6); per component: --param COMP.tolerance=RTOL",
    )
    p.add_argument("--input", type=Path, metavar="IN.csv", help="drive inputs from a CSV table")
    p.add_argument("--no-check-finite", action="store_true", help="do not stop on NaN/Inf signals")
    p.add_argument(
        "--replace",
        action="append",
        default=[],
        metavar="COMP=OTHER.fmu",
        help="run OTHER.fmu in component COMP's slot, validated first (repeatable)",
    )
    p.add_argument(
        "--map", action="append", default=[], metavar="COMP=MAP.ssm", help="slot names -> replacement's names"
    )
    p.add_argument(
        "--range-policy",
        choices=["off", "warn", "stop"],
        default="warn",
        help="a signal outside its declared min/max: warn once per variable (default) or stop",
    )
    p.add_argument(
        "--realtime",
        nargs="?",
        type=float,
        const=1.0,
        metavar="FACTOR",
        help="pace the steps to the wall clock (FACTOR simulated seconds per second, default 1); "
        "overruns go in the summary",
    )
    p.add_argument(
        "--profile",
        action="store_true",
        help="time every component's steps; print a table, add it to the summary",
    )
    p.add_argument(
        "--isolate",
        action="append",
        default=[],
        metavar="COMP[,COMP...]|all",
        help="host these components' FMUs in worker processes of their own: a crash or hang there "
        "ends the run cleanly, recording kept (replaced FMUs are isolated by default)",
    )
    p.add_argument(
        "--no-isolate",
        nargs="?",
        action="append",
        const=None,
        metavar="COMP[,COMP...]",
        help="run these components in-process even if replaced or annotated (no list: none isolated)",
    )
    p.add_argument(
        "--step-timeout",
        type=_positive,
        metavar="S",
        help="seconds any FMI call may take; an isolated FMU that exceeds it is killed, a hung run is "
        "stopped (default: no limit)",
    )
    p.add_argument(
        "--faults",
        action="append",
        default=[],
        type=Path,
        metavar="SCENARIO.json|yml",
        help="inject faults: an OSP (libcosim) scenario file, with cosim's extensions (repeatable)",
    )
    p.add_argument(
        "--live",
        nargs="?",
        const=8765,
        type=int,
        metavar="PORT",
        help="stream the system's Foxglove scene on Foxglove's WebSocket server at ws://127.0.0.1:PORT "
        "(default 8765; 0 picks a free port) while it runs; the run never waits for a viewer",
    )
    p.add_argument(
        "--images",
        action="store_true",
        help="record the camera's view (every camera step) as foxglove.CompressedImage in the recording "
        "(the same as --param camera.record_images=true)",
    )
    p.add_argument(
        "--no-scene",
        action="store_true",
        help="leave the system's Foxglove scene (3-D frames, bodies, images) out of the recording",
    )
    p.add_argument(
        "--no-supervise",
        action="store_true",
        help="run in this process only (a crash of an FMU that is not isolated then ends cosim too)",
    )
    p.set_defaults(func=run)


def _positive(text: str) -> float:
    x = _finite(text)
    if not x > 0:
        raise argparse.ArgumentTypeError(f"{text} is not a positive number of seconds")
    return x


def _finite(text: str) -> float:
    import math

    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text} is not a finite number")
    return x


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
    words = {"true": 1.0, "false": 0.0}

    def num(x: str) -> float:
        x = x.strip()
        return words[x.lower()] if x.lower() in words else float(x)

    try:
        data = np.array([[num(x) for x in r] for r in rows[1:] if r], dtype=float)
    except ValueError as e:
        raise InputError(f"The input file '{path}' has a non-numeric value ({e}).") from e
    if len(data) and np.any(np.diff(data[:, 0]) < 0):
        raise InputError(f"The input file '{path}': the time column must not decrease.")
    if data.shape[1] != len(header):
        raise InputError(f"The input file '{path}' has rows of a different length than its header.")
    return {prefix + name: (data[:, 0], data[:, j]) for j, name in enumerate(header) if j > 0}


class _Progress:
    """A one-line progress bar on stderr, redrawn in place (each redraw the same width)."""

    def __init__(self) -> None:
        self.last = -1

    def __call__(self, t: float, stop: float) -> None:
        pct = int(100 * t / stop) if stop else 100
        if pct == self.last:
            return
        self.last = pct
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        # fixed width: a shorter number must not leave the end of the previous one behind
        sys.stderr.write(f"\r[{bar}] {pct:3d}%  t = {t:10.1f} s")
        sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    """Run the simulation (supervised, unless asked not to) and print a short summary."""
    import os

    if args.no_supervise or os.environ.get("COSIM_NO_SUPERVISE") == "1":
        return run_here(args)
    from .main import execute
    from .supervise import supervised

    return supervised(args, lambda a, reporter: execute(lambda: run_here(a, reporter), a))


def _isolation(args: argparse.Namespace, replace: dict[str, Any]) -> tuple[Any, set[str]]:
    """Return the components to isolate (``--isolate``; replaced ones too unless ``--no-isolate``)."""
    iso: set[str] | str = set()
    for item in args.isolate:
        for name in item.split(","):
            name = name.strip()
            if name == "all":
                iso = "all"
            elif name and iso != "all":
                assert isinstance(iso, set)
                iso.add(name)
    no: set[str] = set()
    for item in args.no_isolate or []:
        no |= {n.strip() for n in item.split(",") if n.strip()}
    if args.no_isolate == []:  # the bare flag: nothing is isolated by default
        no = {"*"}
    if iso != "all" and "*" not in no:
        assert isinstance(iso, set)
        iso |= set(replace)  # a supplier's FMU is untrusted: isolated by default
    return iso, no


def run_here(args: argparse.Namespace, reporter: Any = None) -> int:
    """Run the simulation in this process; ``reporter`` tells a supervisor what runs."""
    replace = parse_replacements(args.replace, args.map)
    isolate, no_isolate = _isolation(args, replace)
    if replace:
        # the substitution is validated first: a replacement that breaks the slot's contract
        # is refused with every problem named, before anything runs
        report = validate(args.system, replace)
        if not report.ok:
            print(report.to_text(), file=sys.stderr)
            raise UsageError(
                f"The replacement(s) for {', '.join(replace)} do not honour the slot's interface "
                f"contract in '{args.system}' ({len(report.problems)} problem(s) above); nothing was run."
            )
        for n in report.notes:
            if n.component in replace:
                print(f"note [{n.code}] {n.component}.{n.connector}: {n.message}", file=sys.stderr)
    out: Path = args.output or Path(f"{Path(args.system).stem}.mcap")
    summary_path = out.with_name(out.stem + ".summary.json")
    if reporter is not None:
        reporter.send(event="files", recording=str(out), summary=str(summary_path))
    try:
        structure = load_system(args.system, replace)
    except CosimError as e:
        _failed_summary(summary_path, out, e)
        raise
    if "*" in no_isolate:
        no_isolate = set(structure.components)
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
    master = structure.ssd.master if structure.ssd is not None else None
    scene = master.scene if master is not None and not args.no_scene else None
    frames_dir = None
    asked = params.get("camera.record_images", "").strip().lower() in ("1", "true", "yes", "on")
    if args.images or asked:
        what = "--images" if args.images else "--param camera.record_images=true"
        if "camera" not in structure.components or scene is None:
            raise UsageError(
                f"{what} records the view of a component named 'camera' through the system's scene; "
                f"'{args.system}' has {'no camera' if 'camera' not in structure.components else 'no scene'}."
            )
        frames_dir = out.with_name(out.stem + ".frames")  # a scratch folder, removed after the run
        params["camera.record_images"] = "true"
        params.setdefault("camera.frame_dir", str(frames_dir))
    record = [
        prefix + r.strip() if single and not r.strip().startswith(prefix) else r.strip()
        for r in args.record.split(",")
        if r.strip()
    ]
    stop_when = args.stop_when
    if stop_when and single and not stop_when.startswith(prefix):
        stop_when = prefix + stop_when
    progress = _Progress() if sys.stderr.isatty() and not args.quiet else None
    unknown = sorted(set(isolate) - set(structure.components)) if isinstance(isolate, set) else []
    if unknown:
        raise UsageError(
            f"--isolate names {', '.join(unknown)}, which '{args.system}' does not have; its components "
            f"are: {', '.join(structure.components)}."
        )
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
        profile=args.profile,
        range_policy=args.range_policy,
        realtime=args.realtime,
        tolerance=args.tolerance,
        isolate=isolate,
        no_isolate=no_isolate,
        step_timeout=args.step_timeout,
        beacon=reporter.beacon if reporter is not None else None,
        faults=args.faults,
    )
    recorder: Observer
    if out.suffix.lower() == ".csv":
        recorder = CsvRecorder(out, record, args.interval)
    else:
        meta = {"seed": "" if args.seed is None else str(args.seed)}
        if master is not None and master.plot:
            meta["plot"] = master.plot
        recorder = McapRecorder(out, record, args.interval, meta)
    observers: list[Observer] = [recorder]
    if scene is not None or args.live is not None:  # before the recorder: its last rows go in
        observers.insert(0, _scene_observer(scene, recorder, args.live))
    text = ""
    try:
        announce: list[Observer] = [_Announce(reporter)] if reporter is not None else []
        ex = Execution(structure, options, observers + announce)
    except CosimError as e:
        _failed_summary(summary_path, out, e)
        raise
    if reporter is not None:
        reporter.send(
            event="start",
            components=list(structure.components),
            isolated=[n for n in structure.components if ex.isolated(n)],
            fmi={n: c.model.major for n, c in structure.components.items()},
            start_time=ex.start_time,
        )
    try:
        with ex:
            ex.run()
    except CosimError as e:
        if getattr(ex, "result", None) is None:
            _failed_summary(summary_path, out, e)
        raise
    finally:
        if progress is not None:
            sys.stderr.write("\n")
        if frames_dir is not None:  # the frames are in the recording now
            import shutil

            shutil.rmtree(frames_dir, ignore_errors=True)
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
            comp = getattr(res.error, "instance", None) or getattr(res.error, "component", None)
            if comp:
                summary["component"] = comp
            if res.notes:
                summary["notes"] = res.notes
            scene_obs = observers[0] if len(observers) > 1 else None
            if scene_obs is not None and hasattr(scene_obs, "seconds"):
                # the 3-D scene's own wall time: making and queueing its messages, writing their chunks
                summary["scene_s"] = scene_obs.seconds + getattr(recorder, "foreign_seconds", 0.0)
            prof = getattr(ex, "profile", None)
            if prof:
                summary["profile"] = _profile_table(prof, res.steps)
            violations = getattr(ex, "range_violations", {})
            summary["range_violations"] = {
                k: {"first_time_s": a, "first_value": b, "steps": n} for k, (a, b, n) in violations.items()
            }
            if res.realtime is not None:
                summary["realtime"] = res.realtime
            if args.faults:
                summary["faults"] = ex.fault_log
            summary["contract_violations"] = getattr(ex, "contract_violations", [])
            summary_path.write_text(json.dumps(summary, indent=2) + "\n")  # kept if the hook fails
            hook = structure.ssd.master.summary if structure.ssd is not None else None
            if hook and out.suffix.lower() == ".mcap":
                text = _scenario_summary(hook, out, summary)
                summary_path.write_text(json.dumps(summary, indent=2) + "\n")
            if not res.success:
                print(f"Recording up to t = {res.end_time:g} s kept in {out}", file=sys.stderr)
    res = ex.result
    if text:
        print(text)
    prof = getattr(ex, "profile", None)
    if prof:
        _print_profile(_profile_table(prof, res.steps), res.wall_time, res.end_time - res.start_time)
    for note in res.notes:
        print(f"note: {note}", file=sys.stderr)
    print(
        f"{structure.name}: {res.stop_reason} at t = {res.end_time:g} s after {res.steps} steps, "
        f"{res.wall_time:.3f} s wall ({res.real_time_factor:.3g}x real time). Recording: {out}"
    )
    return 0


def _scene_observer(scene: str | None, recorder: Any, live: int | None) -> Observer:
    """Make the observer of the Foxglove scene: into the recording, and live with ``--live``."""
    from ..observers.foxglove import LiveSink, McapSink, SceneObserver
    from ..observers.mcap import McapRecorder

    if scene is None:
        raise UsageError(
            "--live streams the system's Foxglove scene, and this system names none (the cosim:Master "
            "annotation's scene attribute, docs/ssp-annotations.md)."
        )
    sinks: list[Any] = [McapSink(recorder)] if isinstance(recorder, McapRecorder) else []
    if live is not None:
        try:
            sink = LiveSink(live)
        except Exception as e:
            raise UsageError(
                f"--live {live}: Foxglove's WebSocket server cannot start ({e}); give another port."
            ) from e
        print(
            f"Foxglove: open ws://127.0.0.1:{sink.port} (Open connection > Foxglove WebSocket)",
            file=sys.stderr,
            flush=True,
        )
        sinks.append(sink)
    return SceneObserver(scene, sinks)


class _Announce:
    """An observer that tells the supervisor the step order once the run has started."""

    def __init__(self, reporter: Any) -> None:
        self.reporter = reporter

    def start(self, execution: Execution) -> None:
        assert execution.algorithm is not None
        self.reporter.send(event="order", order=[p.name for p in execution.algorithm.plans])

    def sample(self, tick: int, time: float) -> None:
        pass

    def finish(self, result: Any) -> None:
        pass


def _failed_summary(path: Path, out: Path, error: CosimError) -> None:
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


def _scenario_summary(hook: str, recording: Path, summary: dict[str, Any]) -> str:
    """Call the scenario's summary function; report (not raise) its failure."""
    import importlib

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


def _profile_table(prof: dict[str, list[float]], steps: int) -> dict[str, dict[str, float]]:
    """Per component: wall seconds in do_step, calls, microseconds per call, by cost."""
    rows = sorted(prof.items(), key=lambda kv: -kv[1][0])
    return {
        name: {"seconds": sec, "calls": int(n), "us_per_call": 1e6 * sec / n if n else 0.0}
        for name, (sec, n) in rows
    }


def _print_profile(table: dict[str, dict[str, float]], wall: float, sim: float) -> None:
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
