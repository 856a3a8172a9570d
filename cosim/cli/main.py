"""The ``cosim`` command: one module per subcommand, each a thin layer over the API."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from typing import Any

from .. import __version__
from .exits import execute

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    from . import build, campaign, inspect, osp, plot, run, validate

    p = argparse.ArgumentParser(
        prog="cosim",
        description="Run, inspect and validate FMI/SSP co-simulations.",
        epilog="Exit codes: 0 ok, 1 the simulation or validation found a problem, 2 bad usage "
        "or unreadable input, 3 an FMU cannot be loaded on this machine.",
    )
    p.add_argument("--version", action="version", version=f"cosim {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks and FMU debug logging")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar, warnings only")
    # the same switches after the subcommand (`cosim run X --debug`), without overriding the
    # global ones when they are not given there
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    common.add_argument(
        "--quiet", "-q", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS
    )
    sub = _WithParents(p.add_subparsers(dest="command", required=True, metavar="COMMAND"), [common])
    for mod in (run, validate, inspect, build, plot, campaign, osp):
        mod.register(sub)
    return p


class _WithParents:
    """A subparsers action whose every subcommand also takes the global switches."""

    def __init__(self, action: Any, parents: list[argparse.ArgumentParser]) -> None:
        self.action = action
        self.parents = parents

    def add_parser(self, name: str, **kw: Any) -> argparse.ArgumentParser:
        kw["parents"] = [*kw.get("parents", []), *self.parents]
        parser: argparse.ArgumentParser = self.action.add_parser(name, **kw)
        return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cosim`` console script; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    level = logging.DEBUG if args.debug else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not args.debug:
        logging.getLogger("cosim.fmu").setLevel(logging.ERROR)
    return execute(lambda: args.func(args), args)


if __name__ == "__main__":
    sys.exit(main())
