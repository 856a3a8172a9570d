"""``cosim build``: build every ``fmus_src/<name>/`` into an FMU and pack ``scenarios/<name>.ssp``.

The contract with an FMU folder is one file: ``build.py``, run as
``python build.py --out DIR``, which writes ``DIR/<name>.fmu``. A folder is rebuilt
only when a file in it (or in the shared folders given by ``--depends``) is newer
than its FMU.
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fmi import load_model
from ..osp.export import ship_description
from ..ssp.ssd import read_ssd

__all__ = ["register", "build_fmus", "pack_scenario"]

_EPOCH = (1980, 1, 1, 0, 0, 0)


def register(sub: Any) -> None:
    """Add the ``build`` subcommand."""
    p = sub.add_parser("build", help="build fmus_src/* into FMUs and pack scenarios/*.ssp")
    p.add_argument("--fmus", type=Path, default=Path("fmus_src"), help="folder of FMU sources")
    p.add_argument("--scenarios", type=Path, default=Path("scenarios"), help="folder of scenario sources")
    p.add_argument("--out", type=Path, default=Path("build/fmus"), help="where FMUs are written")
    p.add_argument(
        "--depends",
        type=Path,
        action="append",
        default=None,
        help="shared source folders whose changes rebuild every FMU (default: components, fmus_src/common)",
    )
    p.add_argument("--force", action="store_true", help="rebuild everything")
    p.set_defaults(func=run)


def _newest(paths: list[Path]) -> float:
    t = 0.0
    for p in paths:
        if p.is_file():
            t = max(t, p.stat().st_mtime)
        elif p.is_dir():
            for f in p.rglob("*"):
                if f.is_file() and "__pycache__" not in f.parts:
                    t = max(t, f.stat().st_mtime)
    return t


def build_fmus(src: Path, out: Path, depends: list[Path], force: bool = False) -> list[Path]:
    """Build each FMU folder of ``src`` that has a ``build.py``; return the FMUs."""
    folders = sorted(d for d in src.iterdir() if (d / "build.py").is_file()) if src.is_dir() else []
    out.mkdir(parents=True, exist_ok=True)
    shared = _newest(depends)

    def one(d: Path) -> Path:
        fmu = out / f"{d.name}.fmu"
        if not force and fmu.exists() and fmu.stat().st_mtime >= max(shared, _newest([d])):
            return fmu
        proc = subprocess.run(
            [sys.executable, str(d / "build.py"), "--out", str(out.resolve())], capture_output=True, text=True
        )
        if proc.returncode != 0:
            raise InputError(
                f"Building the FMU in '{d}' failed (exit {proc.returncode}):\n{proc.stderr.strip()[-3000:]}"
            )
        if not fmu.exists():
            raise InputError(f"'{d}/build.py' ran but did not write '{fmu}'.")
        return fmu

    with ThreadPoolExecutor(max_workers=2) as pool:
        built = list(pool.map(one, folders))
    for d, fmu in zip(folders, built, strict=True):  # each FMU carries its OSP-IS description
        own = d / "OspModelDescription.xml"  # written by hand, else derived from the FMU's variables
        ship_description(fmu, load_model(fmu), own.read_text() if own.is_file() else None)
    return built


def pack_scenario(folder: Path, fmus: Path, target: Path) -> Path:
    """Zip a scenario folder into an .ssp, adding the FMUs its SSD refers to from ``fmus``."""
    ssd = read_ssd(folder)
    entries: dict[str, bytes] = {}
    for f in sorted(folder.rglob("*")):
        if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".md":
            entries[f.relative_to(folder).as_posix()] = f.read_bytes()

    def sources(system: Any) -> list[str]:
        out = [c.source for c in system.components]
        for s in system.systems:
            out += sources(s)
        return out

    for src in sources(ssd.system):
        if src in entries:
            continue
        fmu = fmus / Path(src).name
        if not fmu.exists():
            raise InputError(
                f"Scenario '{folder.name}' uses '{src}', but '{fmu}' was not built. Is there a "
                f"fmus_src/{Path(src).stem}/build.py?"
            )
        entries[src] = fmu.read_bytes()
        desc = fmu.parent / f"{load_model(fmu).model_name}_OspModelDescription.xml"
        if desc.is_file():  # where libcosim looks for it: beside the FMU
            entries[str(Path(src).parent / desc.name)] = desc.read_bytes()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for arc in sorted(entries):
            info = zipfile.ZipInfo(arc, _EPOCH)
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, entries[arc])
    target.write_bytes(buf.getvalue())
    return target


def run(args: argparse.Namespace) -> int:
    """Build the FMUs, then the scenarios."""
    depends = args.depends if args.depends is not None else [Path("components"), args.fmus / "common"]
    fmus = build_fmus(args.fmus, args.out, depends, args.force)
    print(f"{len(fmus)} FMU(s) in {args.out}")
    if args.scenarios.is_dir():
        for d in sorted(args.scenarios.iterdir()):
            if (d / "SystemStructure.ssd").is_file():
                ssp = pack_scenario(d, args.out, args.scenarios / f"{d.name}.ssp")
                print(f"packed {ssp}")
    return 0
