"""What a campaign costs beyond its runs, and what Dask buys on this machine.

1. Overhead per case: a campaign of ``--trivial`` cases of a trivial system (the linear C
   FMU, 1 s simulated) on 2 local workers: wall time x workers / cases, against the same
   run done alone in a process (target: overhead under 0.5 s a case).
2. The driver's memory: its peak resident size for 1 000 and for 10 000 trivial cases
   (target: flat in the number of cases).
3. Dask: the grasp scenario, one varied parameter (3 levels) x 3 seeds, on a Dask cluster
   started apart (``dask scheduler`` and ``dask worker --nworkers 2 --nthreads 1`` on
   loopback) through ``--scheduler``, against ``--workers 1`` (target: at most 0.65x).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def campaign(toml: Path, out: Path, *args: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "cosim", "campaign", str(toml), "--out", str(out), *args],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=REPO,
    )
    return time.perf_counter() - t0


def driver_peak_mb(toml: Path, out: Path) -> tuple[float, float]:
    """Run the campaign with the driver in a child of its own; its peak RSS (MB) and wall."""
    code = (
        "import resource, sys, time\n"
        "from cosim.campaign import load_campaign, run\n"
        "t = time.perf_counter()\n"
        f"run(load_campaign({str(toml)!r}), {str(out)!r}, workers=2, progress=False)\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, time.perf_counter() - t)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=REPO)
    mb, wall = r.stdout.split()
    return float(mb), float(wall)


def trivial(tmp: Path, n: int) -> Path:
    fmu = REPO / "build" / "fmus" / "linear.fmu"
    f = tmp / f"trivial_{n}.toml"
    f.write_text(f'system = "{fmu.as_posix()}"\nseeds = {n}\nstop_time = 1.0\nkeep = "none"\n')
    return f


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trivial", type=int, default=1000)
    ap.add_argument("--skip-memory", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        # 1. overhead per case
        f = trivial(t, args.trivial)
        wall = campaign(f, t / "o1", "--workers", "2")
        rows = [json.loads(x) for x in (t / "o1" / "results.jsonl").read_text().splitlines()]
        run_s = sorted(r["wall_time_s"] for r in rows)[len(rows) // 2]
        per = wall * 2 / len(rows)
        print(f"Campaign overhead, {len(rows)} cases of the linear C FMU on 2 workers:")
        print(
            f"  {wall:.1f} s wall: {per * 1e3:.1f} ms of a worker per case, of which the run itself "
            f"{run_s * 1e3:.1f} ms (median): overhead {(per - run_s) * 1e3:.1f} ms a case "
            "(target < 500 ms; it includes the whole campaign's start, the worker spawns and the report)"
        )
        # 2. memory of the driver
        if not args.skip_memory:
            print("Driver memory (peak RSS of the driver process):")
            for n in (1000, 10000):
                mb, w = driver_peak_mb(trivial(t, n), t / f"m{n}")
                print(f"  {n:6d} cases: {mb:6.1f} MB, {w:6.1f} s")
        # 3. Dask against one worker, the grasp
        g = t / "grasp.toml"
        g.write_text(
            f'system = "{(REPO / "scenarios/grasp.ssp").as_posix()}"\nseeds = [1, 2, 3]\n'
            '[parameters]\n"ocean.current_deep" = [0.0, 0.15, 0.3]\n'
        )
        one = campaign(g, t / "w1", "--workers", "1")
        dask = shutil.which("dask", path=str(BIN)) or "dask"
        port = free_port()
        addr = f"tcp://127.0.0.1:{port}"
        sched = subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        work = subprocess.Popen(
            [dask, "worker", addr, "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            cwd=tmp,
        )
        try:
            from distributed import Client

            with Client(addr, timeout=30) as c:
                c.wait_for_workers(2, timeout=60)
            two = campaign(g, t / "dk", "--scheduler", addr)
        finally:
            for p in (work, sched):
                p.terminate()
            for p in (work, sched):
                p.wait(timeout=30)
        pool = campaign(g, t / "w2", "--workers", "2")
        print("Grasp, 3 levels x 3 seeds (9 cases):")
        print(
            f"  --workers 1: {one:.1f} s;  Dask, 2 worker processes (--scheduler): {two:.1f} s, "
            f"ratio {two / one:.2f} (target <= 0.65);  --workers 2: {pool:.1f} s, ratio {pool / one:.2f}"
        )
        print(f"  (cores: {os.cpu_count()})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
