"""``cosim validate``: static checks of systems and FMUs, all problems at once."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..contracts import validate
from ..replace import parse_replacements

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the ``validate`` subcommand."""
    p = sub.add_parser("validate", help="check systems or FMUs without running them (exit 1 on problems)")
    p.add_argument("systems", nargs="+", help="SYSTEM.ssp, folders, .ssd or .fmu files")
    p.add_argument("--format", choices=["text", "json"], default="text")
    p.add_argument(
        "--strict",
        action="store_true",
        help="treat a foreign file's schema problems and recoverable defects as errors",
    )
    p.add_argument(
        "--replace",
        action="append",
        default=[],
        metavar="COMP=OTHER.fmu",
        help="check OTHER.fmu in component COMP's slot (repeatable)",
    )
    p.add_argument(
        "--map",
        action="append",
        default=[],
        metavar="COMP=MAP.ssm",
        help="slot names -> the replacement's variable names (SSM, or JSON object)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate each file; print the report."""
    replace = parse_replacements(args.replace, args.map)
    reports = [validate(s, replace, strict=args.strict) for s in args.systems]
    if args.format == "json":
        data = [r.to_json() for r in reports]
        print(json.dumps(data[0] if len(data) == 1 else data, indent=2))
    else:
        for r in reports:
            print(r.to_text())
    return 0 if all(r.ok for r in reports) else 1
