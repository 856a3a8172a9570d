"""The driver: every case not yet done, on an executor, each row recorded as it comes."""

from __future__ import annotations

import contextlib
import itertools
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ..errors import InputError
from .branching import execute_trunks
from .executors import LocalPool, dask_client, run_dask
from .report import report
from .results import Results
from .sampling import cases
from .study import Campaign, load_campaign

__all__ = ["run", "campaign"]


def _progress(total: int, initial: int) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency of the campaign extra
        return None
    return tqdm(total=total, initial=initial, unit="case", dynamic_ncols=True)


def run(
    c: Campaign,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: bool = False,
    resume: bool = False,
    progress: bool = True,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    limit: int | None = None,
) -> Path:
    """Run every case not yet done; return ``out``. ``limit`` stops after that many new cases."""
    out = Path(out).resolve()
    results = Results(out, resume)
    todo: Iterator[dict[str, Any]] = (x for x in cases(c) if x["case"] not in results.done)
    total = sum(1 for _ in cases(c))
    bar = _progress(total, len(results.done)) if progress else None
    ok = [0, 0]

    def finished(row: dict[str, Any]) -> None:
        results.add(row)
        ok[0] += bool(row["success"])
        ok[1] += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(success=f"{100 * ok[0] / ok[1]:.0f}%")
            if not row["success"]:
                vals = ", ".join(f"{k}={row[k]}" for k in (f.name for f in c.factors))
                where = f"seed {row['seed']}" + (f", {vals}" if vals else "")
                bar.write(f"failed {row['case']} ({where}): {row['failure']}")
        if on_row is not None:
            on_row(row)

    args = (str(c.system), str(out), c.keep, c.stop_time, c.step)
    if limit is not None:
        todo = itertools.islice(todo, limit)

    use_dask = bool(scheduler or dask_local)
    try:
        with (
            dask_client(scheduler, workers) if use_dask else contextlib.nullcontext() as client,
            LocalPool(workers or os.cpu_count() or 1) if not use_dask else contextlib.nullcontext() as pool,
        ):

            def execute(jobs: Iterator[dict[str, Any]], done: Callable[[dict[str, Any]], None]) -> None:
                if client is not None:
                    run_dask(jobs, args, done, client, workers)
                else:
                    assert pool is not None
                    pool.run(jobs, args, done)

            if c.branches:  # the trunks first (those not done yet), then every case from its trunk
                pending = list(todo)
                execute_trunks(c, out, pending, execute, bar)
                todo = iter(pending)
            execute(todo, finished)
    finally:
        if bar is not None:
            bar.close()
        results.close()
    report(out, c)
    return out


def campaign(
    path: str | Path,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: bool = False,
    resume: bool = False,
    progress: bool = True,
    keep: str | None = None,
    limit: int | None = None,
) -> Path:
    """Run the campaign file ``path`` (see the module docstring); return the results folder.

    ``keep`` (none | failed | all) overrides the file's; ``limit`` stops after that many new
    cases. Read the rows with :func:`read_results`.
    """
    c = load_campaign(path)
    if keep is not None:
        if keep not in ("none", "failed", "all"):
            raise InputError(f"keep={keep!r}: use none, failed or all.")
        c.keep = keep
    folder = Path(out) if out is not None else Path("runs") / "campaigns" / Path(path).stem
    return run(c, folder, workers=workers, scheduler=scheduler, dask_local=dask_local, resume=resume,
               progress=progress, limit=limit)  # fmt: skip
