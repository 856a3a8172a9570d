"""``cosim run``'s set-up: from the parsed arguments to what an :class:`Execution` is given.

The replacements validated first, the parameters, inputs and stop condition of the run,
the components to isolate, and the observers: the recorder (MCAP or CSV), the system's
Foxglove scene (into the recording, and live with ``--live``) and the supervisor's news.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..checkpoint import Checkpoint, read_checkpoint
from ..contracts import validate
from ..coupling import Coupling
from ..errors import InputError, UsageError
from ..execution import Execution, Observer, RunOptions
from ..observers import CsvRecorder, McapRecorder
from ..replace import parse_replacements
from ..system import SystemStructure

__all__ = ["RunPlan", "plan_run", "validated_replacements", "read_input_csv", "Progress"]


def validated_replacements(args: argparse.Namespace) -> dict[str, Any]:
    """Return ``--replace``'s substitutions, refused with every problem named if one breaks its slot."""
    replace = parse_replacements(args.replace, args.map)
    if not replace:
        return replace
    # a replacement that breaks the slot's interface contract is refused before anything runs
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
    return replace


def _named(items: list[str]) -> set[str] | str:
    """Return the components a repeatable ``COMP[,COMP...]|all`` option names (``"all"``: every one)."""
    names: set[str] = set()
    for item in items:
        for name in item.split(","):
            name = name.strip()
            if name == "all":
                return "all"
            if name:
                names.add(name)
    return names


def sandboxing(args: argparse.Namespace, replace: dict[str, Any], structure: Any) -> dict[str, Any]:
    """Return the sandbox options: ``--sandbox`` (replaced FMUs too unless ``--no-sandbox``)."""
    box = _named(args.sandbox)
    no = {n.strip() for item in args.no_sandbox for n in item.split(",") if n.strip()}
    if box != "all":
        assert isinstance(box, set)
        box |= set(replace) - no  # a supplier's FMU is untrusted: sandboxed by default
    names = set(structure.components)
    unknown = sorted(((box if isinstance(box, set) else set()) | no) - names)
    if unknown:
        raise UsageError(f"--sandbox/--no-sandbox name {', '.join(unknown)}, which '{args.system}' does not "
                         f"have; its components are: {', '.join(structure.components)}.")  # fmt: skip
    for n in sorted(no & set(replace)):
        print(f"warning: the replaced FMU of '{n}' runs unconfined (--no-sandbox): it has all of your rights",
              file=sys.stderr)  # fmt: skip
    allow: dict[str, list[str]] = {}
    for item in args.allow_net:
        comp, eq, ep = item.partition("=")
        if not eq or ":" not in ep:
            raise UsageError(f"--allow-net {item}: write it as COMP=HOST:PORT.")
        allow.setdefault(comp.strip(), []).append(ep.strip())
    from ..sandbox import parse_size

    limit = parse_size(args.memory_limit) if args.memory_limit else None
    return {"sandbox": box, "no_sandbox": no, "allow_net": allow, "memory_limit": limit}


def isolation(args: argparse.Namespace, replace: dict[str, Any]) -> tuple[Any, set[str]]:
    """Return the components to isolate (``--isolate``; replaced ones too unless ``--no-isolate``)."""
    iso = _named(args.isolate)
    no: set[str] = set()
    for item in args.no_isolate or []:
        no |= {n.strip() for n in item.split(",") if n.strip()}
    if args.no_isolate == []:  # the bare flag: nothing is isolated by default
        no = {"*"}
    if iso != "all" and "*" not in no:
        assert isinstance(iso, set)
        iso |= set(replace)  # a supplier's FMU is untrusted: isolated by default
    return iso, no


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


class Progress:
    """A one-line progress bar on stderr, redrawn in place (each redraw the same width)."""

    def __init__(self) -> None:
        self.last = -1

    def __call__(self, t: float, stop: float) -> None:
        """Redraw the bar for time ``t`` of ``stop`` (only when the percentage changed)."""
        pct = int(100 * t / stop) if stop else 100
        if pct == self.last:
            return
        self.last = pct
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        # fixed width: a shorter number must not leave the end of the previous one behind
        sys.stderr.write(f"\r[{bar}] {pct:3d}%  t = {t:10.1f} s")
        sys.stderr.flush()


@dataclass
class RunPlan:
    """What one ``cosim run`` runs: its options, observers and files."""

    options: RunOptions
    recorder: Observer
    output: Path
    summary_path: Path
    #: the observers in the order they are called (the scene, if any, before the recorder)
    observers: list[Observer] = field(default_factory=list)
    scene: Observer | None = None
    progress: Progress | None = None
    #: the camera's frames while the run records them (removed after the run)
    frames_dir: Path | None = None


def outputs(args: argparse.Namespace) -> tuple[Path, Path]:
    """Return the recording and the summary beside it."""
    out: Path = args.output or Path(f"{Path(args.system).stem}.mcap")
    return out, out.with_name(out.stem + ".summary.json")


def _names(
    args: argparse.Namespace, structure: SystemStructure
) -> tuple[dict[str, str], list[str], str | None]:
    """Return the ``--param`` values, the ``--record`` patterns and ``--stop-when``, fully named.

    In a single-FMU run a variable may be named without its component.
    """
    single = structure.ssd is None
    prefix = f"{next(iter(structure.components))}." if single else ""

    def named(key: str) -> str:
        return prefix + key if single and not key.startswith(prefix) else key

    params: dict[str, str] = {}
    for item in args.param:
        if "=" not in item:
            raise UsageError(f"--param '{item}' must be written NAME=VALUE.")
        k, v = item.split("=", 1)
        params[named(k.strip())] = v.strip()
    record = [named(r.strip()) for r in args.record.split(",") if r.strip()]
    return params, record, named(args.stop_when) if args.stop_when else None


def _images(args: argparse.Namespace, structure: SystemStructure, params: dict[str, str], scene: Any,
            out: Path) -> Path | None:  # fmt: skip
    """Turn ``--images`` (or the camera's own switch) on; return the scratch folder of frames."""
    asked = params.get("camera.record_images", "").strip().lower() in ("1", "true", "yes", "on")
    if not (args.images or asked):
        return None
    what = "--images" if args.images else "--param camera.record_images=true"
    if "camera" not in structure.components or scene is None:
        raise UsageError(
            f"{what} records the view of a component named 'camera' through the system's scene; "
            f"'{args.system}' has {'no camera' if 'camera' not in structure.components else 'no scene'}."
        )
    frames_dir = out.with_name(out.stem + ".frames")  # a scratch folder, removed after the run
    params["camera.record_images"] = "true"
    params.setdefault("camera.frame_dir", str(frames_dir))
    return frames_dir


def coupling_options(args: argparse.Namespace) -> Coupling:
    """Return the coupling settings given on the command line."""
    per: dict[str, int] = {}
    for item in args.extrapolate:
        name, sep, order = item.partition("=")
        if not sep or order.strip() not in ("0", "1", "2"):
            raise UsageError(f"--extrapolate {item}: give COMP.INPUT=ORDER with ORDER 0, 1 or 2.")
        per[name.strip()] = int(order)
    return Coupling(
        algebraic_loops=args.algebraic_loops,
        loop_solver=args.loop_solver,
        loop_tolerance=args.loop_tolerance,
        loop_iterations=args.loop_iterations,
        extrapolation=args.extrapolation,
        extrapolate=per,
        step_rtol=args.step_tolerance,
        step_atol=args.step_atol,
        min_step=args.min_step,
        max_step=args.max_step,
    )


def plan_run(
    args: argparse.Namespace, structure: SystemStructure, replace: dict[str, Any], reporter: Any = None
) -> RunPlan:
    """Turn the arguments into the run's options and observers (nothing runs yet)."""
    isolate, no_isolate = isolation(args, replace)
    if "*" in no_isolate:
        no_isolate = set(structure.components)
    unknown = sorted(set(isolate) - set(structure.components)) if isinstance(isolate, set) else []
    if unknown:
        raise UsageError(
            f"--isolate names {', '.join(unknown)}, which '{args.system}' does not have; its components "
            f"are: {', '.join(structure.components)}."
        )
    out, summary_path = outputs(args)
    params, record, stop_when = _names(args, structure)
    single = structure.ssd is None
    inputs = (
        read_input_csv(args.input, f"{next(iter(structure.components))}." if single else "")
        if args.input
        else {}
    )
    master = structure.ssd.master if structure.ssd is not None else None
    scene_name = master.scene if master is not None and not args.no_scene else None
    frames_dir = _images(args, structure, params, scene_name, out)
    progress = Progress() if sys.stderr.isatty() and not args.quiet else None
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
        **sandboxing(args, replace, structure),
        no_isolate=no_isolate,
        step_timeout=args.step_timeout,
        beacon=reporter.beacon if reporter is not None else None,
        faults=args.faults,
        coupling=coupling_options(args),
    )
    cp = _checkpoints(args, options, out)
    recorder: Observer
    if out.suffix.lower() == ".csv":
        recorder = CsvRecorder(out, record, args.interval)
    else:
        seed = args.seed if args.seed is not None else (cp.run["seed"] if cp is not None else None)
        meta = {"seed": "" if seed is None else str(seed)}
        if master is not None and master.plot:
            meta["plot"] = master.plot
        continues = None
        if cp is not None:
            meta["checkpoint"] = str(cp.path)
            meta["checkpoint_time"] = repr(cp.time)
            was = cp.manifest.get("recording", {}).get("path")
            if was and Path(was).resolve() == out.resolve() and out.exists():
                continues = (out, round(cp.time * 1e9))  # the same run going on: one recording
        recorder = McapRecorder(out, record, args.interval, meta, continues=continues)
    plan = RunPlan(options, recorder, out, summary_path, [recorder], progress=progress, frames_dir=frames_dir)
    if scene_name is not None or args.live is not None:  # before the recorder: its last rows go in
        plan.scene = scene_observer(scene_name, recorder, args.live)
        plan.observers.insert(0, plan.scene)
    if reporter is not None:
        plan.observers.append(Announce(reporter))
    return plan


def _checkpoints(args: argparse.Namespace, options: RunOptions, out: Path) -> Checkpoint | None:
    """Set the options of checkpoints (taken beside the recording); return the one gone on from."""
    options.checkpoint_at = list(args.checkpoint_at)
    options.checkpoint_dir = args.checkpoint_dir or out.parent
    options.checkpoint_stem = out.stem
    options.checkpoint_every = args.checkpoint_every
    options.checkpoint_file = out.with_suffix(".checkpoint")
    options.recording = out.resolve()
    if args.start_from is None:
        return None
    cp = read_checkpoint(args.start_from)
    options.start_from = cp
    return cp


def scene_observer(scene: str | None, recorder: Any, live: int | None) -> Observer:
    """Make the observer of the Foxglove scene: into the recording, and live with ``--live``."""
    from ..observers.foxglove import LiveSink, McapSink, SceneObserver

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


class Announce:
    """An observer that tells the supervisor the step order once the run has started."""

    def __init__(self, reporter: Any) -> None:
        self.reporter = reporter

    def start(self, execution: Execution) -> None:
        """Send the step order (the supervisor names a crashing component by its index)."""
        self.reporter.send(event="order", order=execution.step_order)

    #: its sample does nothing (the native loop need not stop for it)
    quiet_sample = True

    def sample(self, tick: int, time: float) -> None:
        """Nothing to see per step."""

    def finish(self, result: Any) -> None:
        """Nothing to close."""
