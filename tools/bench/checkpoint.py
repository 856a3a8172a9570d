"""Checkpoints: what they cost, what branching a study buys, and a killed run going on.

1. The recovery (seed 1): wall time with a checkpoint at 5960 s (the end of the descent)
   and without; the checkpoint's size; going on from it in a new process.
2. The seabed study (scenarios/campaigns/recovery_seabed.toml, 48 cases): branched from its
   trunks, against the same cases flown from the surface (the file without its [branch]),
   both on 2 local workers, one after the other in this run. Target: at most 0.35x.
3. A supervised recovery killed with SIGKILL near t = 6000 s goes on from its rolling
   checkpoint (--checkpoint-every 100) to success, in one recording that is, message for
   message, the uninterrupted run's.

``--quick`` runs 1 and 3 only (2 takes about 20 minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SSP = REPO / "scenarios" / "recovery.ssp"
STUDY = REPO / "scenarios" / "campaigns" / "recovery_seabed.toml"
TARGET = 0.35


def cosim(*args: object, env: dict[str, str] | None = None) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cosim", "--quiet", *map(str, args)], check=True,
                   stdout=subprocess.DEVNULL, cwd=REPO, env=env)  # fmt: skip
    return time.perf_counter() - t0


def recovery(tmp: Path) -> None:
    print("1. the recovery (seed 1), with a checkpoint at the end of its descent")
    plain = cosim("run", SSP, "--seed", "1", "-o", tmp / "plain.mcap")
    with_cp = cosim("run", SSP, "--seed", "1", "-o", tmp / "a.mcap", "--checkpoint-at", "5960")
    cp = tmp / "a.t5960.checkpoint"
    on = cosim("run", SSP, "--from", cp, "-o", tmp / "b.mcap")
    from cosim.observers.compare import compare_recordings

    same = all(d.same for d in compare_recordings(tmp / "a.mcap", tmp / "b.mcap", since=5960.0))
    print(f"   from the surface: {plain:.1f} s; with the checkpoint: {with_cp:.1f} s "
          f"({100 * (with_cp / plain - 1):+.1f} %); checkpoint {cp.stat().st_size / 1e6:.2f} MB")
    print(f"   going on from it in a new process: {on:.1f} s ({on / plain:.2f}x the whole run), "
          f"every channel from 5960 s the same bits: {same}")  # fmt: skip


def study(tmp: Path) -> None:
    print("2. the seabed study: branched from its trunks, against the same cases from the surface")
    flat = tmp / "seabed_flat.toml"
    text = STUDY.read_text()
    head, _, rest = text.partition("[branch]")
    flat.write_text(head + "[parameters]" + rest.split("[parameters]", 1)[1])
    shutil.copy(STUDY, tmp / "seabed.toml")
    for f in (flat, tmp / "seabed.toml"):  # the relative paths of the file, from here
        f.write_text(f.read_text().replace('"../', f'"{(REPO / "scenarios").as_posix()}/'))
    branched = cosim("campaign", tmp / "seabed.toml", "--out", tmp / "branched", "--workers", "2")
    surface = cosim("campaign", flat, "--out", tmp / "surface", "--workers", "2")
    import pyarrow.parquet as pq

    a = pq.read_table(tmp / "branched" / "results.parquet").to_pylist()
    b = pq.read_table(tmp / "surface" / "results.parquet").to_pylist()
    trunks = (tmp / "branched" / "trunks" / "trunks.jsonl").read_text().splitlines()
    ratio = branched / surface
    verdict = "met" if ratio <= TARGET else "NOT met"
    print(f"   {len(a)} cases from {len(trunks)} trunks: {branched:.0f} s; surface: {surface:.0f} s; "
          f"ratio {ratio:.2f}x (target <= {TARGET}x: {verdict})")  # fmt: skip
    print(f"   successes: branched {sum(r['success'] for r in a)}/{len(a)}, "
          f"from the surface {sum(r['success'] for r in b)}/{len(b)}")  # fmt: skip


def killed(tmp: Path) -> None:
    print("3. a supervised recovery killed with SIGKILL near 6000 s, gone on from its rolling checkpoint")
    env = dict(os.environ)
    env.pop("COSIM_NO_SUPERVISE", None)
    out, cp = tmp / "k.mcap", tmp / "k.checkpoint"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim", "--quiet", "run", str(SSP), "--seed", "1", "-o", str(out),
         "--checkpoint-every", "100"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO,
    )  # fmt: skip
    t = 0.0
    while proc.poll() is None:
        time.sleep(0.1)
        try:
            t = json.loads(zipfile.ZipFile(cp).read("checkpoint.json"))["time"]
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            continue
        if t >= 6000.0:
            os.kill(proc.pid, signal.SIGKILL)
            break
    proc.wait()
    wall = cosim("run", SSP, "--from", cp, "-o", out, env=env)
    s = json.loads(out.with_name("k.summary.json").read_text())
    from cosim.observers.compare import compare_recordings

    same = all(d.same for d in compare_recordings(tmp / "a.mcap", out)) if (tmp / "a.mcap").exists() else None
    print(f"   killed (exit {proc.returncode}) after the checkpoint at {t:g} s; gone on in {wall:.1f} s: "
          f"success {s['success']}, one recording, the same bits as the uninterrupted run: {same}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="leave out the study (2)")
    args = ap.parse_args()
    if not SSP.exists():
        print("scenarios/recovery.ssp is not built: run `make fmus` first")
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="cosim-bench-cp-"))
    try:
        recovery(tmp)
        if not args.quick:
            study(tmp)
        killed(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
