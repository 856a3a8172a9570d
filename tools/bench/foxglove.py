"""What the Foxglove scene costs the mission: wall time and recording size with and without it.

Runs scenarios/<scenario>.ssp (default: the recovery, surface to basket) with seed 1 as the
user runs it, alternately with the scene (the default) and with ``--no-scene``, ``--repeat``
times each, and prints the best wall time of each (the engine's own wall time, so process
start-up is left out), the median of the ratios of the runs made one after the other, the
median ratio of pairs run side by side (both at once, one core each, so that the machine's
slow spells fall on both), the scene's own time as the run measures it (``scene_s`` in the
summary: making, encoding and queueing its messages and compressing their chunks), the
file sizes and the ratios. Target
(issue 16): at most 1.10 on both. Also the grasp with ``--images`` (the camera's view in the
recording), for its size.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TARGET = 1.10


def start(ssp: Path, out: Path, *extra: str) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, "-m", "cosim", "--quiet", "run", str(ssp), "--seed", "1", "-o", str(out), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, cwd=REPO)


def result(p: subprocess.Popen[bytes], out: Path) -> tuple[float, int, float]:
    if p.wait() != 0:
        raise SystemExit(f"{p.args!r} failed")
    summary = json.loads(out.with_name(out.stem + ".summary.json").read_text())
    return float(summary["wall_time_s"]), out.stat().st_size, float(summary.get("scene_s", 0.0))


def run(ssp: Path, out: Path, *extra: str) -> tuple[float, int, float]:
    return result(start(ssp, out, *extra), out)


def side_by_side(ssp: Path, t: Path, repeat: int) -> None:
    """Run both at the same time, one per core: a slow spell of the machine slows both."""
    ratios = []
    for _ in range(repeat):
        time.sleep(2.0)
        a, b = t / "sa.mcap", t / "sb.mcap"
        pa, pb = start(ssp, a, "--no-scene"), start(ssp, b)
        (wa, _, _), (wb, _, _) = result(pa, a), result(pb, b)
        ratios.append(wb / wa)
    ratios.sort()
    print(
        f"  wall  side by side (both at once, one core each), {repeat} pairs: median ratio "
        f"{statistics.median(ratios):.3f} (from {ratios[0]:.3f} to {ratios[-1]:.3f})"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenario", default="recovery")
    ap.add_argument("--repeat", type=int, default=4)
    ap.add_argument("--side-by-side", type=int, default=4, metavar="N", help="pairs run at once (0: none)")
    args = ap.parse_args()
    ssp = REPO / "scenarios" / f"{args.scenario}.ssp"
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        walls: dict[str, list[float]] = {"scene": [], "none": []}
        sizes: dict[str, int] = {}
        own: list[float] = []
        # in the order ABBA ABBA ...: on this machine a run right after another is slower
        # (the cores' boost), which a fixed order would charge to one side
        pair = [("none", ("--no-scene",)), ("scene", ())]
        for r in range(args.repeat):
            for kind, extra in pair if r % 2 == 0 else pair[::-1]:
                time.sleep(2.0)
                w, size, scene_s = run(ssp, t / f"{kind}.mcap", *extra)
                walls[kind].append(w)
                sizes[kind] = size
                if kind == "scene":
                    own.append(scene_s / w)
        if not args.repeat:  # sizes and the scene's own time from one pair
            for kind, extra in pair:
                w, sizes[kind], scene_s = run(ssp, t / f"{kind}.mcap", *extra)
                walls[kind].append(w)
            own.append(scene_s / w)
        best = {k: min(v) for k, v in walls.items()}
        print(f"Foxglove scene, {args.scenario} (seed 1), best of {max(args.repeat, 1)}:")
        print(
            f"  wall  without {best['none']:7.2f} s   with {best['scene']:7.2f} s   "
            f"ratio {best['scene'] / best['none']:.3f}  (target <= {TARGET})"
        )
        print(
            f"  size  without {sizes['none'] / 1e6:7.2f} MB  with {sizes['scene'] / 1e6:7.2f} MB  "
            f"ratio {sizes['scene'] / sizes['none']:.3f}  (target <= {TARGET})"
        )
        paired = sorted(s / n for s, n in zip(walls["scene"], walls["none"], strict=True))
        print(
            f"  wall  median ratio of the {len(paired)} pairs {statistics.median(paired):.3f} "
            f"(from {paired[0]:.3f} to {paired[-1]:.3f}); the scene's own time "
            f"{100 * statistics.median(own):.1f} % of the run's wall time (median)"
        )
        print(f"  every wall time (s): without {[round(w, 2) for w in walls['none']]}, "
              f"with {[round(w, 2) for w in walls['scene']]}")  # fmt: skip
        if args.side_by_side and (os.cpu_count() or 1) >= 2:
            side_by_side(ssp, t, args.side_by_side)
        g = REPO / "scenarios" / "grasp.ssp"
        _, plain, _ = run(g, t / "g.mcap", "--no-scene")
        _, scene, _ = run(g, t / "gs.mcap")
        _, images, _ = run(g, t / "gi.mcap", "--images")
        print(
            f"  grasp: {plain / 1e6:.2f} MB without the scene, {scene / 1e6:.2f} MB with it "
            f"({scene / plain:.3f}), {images / 1e6:.2f} MB with the camera's images too"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
