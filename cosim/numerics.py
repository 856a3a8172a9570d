"""The same seed, the same bits on any x86-64 machine: the numerical libraries' CPU choices pinned.

numpy's bundled OpenBLAS picks its kernels by the CPU it finds (``DYNAMIC_ARCH``: Haswell
kernels on AVX2 machines, SkylakeX kernels on AVX-512 ones), and numpy dispatches its own
loops (``exp``, ``sin``, reductions) by CPU feature too (X86_V3, X86_V4, AVX512_ICL,
AVX512_SPR); the kernels sum in different orders, so the last bits of a matrix product or an
exponential differ between an AMD EPYC and an Intel Xeon, and a mission's trajectory drifts
apart from there (measured: the grasp with OpenBLAS's Sandybridge kernels instead of the
Haswell ones differs from t = 0.5 s on). Before numpy is first imported, cosim asks both
libraries for the AVX2 (x86-64-v3) level wherever the CPU has it, and for one BLAS thread
(the matrices are 3x3 to 12x12: threads only cost). A user's own setting of these variables
wins. Not pinned, because it cannot be: the C library's ``libm`` (``exp``, ``sin`` of glibc
and of another libc may differ in the last bit) and pybullet's build.
"""

from __future__ import annotations

import os
import platform
import sys

__all__ = ["pin", "PINNED"]

#: numpy's dispatch targets above x86-64-v3: from numpy 2.4 on, and before it
_ABOVE_V3 = "X86_V4 AVX512_ICL AVX512_SPR"
_ABOVE_V3_OLD = "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"


def _numpy_targets() -> str:
    """Return the names numpy's dispatcher knows above x86-64-v3 (it warns of a name it does not)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        major, minor = (int(x) for x in version("numpy").split(".")[:2])
    except (PackageNotFoundError, ValueError):
        return _ABOVE_V3
    return _ABOVE_V3 if (major, minor) >= (2, 4) else _ABOVE_V3_OLD

#: what :func:`pin` set (for the summary); empty when the user had set it or nothing applied
PINNED: dict[str, str] = {}


def _x86_v3() -> bool:
    """Whether this CPU has AVX2 and FMA (x86-64-v3), as Linux reports it."""
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        return False
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    return {"avx2", "fma"} <= flags
    except OSError:
        pass
    return False


def pin() -> dict[str, str]:
    """Set the numerical libraries' CPU choices before numpy loads (no effect once it has)."""
    want = {"OPENBLAS_NUM_THREADS": "1"}
    if _x86_v3():
        want["OPENBLAS_CORETYPE"] = "Haswell"
        want["NPY_DISABLE_CPU_FEATURES"] = _numpy_targets()
    for k, v in want.items():
        if k not in os.environ:
            os.environ[k] = v
            PINNED[k] = v
    return dict(PINNED)


pin()  # on import: cosim/__init__ imports this module before anything that loads numpy
