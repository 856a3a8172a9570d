"""pybullet, imported without the build banner its C extension prints on import.

pybullet writes ``pybullet build time: ...`` straight to the process's file descriptors,
so it would land in the output of whatever master loads our FMUs; the import runs with
both descriptors pointed at /dev/null for that moment.
"""

from __future__ import annotations

import os
import sys


def _quiet_import():  # type: ignore[no-untyped-def]
    saved = []
    try:
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
        null = os.open(os.devnull, os.O_WRONLY)
        for fd in (1, 2):
            saved.append((fd, os.dup(fd)))
            os.dup2(null, fd)
        os.close(null)
    except OSError:  # no usable descriptors (an embedded interpreter): import as is
        pass
    try:
        import pybullet

        return pybullet
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


pb = _quiet_import()

__all__ = ["pb"]
