"""The full recovery mission, surface to basket: wall time against the commit before the
current performance work (issue 27: c54af15), measured side by side, and where the time goes.

Runs of scenarios/recovery.ssp with seed 1, as the user runs it (``cosim run``, scene and
supervisor on):

- the baseline commit (``--baseline``, default c54af15) is checked out into a temporary
  worktree and its FMUs built there with its own build;
- then the two are run alternately, ``--rounds`` times each (default 2: this, baseline, this,
  baseline), after one warm-up run of each (compile caches filled, files in the page cache),
  so that both see the same machine in the same minutes; the best of each is compared;
- this checkout once more under ``--profile`` (each FMU's share; the profiler uses the Python
  stepping path, so that run is slower), and the baseline too, for the cost per FMU call.

- this checkout with ``--no-scene --no-supervise`` too (alternating with the others): what the
  3-D scene and the supervised child cost.

Targets: at most 0.5x the baseline's wall time; the scene and the supervisor within 5 % of the
bare run (issue 27).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TARGET_RATIO = 0.5
BASELINE = "c54af15"
BARE = "this bare"
SCENE_TARGET = 0.05


def run(
    cosim: list[str], ssp: Path, out: Path, cwd: Path, env: dict[str, str], *extra: str
) -> tuple[float, dict]:
    t0 = time.perf_counter()
    subprocess.run(
        [*cosim, "--quiet", "run", str(ssp), "--seed", "1", "-o", str(out), *extra],
        check=True,
        stdout=subprocess.DEVNULL,
        cwd=cwd,
        env=env,
    )
    wall = time.perf_counter() - t0
    return wall, json.loads(out.with_name(out.stem + ".summary.json").read_text())


def checkout(commit: str, tmp: Path) -> tuple[Path, dict[str, str]] | None:
    """Build ``commit`` in a worktree; return it and the environment that runs it (None: cannot)."""
    tree = tmp / "baseline"
    try:
        subprocess.run(["git", "worktree", "add", "--detach", str(tree), commit], cwd=REPO, check=True,
                       capture_output=True)  # fmt: skip
    except (subprocess.CalledProcessError, FileNotFoundError) as e:
        print(f"  (no baseline: cannot check out {commit}: {e})")
        return None
    # its own sources on the path, this environment's packages; its caches in the temporary
    # folder, not the user's home
    env = dict(os.environ, PYTHONPATH=str(tree), XDG_CACHE_HOME=str(tmp / "cache"))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosim.cli.main", "build"], cwd=tree, env=env, check=True,
                   capture_output=True)  # fmt: skip
    print(f"  built {commit} in {time.perf_counter() - t0:.0f} s")
    return tree, env


def libcosim(ssp: Path) -> None:
    """Run the mission in OSP's libcosim (libcosimpy): wall time and the mission's outcome."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        print("  (libcosimpy is not installed: pip install libcosimpy)")
        return
    log_output_level(CosimLogLevel.ERROR)
    t0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(ssp))  # the step from the SSD's OSP annotation
    index = {s.name.decode(): s.index for s in ex.slave_infos()}

    def ref(comp: str, name: str) -> int:
        return next(v.reference for v in ex.slave_variables(index[comp]) if v.name.decode() == name)

    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    mission = index["mission"]
    finished, t = ref("mission", "finished"), 0
    while t < 14400:
        t += 100
        ex.simulate_until(int(t * 1e9))
        if obs.last_boolean_values(mission, [finished])[0]:
            break
    wall = time.perf_counter() - t0
    done = obs.last_boolean_values(mission, [ref("mission", "done")])[0]
    basket = obs.last_boolean_values(index["arm"], [ref("arm", "in_basket")])[0]
    outcome = f"done {done}, starfish in the basket {basket}, t = {t} s"
    print(f"  in libcosim (libcosimpy) {wall:10.2f} s wall  {outcome}")


def profile_table(ps: dict) -> None:
    """Print a profiled run's per-FMU cost."""
    print(f"  {'component':<20}{'wall s':>8}{'us/call':>10}{'ms/sim-s':>10}")
    sim = ps["sim_time_s"]
    total = 0.0
    for name, r in ps["profile"].items():
        total += r["seconds"]
        print(f"  {name:<20}{r['seconds']:>8.2f}{r['us_per_call']:>10.1f}{1e3 * r['seconds'] / sim:>10.3f}")
    print(f"  {'(all FMUs)':<20}{total:>8.2f}   of {ps['wall_time_s']:.2f} s stepping (the rest: master, "
          "transfer, MCAP, scene)")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", default=BASELINE, help="the commit to compare with ('' to skip)")
    ap.add_argument("--rounds", type=int, default=2, help="timed runs of each, alternating")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--no-libcosim", action="store_true", help="skip the run in OSP's libcosim")
    args = ap.parse_args()
    cosim = [sys.executable, "-m", "cosim.cli.main"]
    env = dict(os.environ)
    ssp = REPO / "scenarios" / "recovery.ssp"
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        print("recovery mission (scenarios/recovery.ssp, seed 1), surface to basket, scene and supervisor on")
        base = checkout(args.baseline, tmp) if args.baseline and shutil.which("git") else None
        try:
            sides: list[tuple[str, list[str], Path, Path, dict[str, str], tuple[str, ...]]] = [
                ("this", cosim, ssp, REPO, env, ()),
                # the same without the 3-D scene and the supervisor: what those two cost (issue 27: <= 5 %)
                (BARE, cosim, ssp, REPO, env, ("--no-scene", "--no-supervise")),
            ]
            if base is not None:
                tree, benv = base
                sides.append((args.baseline, cosim, tree / "scenarios" / "recovery.ssp", tree, benv, ()))
            walls: dict[str, list[float]] = {name: [] for name, *_ in sides}
            summaries: dict[str, dict] = {}
            for k in range(args.rounds + 1):  # round 0 warms up
                for name, cmd, system, cwd, e, extra in sides:
                    wall, s = run(cmd, system, tmp / f"{name.split()[0]}.mcap", cwd, e, *extra)
                    if k > 0:
                        walls[name].append(wall)
                    summaries[name] = s
            profiles = {}
            if not args.no_profile:
                for name, cmd, system, cwd, e, extra in sides:
                    if not extra:
                        profiles[name] = run(cmd, system, tmp / f"{name}-p.mcap", cwd, e, "--profile")[1]
        finally:
            if base is not None:
                subprocess.run(["git", "worktree", "remove", "--force", str(base[0])], cwd=REPO,
                               capture_output=True)  # fmt: skip
    for name, w in walls.items():
        s = summaries[name]
        print(f"  {name:<10} best {min(w):7.2f} s wall of {', '.join(f'{x:.2f}' for x in w)}; success "
              f"{s['success']}, {s['sim_time_s']:.0f} s simulated in {s.get('steps')} steps")  # fmt: skip
    cost = min(walls["this"]) / min(walls[BARE]) - 1
    ok = "met" if cost <= SCENE_TARGET else "MISSED"
    print(f"  the scene and the supervisor: {100 * cost:+.1f} % of the bare run's wall time "
          f"(target at most +{100 * SCENE_TARGET:.0f} %: {ok})")  # fmt: skip
    if base is not None:
        r = min(walls["this"]) / min(walls[args.baseline])
        ok = "met" if r <= TARGET_RATIO else "MISSED"
        print(f"  ratio this / {args.baseline}: {r:.2f}x (target at most {TARGET_RATIO}x: {ok})")
    if not args.no_libcosim:
        libcosim(ssp)
    for name, ps in profiles.items():
        print(f"profiled run of {name}: per FMU (do_step only), most expensive first")
        profile_table(ps)


if __name__ == "__main__":
    main()
