"""``cosim plot``: figures from a recording.

A recording whose system names a plot function (the ``cosim:Master plot=`` annotation,
kept in the MCAP's metadata) is drawn by it: the recovery scenarios draw the study's
figures. Any other recording gets one figure per component with its Real signals.
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, UsageError

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the ``plot`` subcommand."""
    p = sub.add_parser("plot", help="draw the figures of a recording (RUN.mcap) as PNGs")
    p.add_argument("recording", type=Path, help="an MCAP written by cosim run")
    p.add_argument("--out", type=Path, help="folder of the PNGs (default: beside the recording)")
    p.add_argument(
        "--generic", action="store_true", help="one figure per component, even when the system names a plot"
    )
    p.add_argument(
        "--animate",
        action="store_true",
        help="a GIF of the recording's Foxglove scene (3-D, following --follow) instead of the figures",
    )
    p.add_argument("--from", dest="start", type=float, metavar="T", help="--animate: start (s)")
    p.add_argument("--to", dest="stop", type=float, metavar="T", help="--animate: end (s)")
    p.add_argument("--frames", type=int, default=120, help="--animate: frames (default 120)")
    p.add_argument("--fps", type=float, default=10.0, help="--animate: frames per second (default 10)")
    p.add_argument("--follow", default="vehicle", help="--animate: the frame the view follows")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Draw the recording's figures; print where they are."""
    from ..observers.mcap import read_mcap

    path: Path = args.recording
    if not path.is_file():
        raise InputError(f"The recording '{path}' does not exist; give the .mcap that cosim run wrote.")
    try:
        rec = read_mcap(path)
    except Exception as e:
        raise InputError(f"The recording '{path}' cannot be read as MCAP ({type(e).__name__}: {e}).") from e
    out: Path = args.out or path.parent
    if args.animate:
        from ..animate import animate

        if args.frames < 2:
            raise UsageError(f"--frames {args.frames}: give at least 2.")
        gif = out / f"{path.stem}.gif" if out.suffix.lower() != ".gif" else out
        print(animate(path, gif, start=args.start, stop=args.stop, fps=args.fps, frames=args.frames,
                      follow=args.follow))  # fmt: skip
        return 0
    hook = rec.metadata.get("cosim", {}).get("plot")
    if hook and not args.generic:
        module, _, func = hook.partition(":")
        try:
            fn = getattr(importlib.import_module(module), func)
        except (ImportError, AttributeError) as e:
            raise UsageError(
                f"The recording '{path}' names the plot function '{hook}', which cannot be imported "
                f"({e}); install the package that provides it, or use --generic."
            ) from e
        written = list(fn(path, out))
    else:
        written = _generic(rec, path, out)
    for w in written:
        print(w)
    return 0


def _generic(rec: Any, path: Path, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for comp, ch in rec.channels.items():
        names = [n for n, v in ch.values.items() if np.asarray(v).dtype.kind == "f"]
        if not names:
            continue
        fig, axes = plt.subplots(
            len(names), 1, figsize=(7, 1.6 * len(names) + 0.8), sharex=True, squeeze=False
        )
        for ax, n in zip(axes[:, 0], names, strict=True):
            ax.plot(ch.time, ch.values[n], lw=1)
            unit = ch.units.get(n, "") if hasattr(ch, "units") else ""
            ax.set_ylabel(f"{n}" + (f" ({unit})" if unit else ""), fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("Time (s)")
        fig.suptitle(f"{path.stem}: {comp}")
        fig.tight_layout()
        target = out / f"{path.stem}_{comp}.png"
        fig.savefig(target, dpi=100)
        plt.close(fig)
        written.append(target)
    return written
