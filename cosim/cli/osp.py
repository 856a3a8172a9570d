"""``cosim export-osp``: write a system as OSP's system structure, for libcosim and OSP tools."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..osp.export import export_osp

__all__ = ["register", "run"]


def register(sub: Any) -> None:
    """Add the ``export-osp`` subcommand."""
    p = sub.add_parser(
        "export-osp",
        help="write a system (.ssp, folder, .ssd) as an OspSystemStructure.xml with its FMUs and their "
        "OSP-IS model descriptions (libcosim runs it)",
    )
    p.add_argument("system", help="SYSTEM.ssp, a folder with SystemStructure.ssd, or the .ssd")
    p.add_argument("out", type=Path, help="the folder to write (OspSystemStructure.xml, fmus/)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Export; print what the OSP format cannot hold."""
    path, notes = export_osp(args.system, args.out)
    for n in notes:
        print(f"note: {n}")
    print(f"wrote {path} (run it with libcosim, or `cosim run {path.parent}`)")
    return 0
