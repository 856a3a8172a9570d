"""Fetch what the peer masters need beyond PyPI: ecos (ecospy) needs Intel TBB's runtime.

``python tools/peers.py DIR`` downloads Debian's ``libtbb12`` and ``libtbbmalloc2`` packages
(``apt-get download``, no root needed) and unpacks their libraries into ``DIR``; the tests
that run our scenarios in ecos put ``DIR/usr/lib/x86_64-linux-gnu`` on LD_LIBRARY_PATH. It
does nothing when the system has libtbb already, and says so (without failing) when apt is
not there: those tests then say what is missing.
"""

from __future__ import annotations

import ctypes.util
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

PACKAGES = ("libtbb12", "libtbbmalloc2")


def main() -> int:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else ".venv/peers").resolve()
    if ctypes.util.find_library("tbb"):
        print("peers: the system has libtbb already")
        return 0
    if (out / "usr/lib/x86_64-linux-gnu/libtbb.so.12").exists():
        return 0
    if not (shutil.which("apt-get") and shutil.which("dpkg-deb")):
        print("peers: no apt-get/dpkg-deb to fetch libtbb12 (ecos's runtime): apt-get install libtbb12")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run(["apt-get", "download", *PACKAGES], cwd=tmp, capture_output=True, text=True)
        if proc.returncode != 0:
            print(f"peers: apt-get download {' '.join(PACKAGES)} failed: {proc.stderr.strip()[-300:]}")
            return 0
        for deb in Path(tmp).glob("*.deb"):
            subprocess.run(["dpkg-deb", "-x", str(deb), str(out)], check=True)
    print(f"peers: libtbb unpacked into {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
