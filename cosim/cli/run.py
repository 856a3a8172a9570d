"""``cosim run``: simulate a system or a single FMU.

The command in four concerns: its arguments (here), the set-up from them
(:mod:`.run_setup`), the run itself, supervised in a child process unless asked not to
(:mod:`.supervise`), and the report at the end (:mod:`.run_report`).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
from pathlib import Path
from typing import Any

from ..errors import CosimError
from ..execution import Execution
from ..system import load_system
from .exits import execute
from .run_report import failed_summary, print_denials, print_outcome, write_summary
from .run_setup import outputs, plan_run, read_input_csv, validated_replacements

__all__ = ["register", "read_input_csv", "run", "run_here"]


def register(sub: Any) -> None:
    """Add the ``run`` subcommand."""
    p = sub.add_parser("run", help="simulate a system (.ssp, folder, .ssd) or a single FMU")
    _experiment_arguments(p)
    _recording_arguments(p)
    _substitution_arguments(p)
    _scene_arguments(p)
    _checkpoint_arguments(p)
    _coupling_arguments(p)
    p.set_defaults(func=run)


def _coupling_arguments(p: argparse.ArgumentParser) -> None:
    """Add the arguments of the coupling: algebraic loops, extrapolation, the adaptive master."""
    g = p.add_argument_group("coupling (docs/algorithms.md)")
    g.add_argument(
        "--algebraic-loops",
        choices=["solve", "delay"],
        help="loops of direct feed-through: solved at every communication point (default), or broken "
        "by a one-step delay",
    )
    g.add_argument("--loop-solver", choices=["anderson", "newton"], help="default: anderson")
    g.add_argument("--loop-tolerance", type=_positive, metavar="TOL", help="default 1e-12 (x (1 + |value|))")
    g.add_argument("--loop-iterations", type=int, metavar="N", help="tries per step at most (default 50)")
    g.add_argument(
        "--extrapolation",
        type=int,
        choices=[0, 1, 2],
        help="degree of the polynomial that extrapolates couplings a step cannot see the end of (under "
        "Jacobi every one, under Gauss-Seidel those a loop's delay breaks; adaptive: all); default 0 "
        "(hold), adaptive 1",
    )
    g.add_argument(
        "--extrapolate",
        action="append",
        default=[],
        metavar="COMP.INPUT=ORDER",
        help="extrapolate this input's connection with its own degree (repeatable)",
    )
    g.add_argument("--step-tolerance", type=_positive, metavar="RTOL", help="adaptive: relative (1e-4)")
    g.add_argument("--step-atol", type=_positive, metavar="ATOL", help="adaptive: absolute (1e-6)")
    g.add_argument("--min-step", type=_positive, metavar="H", help="adaptive: default the base step / 1000")
    g.add_argument(
        "--max-step",
        type=_positive,
        metavar="H",
        help="adaptive: default 10 base steps (at most a fiftieth of the run)",
    )


def _experiment_arguments(p: argparse.ArgumentParser) -> None:
    """Add the arguments of the experiment: times, steps, values, the algorithm."""
    p.add_argument("system", help="SYSTEM.ssp, a folder with SystemStructure.ssd, or MODEL.fmu")
    p.add_argument("--start-time", type=_finite, metavar="T")
    p.add_argument("--stop-time", type=_finite, metavar="T")
    p.add_argument("--step-size", type=_positive, metavar="H", help="base step in seconds (> 0)")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="COMP.VAR=VALUE",
        help="set a parameter or input (repeatable); in a single-FMU run VAR=VALUE",
    )
    p.add_argument("--stop-when", metavar="COMP.VAR", help="stop when this Boolean output is true")
    p.add_argument("--seed", type=int, help="seed of every component's 'seed' parameter")
    p.add_argument(
        "--algorithm",
        choices=["gauss-seidel", "jacobi", "adaptive"],
        help="the master: fixed-step Gauss-Seidel (default) or Jacobi, or adaptive (communication steps "
        "chosen from an estimate of the coupling error; docs/algorithms.md)",
    )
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


def _recording_arguments(p: argparse.ArgumentParser) -> None:
    """Add the arguments of what is recorded and measured."""
    p.add_argument("--output", "-o", type=Path, help="recording: FILE.mcap (default) or FILE.csv")
    p.add_argument(
        "--record",
        default="",
        metavar="NAMES",
        help="extra variables to record, comma-separated (globs; locals and states too)",
    )
    p.add_argument("--interval", type=_positive, metavar="S", help="recording interval in seconds (> 0)")
    p.add_argument(
        "--profile",
        action="store_true",
        help="time every component's steps; print a table, add it to the summary",
    )


def _substitution_arguments(p: argparse.ArgumentParser) -> None:
    """Add the arguments of suppliers' FMUs in the system's slots, isolated, with injected faults."""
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
        "--sandbox",
        action="append",
        default=[],
        metavar="COMP[,COMP...]|all",
        help="confine these FMUs with the kernel (implies --isolate): they read only their FMU, the system's "
        "libraries and the interpreter, write only a scratch folder, open no connection, run no program "
        "(replaced FMUs are sandboxed by default); `cosim inspect --host` says what this machine offers",
    )
    p.add_argument(
        "--no-sandbox",
        action="append",
        default=[],
        metavar="COMP[,COMP...]",
        help="run these replaced or annotated FMUs unconfined (said loudly)",
    )
    p.add_argument(
        "--allow-net",
        action="append",
        default=[],
        metavar="COMP=HOST:PORT",
        help="let a sandboxed FMU reach this endpoint (repeatable; e.g. a hardware-in-the-loop board)",
    )
    p.add_argument(
        "--memory-limit",
        metavar="SIZE",
        help="a sandboxed FMU's data memory (default 4G); an FMU that exceeds it fails, named",
    )
    p.add_argument(
        "--step-timeout",
        type=_positive,
        metavar="S",
        help="seconds any FMI call may take; an isolated FMU that exceeds it is killed, a hung run is "
        "stopped (default: no limit; 60 s for a sandboxed FMU)",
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
        "--no-supervise",
        action="store_true",
        help="run in this process only (a crash of an FMU that is not isolated then ends cosim too)",
    )


def _scene_arguments(p: argparse.ArgumentParser) -> None:
    """Add the arguments of the system's Foxglove scene."""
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


def _checkpoint_arguments(p: argparse.ArgumentParser) -> None:
    """Add the arguments of checkpoints: saving the run, and going on from a saved one."""
    p.add_argument(
        "--checkpoint-at",
        type=_times,
        default=[],
        metavar="T[,T...]",
        help="write a checkpoint of the whole run at these simulated times (after the step that ends "
        "there): RUN.t<T>.checkpoint beside the recording, or in --checkpoint-dir",
    )
    p.add_argument("--checkpoint-dir", type=Path, metavar="DIR", help="where --checkpoint-at writes")
    p.add_argument(
        "--checkpoint-every",
        type=_positive,
        metavar="S",
        help="keep a rolling checkpoint every S simulated seconds (RUN.checkpoint beside the recording): "
        "after a crash, a hang or a kill, --from RUN.checkpoint goes on from it",
    )
    p.add_argument(
        "--from",
        dest="start_from",
        type=Path,
        metavar="CHECKPOINT",
        help="go on from a checkpoint of this system (in this or any process): bit for bit the run it "
        "was taken from, unless --param (tunable parameters, inputs), --seed or --faults change it; "
        "into the checkpoint's own recording if it is the output (one file), else recording from there",
    )


def _times(text: str) -> list[float]:
    try:
        return [_finite(x) for x in text.split(",") if x.strip()]
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma-separated list of times") from None


def _positive(text: str) -> float:
    x = _finite(text)
    if not x > 0:
        raise argparse.ArgumentTypeError(f"{text} is not a positive number of seconds")
    return x


def _finite(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text} is not a finite number")
    return x


def run(args: argparse.Namespace) -> int:
    """Run the simulation (supervised, unless asked not to) and print a short summary."""
    if args.no_supervise or os.environ.get("COSIM_NO_SUPERVISE") == "1":
        return run_here(args)
    from .supervise import supervised

    return supervised(args, lambda a, reporter: execute(lambda: run_here(a, reporter), a))


def run_here(args: argparse.Namespace, reporter: Any = None) -> int:
    """Run the simulation in this process; ``reporter`` tells a supervisor what runs."""
    replace = validated_replacements(args)
    out, summary_path = outputs(args)
    if reporter is not None:
        reporter.send(event="files", recording=str(out), summary=str(summary_path))
    try:
        structure = load_system(args.system, replace)
        plan = plan_run(args, structure, replace, reporter)
        ex = Execution(structure, plan.options, plan.observers)
    except CosimError as e:
        failed_summary(summary_path, out, e)
        raise
    if reporter is not None:
        reporter.send(
            event="start",
            components=list(structure.components),
            isolated=[n for n in structure.components if ex.isolated(n)],
            fmi={n: c.model.major for n, c in structure.components.items()},
            start_time=ex.start_time,
        )
    text = ""
    try:
        with ex:
            ex.run()
    except CosimError as e:
        if getattr(ex, "result", None) is None:
            failed_summary(summary_path, out, e)
        print_denials(ex)
        raise
    finally:
        if plan.progress is not None:
            sys.stderr.write("\n")
        if plan.frames_dir is not None:  # the frames are in the recording now
            shutil.rmtree(plan.frames_dir, ignore_errors=True)
        if getattr(ex, "result", None) is not None:
            text = write_summary(ex, plan, structure)
    print_outcome(ex, structure, plan, text)
    return 0
