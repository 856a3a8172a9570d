"""Build a C FMU: compile its sources with the system compiler and zip it reproducibly.

The FMI headers come from fmpy's ``c-code`` folder, so no extra download is needed.
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy

REPO = Path(__file__).resolve().parents[2]
_EPOCH = (1980, 1, 1, 0, 0, 0)


def fmi_headers() -> Path:
    """Return the folder holding fmi2Functions.h and fmi3Functions.h."""
    return Path(fmpy.__file__).parent / "c-code"


def compile_shared(
    sources: list[Path],
    output: Path,
    include: list[Path] | None = None,
    defines: dict[str, str] | None = None,
    link: list[str] | None = None,
    executable: bool = False,
    flags: list[str] | None = None,
) -> Path:
    """Compile ``sources`` into the shared library (or, with ``executable``, program) ``output``."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("No C compiler found: install gcc (Debian: apt-get install gcc).")
    # fmus_src/common: the shared headers of cosim's own C FMUs (fmu_state.h)
    inc = [f"-I{p}" for p in [fmi_headers(), REPO / "fmus_src" / "common", *(include or [])]]
    dfs = [f"-D{k}={v}" for k, v in (defines or {}).items()]
    cmd = [
        cc,
        *([] if executable else ["-shared", "-fPIC"]),
        "-O2",
        "-std=c99",
        "-Wall",
        *(flags or []),
        *inc,
        *dfs,
        *map(str, sources),
        "-o",
        str(output),
        *(link or []),
        "-lm",
    ]
    subprocess.run(cmd, check=True)
    return output


def pack(
    out: Path,
    model_description: bytes,
    binary: Path,
    model_identifier: str,
    fmi_major: int = 2,
    sources: list[Path] | None = None,
) -> Path:
    """Zip a modelDescription, a binary and optional sources into an FMU at ``out``."""
    platform = fmpy.platform if fmi_major < 3 else fmpy.platform_tuple
    entries = [
        ("modelDescription.xml", model_description),
        (f"binaries/{platform}/{model_identifier}{fmpy.sharedLibraryExtension}", binary.read_bytes()),
    ]
    for s in sources or []:
        entries.append((f"sources/{s.name}", s.read_bytes()))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for arc, data in entries:
            info = zipfile.ZipInfo(arc, _EPOCH)
            info.external_attr = (0o755 if arc.startswith("binaries/") else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, data)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(buf.getvalue())
    return out


def build_c_fmu(
    folder: Path, model_identifier: str, sources: list[Path], out_dir: Path, fmi_major: int = 2
) -> Path:
    """Compile and pack the C FMU in ``folder`` (its modelDescription.xml beside the sources)."""
    with tempfile.TemporaryDirectory() as tmp:
        lib = compile_shared(sources, Path(tmp) / f"{model_identifier}{fmpy.sharedLibraryExtension}")
        md = (folder / "modelDescription.xml").read_bytes()
        return pack(out_dir / f"{model_identifier}.fmu", md, lib, model_identifier, fmi_major, sources)


def main(folder: Path, model_identifier: str, sources: list[Path], fmi_major: int = 2) -> None:
    """Command-line entry used by a C FMU folder's ``build.py``."""
    ap = argparse.ArgumentParser(description=f"Build the C FMU {model_identifier}")
    ap.add_argument("--out", type=Path, default=REPO / "build" / "fmus")
    args = ap.parse_args()
    print(build_c_fmu(folder, model_identifier, sources, args.out, fmi_major))
    sys.stdout.flush()
