"""Executors: where the cases run. Local worker processes, or a Dask cluster.

Both take an iterator of cases, the arguments of :func:`~cosim.campaign.case.run_case` and
a callback for each finished row. A worker that dies costs its case one retry, then a crash
row; the others are not disturbed.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .case import base_row, run_case
from .results import METRICS

__all__ = ["LocalPool", "run_pool", "run_dask", "dask_client", "crash_row"]


def crash_row(case: dict[str, Any], why: str) -> dict[str, Any]:
    """Return the row of a case whose worker died on it (or on which cosim itself failed)."""
    row = base_row(case)
    row.update(success=False, failure=f"crash: {why}", failure_code=None, phase_reached=None)
    row.update(sim_time_s=None, wall_time_s=None)
    row.update(dict.fromkeys(METRICS))
    return row


def _worker(conn: Any, parent: int) -> None:
    """Run, as a pool worker, the cases the driver sends, until it says stop or goes away."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver decides what an interrupt stops

    def watch() -> None:  # the driver killed (SIGKILL): do not run on as an orphan
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, daemon=True).start()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        try:
            row = run_case(*msg)
        except Exception as e:  # run_case turns a failed run into a row; this is cosim's own bug
            row = {"__error__": f"{type(e).__name__}: {e}"}
        try:
            conn.send(row)
        except (BrokenPipeError, OSError):
            return


def _exit_text(code: int | None) -> str:
    import signal

    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


class LocalPool:
    """Local worker processes (spawned), one case each at a time, kept for every batch it runs.

    Each worker has its own pipe, so a worker that dies (a segfault in an FMU, the OOM
    killer) is known to have died on its case: that case runs once more on a fresh worker,
    and if it kills that one too it is recorded as a crash. The others are not disturbed.
    A branched study runs its trunks and then its cases on the same workers, which have
    loaded the system once.
    """

    def __init__(self, workers: int) -> None:
        import multiprocessing as mp

        self._ctx = mp.get_context("spawn")
        self.workers = workers
        self._idle: list[tuple[Any, Any]] = []
        self._busy: dict[Any, tuple[Any, dict]] = {}  # connection -> (process, case)
        self._started = False

    def _spawn(self) -> tuple[Any, Any]:
        mine, theirs = self._ctx.Pipe()
        proc = self._ctx.Process(
            target=_worker, args=(theirs, os.getpid()), daemon=True, name="cosim-campaign"
        )
        proc.start()
        theirs.close()
        return proc, mine

    def run(self, todo: Iterator[dict], args: tuple, finished: Callable) -> None:
        """Run every case of ``todo``; call ``finished`` with each row as it comes."""
        from multiprocessing.connection import wait

        if not self._started:
            self._idle.extend(self._spawn() for _ in range(self.workers))
            self._started = True
        attempts: dict[str, int] = {}
        retry: list[dict] = []
        idle, busy = self._idle, self._busy
        exhausted = False
        while True:
            while idle and not exhausted:
                case = retry.pop() if retry else next(todo, None)
                if case is None:
                    exhausted = True
                    break
                proc, conn = idle.pop()
                conn.send((args[0], case, *args[1:]))
                busy[conn] = (proc, case)
            if not busy:
                break
            ready = wait([*busy, *(p.sentinel for p, _ in busy.values())])
            for conn in list(busy):
                proc, case = busy[conn]
                row = None
                if conn in ready or proc.sentinel in ready:
                    try:
                        if conn.poll():
                            row = conn.recv()
                    except (EOFError, OSError):
                        row = None
                    if row is None and proc.is_alive():
                        continue  # woken by another worker
                else:
                    continue
                del busy[conn]
                if row is not None:
                    idle.append((proc, conn))
                    if "__error__" in row:
                        finished(crash_row(case, f"cosim failed in the worker: {row['__error__']}"))
                    else:
                        finished(row)
                    continue
                proc.join(1.0)
                why = _exit_text(proc.exitcode)
                conn.close()
                idle.append(self._spawn())
                attempts[case["case"]] = attempts.get(case["case"], 0) + 1
                if attempts[case["case"]] >= 2:
                    finished(crash_row(case, f"the worker process died twice on this case ({why})"))
                else:
                    retry.append(case)
                    exhausted = False

    def close(self) -> None:
        """Stop the workers: those idle are told to, those still busy (an interrupt) are terminated."""
        idle, busy = self._idle, self._busy
        for proc, conn in [*idle, *((p, c) for c, (p, _) in busy.items())]:
            if conn in busy or not proc.is_alive():
                proc.terminate()  # an interrupted case: it runs again on --resume
            else:
                try:
                    conn.send(None)
                except OSError:
                    proc.terminate()
        for proc, conn in [*idle, *((p, c) for c, (p, _) in busy.items())]:
            proc.join(2.0)
            if proc.is_alive():
                proc.kill()
            conn.close()
        idle.clear()
        busy.clear()

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_pool(todo: Iterator[dict], args: tuple, finished: Callable, workers: int) -> None:
    """Run ``todo`` on a :class:`LocalPool` of ``workers`` made for it."""
    with LocalPool(workers) as pool:
        pool.run(todo, args, finished)


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """Yield a Dask client: of an existing scheduler (any deployment), or of a LocalCluster made here.

    Dask's statistical profiler samples every task's stack every 10 ms from the worker's
    event loop; on a simulation that costs about a tenth of its time: paused while the
    client is held, resumed after (the workers may be shared).
    """
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True)
        client = Client(cluster)
    paused: dict[str, list[str]] = {}
    try:
        with contextlib.suppress(Exception):
            paused = client.run(_profiler, False)
        yield client
    finally:
        if paused:
            with contextlib.suppress(Exception):
                client.run(_profiler, True)
        client.close()
        if cluster is not None:
            cluster.close()


def run_dask(todo: Iterator[dict], args: tuple, finished: Callable, client: Any, workers: int | None) -> None:
    """Run the cases on a Dask client, a few more in flight than there are workers.

    A case that starts from a checkpoint gets the file's bytes (scattered once to every
    worker), so the workers need not see the driver's folder.
    """
    from distributed import as_completed

    n = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
    pending = as_completed()
    futures: dict[Any, dict] = {}
    blobs: dict[str, Any] = {}

    def submit(case: dict) -> None:
        extra = {}
        start = case.get("start_from")
        if start is not None and case.get("kind") != "trunk":
            if start not in blobs:
                blobs[start] = client.scatter(Path(start).read_bytes(), broadcast=True)
            extra["checkpoint"] = blobs[start]
            case = {k: v for k, v in case.items() if k != "start_from"}
        fut = client.submit(
            run_case, args[0], case, *args[1:], key=f"case-{case['case']}", retries=1, pure=False, **extra
        )
        futures[fut] = case
        pending.add(fut)

    for case in itertools.islice(todo, 2 * n):
        submit(case)
    for fut in pending:
        case = futures.pop(fut)
        try:
            finished(fut.result())
        except Exception as e:  # a worker killed twice on it (KilledWorker) or lost
            finished(crash_row(case, f"{type(e).__name__}: {e}"))
        nxt = next(todo, None)
        if nxt is not None:
            submit(nxt)


def _profiler(on: bool, dask_worker: Any = None) -> list[str]:
    """Stop (or restart) a Dask worker's profiling callbacks; return their names."""
    names = []
    for name, cb in getattr(dask_worker, "periodic_callbacks", {}).items():
        if name.startswith("profile"):
            cb.start() if on else cb.stop()
            names.append(name)
    return names
