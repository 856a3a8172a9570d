"""The full recovery mission, surface to basket: wall time against the 20 s target and against
the same mission at the commit before the C-FMU work (issue 15), and where the time goes.

Runs of scenarios/recovery.ssp with seed 1, as the user runs it (``cosim run``):

- this checkout, plain (the headline figure) and profiled (each FMU's share; the profiler
  uses the Python stepping path, so that run is slower);
- the pre-work commit (``--baseline``, default f97ebb3): checked out into a temporary
  worktree, its FMUs built there with its own build (fresh), then its mission run twice
  back to back: the first run includes what that commit did on the host at run time (it
  compiled its CasADi steps into a cache), the second runs from that cache.

Targets: at most 20 s, and at most 0.45x the pre-work commit's wall time.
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
TARGET_S = 20.0
TARGET_RATIO = 0.45
BASELINE = "f97ebb3"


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


def baseline(commit: str, tmp: Path) -> tuple[float, float, dict] | None:
    """Build the pre-work commit in a worktree and run its mission twice; None if not possible."""
    tree = tmp / "baseline"
    try:
        subprocess.run(["git", "worktree", "add", "--detach", str(tree), commit], cwd=REPO, check=True,
                       capture_output=True)  # fmt: skip
    except (subprocess.CalledProcessError, FileNotFoundError) as e:
        print(f"  (no baseline: cannot check out {commit}: {e})")
        return None
    try:
        # its own sources on the path, this environment's packages; its run-time compile cache
        # in the temporary folder, not the user's home
        env = dict(
            os.environ, PYTHONPATH=str(tree), XDG_CACHE_HOME=str(tmp / "cache"), COSIM_NO_SUPERVISE="1"
        )
        cosim = [sys.executable, "-m", "cosim.cli.main"]
        t0 = time.perf_counter()
        subprocess.run([*cosim, "build"], cwd=tree, env=env, check=True, capture_output=True)
        print(f"  built {commit} fresh in {time.perf_counter() - t0:.0f} s")
        ssp = tree / "scenarios" / "recovery.ssp"
        first, s1 = run(cosim, ssp, tmp / "base1.mcap", tree, env)
        second, s2 = run(cosim, ssp, tmp / "base2.mcap", tree, env)
        if not (s1["success"] and s2["success"]):
            print(f"  (the baseline mission failed: {s1.get('failure')} / {s2.get('failure')})")
        return first, second, s2
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=REPO, capture_output=True)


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--baseline", default=BASELINE, help="the commit to compare with ('' to skip)")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--no-libcosim", action="store_true", help="skip the run in OSP's libcosim")
    args = ap.parse_args()
    cosim = [sys.executable, "-m", "cosim.cli.main"]
    env = dict(os.environ)
    ssp = REPO / "scenarios" / "recovery.ssp"
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        print("recovery mission (scenarios/recovery.ssp, seed 1), surface to basket")
        base = baseline(args.baseline, tmp) if args.baseline and shutil.which("git") else None
        wall, s = run(cosim, ssp, tmp / "plain.mcap", REPO, env)
        ps = None
        if not args.no_profile:
            _, ps = run(cosim, ssp, tmp / "profiled.mcap", REPO, env, "--profile")
    print(f"  success                  {s['success']}")
    print(f"  simulated                {s['sim_time_s']:10.1f} s")
    rtf = s["real_time_factor"]
    print(f"  stepping (engine)        {s['wall_time_s']:10.2f} s wall  ({rtf:.0f}x real time)")
    print(f"  whole command            {wall:10.2f} s wall  (start-up, FMU loading, summary included)")
    met = "met" if wall <= TARGET_S else "MISSED"
    print(f"  against the {TARGET_S:.0f} s target  {wall / TARGET_S:10.2f}x  ({met})")
    if base is not None:
        first, second, bs = base
        print(f"  {args.baseline} first run   {first:10.2f} s wall  (compiles its CasADi steps on the host)")
        print(f"  {args.baseline} second run  {second:10.2f} s wall  (stepping {bs['wall_time_s']:.2f} s)")
        for what, b in (("first", first), ("second", second)):
            r = wall / b
            ok = "met" if r <= TARGET_RATIO else "MISSED"
            print(f"  ratio to its {what:<6} run   {r:10.2f}x  (target {TARGET_RATIO}x: {ok})")
    if not args.no_libcosim:
        libcosim(ssp)
    if ps is not None:
        print("profiled run: per FMU (do_step only), most expensive first")
        print(f"  {'component':<20}{'wall s':>8}{'us/step':>10}{'ms/sim-s':>10}")
        sim = ps["sim_time_s"]
        total = 0.0
        for name, r in ps["profile"].items():
            total += r["seconds"]
            print(
                f"  {name:<20}{r['seconds']:>8.2f}{r['us_per_call']:>10.1f}{1e3 * r['seconds'] / sim:>10.3f}"
            )
        rest = "(the rest: master, transfer, MCAP)"
        print(f"  {'(all FMUs)':<20}{total:>8.2f}   of {ps['wall_time_s']:.2f} s stepping {rest}")


if __name__ == "__main__":
    main()
