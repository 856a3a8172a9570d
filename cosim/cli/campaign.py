"""``cosim campaign``: many variants of one system, in parallel, and what they say.

``cosim campaign FILE.toml`` runs every case of the campaign file (see
:mod:`cosim.campaign` for its format) on a local process pool (``--workers``, default the
core count) or on Dask: ``--scheduler tcp://HOST:PORT`` submits to a scheduler started
apart (``dask scheduler``, dask-jobqueue, any deployment whose workers can import cosim
and see the files), ``--dask local`` starts a LocalCluster. Results go to ``--out``
(default ``runs/campaigns/<file stem>``) as cases finish; ``--resume`` continues a
campaign that was stopped. ``cosim campaign --report DIR`` rebuilds the report.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

from ..errors import UsageError

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the ``campaign`` subcommand."""
    p = sub.add_parser(
        "campaign",
        help="run a campaign file (parameters x seeds x faults) on a process pool or Dask",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument("file", nargs="?", type=Path, help="the campaign file (.toml)")
    ex = p.add_mutually_exclusive_group()
    ex.add_argument("--workers", "-j", type=int, help="local worker processes (default: the core count)")
    ex.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://127.0.0.1:8786")
    ex.add_argument("--dask", choices=["local"], help="start a Dask LocalCluster (--dask local)")
    p.add_argument("--out", type=Path, help="the results folder (default: runs/campaigns/<file stem>)")
    p.add_argument("--resume", action="store_true", help="skip the cases the results folder already holds")
    p.add_argument("--keep", choices=["none", "failed", "all"], help="recordings kept (default: the file's)")
    p.add_argument("--limit", type=int, help="stop after this many new cases (a partial campaign)")
    p.add_argument("--seeds", metavar="SPEC", help="the seeds, instead of the file's: a count (20), a range "
                   "(101-200) or a list (11,21-40)")  # fmt: skip
    p.add_argument(
        "--report", type=Path, metavar="DIR", help="rebuild DIR/report.md from DIR/results.parquet and stop"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run (or report) the campaign; print where the report is."""
    from ..campaign import load_campaign, main_report
    from ..campaign import run as run_campaign

    if args.report is not None:
        if not (args.report / "results.parquet").is_file():
            raise UsageError(
                f"'{args.report}' holds no results.parquet; give the --out folder of a campaign."
            )
        print(main_report(args.report, args.file))
        return 0
    if args.file is None:
        raise UsageError("cosim campaign needs a campaign file (FILE.toml), or --report DIR.")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: give at least 1.")
    c = load_campaign(args.file)
    if args.seeds:
        from ..campaign.study import parse_seeds

        c.seeds = parse_seeds(args.seeds)
    if args.keep:
        c.keep = args.keep
    out = args.out or Path("runs") / "campaigns" / args.file.stem

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)  # a killed campaign closes its files too
    try:
        folder = run_campaign(
            c,
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            dask_local=args.dask == "local",
            resume=args.resume,
            progress=not args.quiet,
            limit=args.limit,
        )
    except KeyboardInterrupt:
        print(
            f"cosim campaign: stopped; every finished case is in {_shown(out / 'results.parquet')}. "
            f"Continue with: cosim campaign {args.file} --out {out} --resume",
            file=sys.stderr,
        )
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    from ..campaign import read_results

    rows = read_results(folder).to_pylist()
    ok = sum(bool(r["success"]) for r in rows)
    print(f"{ok}/{len(rows)} cases succeeded; report: {_shown(folder / 'report.md')}")
    return 0


def _shown(p: Path) -> str:
    """Return the path relative to the working directory when it is below it."""
    try:
        return str(p.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(p)
