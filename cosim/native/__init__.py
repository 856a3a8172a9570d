"""The native part of cosim: the stepping kernel (and the isolation proxy), in C.

It is compiled when cosim is installed (``setup.py``: ``cosim/native/_native*.so``), so a
run never needs a compiler and writes nothing outside its outputs. A source checkout
used without installing (or whose library is older than its sources) compiles it once
into ``$XDG_CACHE_HOME/cosim`` instead. Set ``COSIM_NATIVE=0`` to use the pure-Python
loop; it is also used, with a warning, when neither is possible.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from ctypes import POINTER, Structure, c_double, c_int32, c_int64, c_uint8, c_void_p
from pathlib import Path
from typing import Any

__all__ = [
    "Group",
    "SlaveEntry",
    "Result",
    "Loop",
    "RUN_ALL",
    "RUN_FAILED",
    "RUN_TERMINATED",
    "RUN_LOOK",
    "RUN_STOP",
    "load_kernel",
    "native_library_path",
    "E_F64",
    "E_I32",
    "E_BOOL_I32",
    "E_BOOL_U8",
    "E_BOOL_I8",
    "E_I64",
]

log = logging.getLogger(__name__)

E_F64, E_I32, E_BOOL_I32, E_BOOL_U8, E_BOOL_I8, E_I64 = range(6)
W_NAMES = ("set", "step", "get")


class Group(Structure):
    """``group_t`` of kernel.c."""

    _fields_ = [
        ("fn", c_void_p),
        ("elem", c_int32),
        ("sig", c_int32),
        ("n", c_int64),
        ("vr", c_void_p),
        ("buf", c_void_p),
        ("idx", c_void_p),
        ("a", c_void_p),
        ("b", c_void_p),
        ("identity", c_int32),
        ("nvr", c_int32),
        ("cache", c_int32),
        ("primed", c_int32),
    ]


class SlaveEntry(Structure):
    """``slave_t`` of kernel.c."""

    _fields_ = [
        ("comp", c_void_p),
        ("do_step", c_void_p),
        ("abi", c_int32),
        ("decimation", c_int32),
        ("n_in", c_int64),
        ("inp", POINTER(Group)),
        ("n_out", c_int64),
        ("out", POINTER(Group)),
    ]


class Loop(Structure):
    """``loop_t`` of kernel.c: what :func:`cosim_run` does after each base step."""

    _fields_ = [
        ("n_checked", c_int64),
        ("idx", c_void_p),
        ("lo", c_void_p),
        ("hi", c_void_p),
        ("m", c_int64),
        ("ticks", c_void_p),
        ("times", c_void_p),
        ("snap_r", c_void_p),
        ("n_r", c_int64),
        ("snap_i", c_void_p),
        ("n_i", c_int64),
        ("snap_b", c_void_p),
        ("n_b", c_int64),
        ("stop_sig", c_int32),
        ("pad", c_int32),
        ("stop_slot", c_int64),
        ("beacon_tick", c_void_p),
        ("beacon_time", c_void_p),
    ]


#: why :func:`cosim_run` returned (kernel.c)
RUN_ALL, RUN_FAILED, RUN_TERMINATED, RUN_LOOK, RUN_STOP = range(5)


class Result(Structure):
    """``result_t`` of kernel.c."""

    _fields_ = [
        ("index", c_int32),
        ("what", c_int32),
        ("group", c_int32),
        ("status", c_int32),
        ("terminated", c_int32),
        ("pad", c_int32),
    ]


_KERNEL: ctypes.CDLL | bool | None = None

#: bumped whenever a structure shared with Python changes; the library must agree
ABI = 9
_SOURCES = ("kernel.c", "isolate.c", "sandbox.c")


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cosim"


def load_kernel() -> ctypes.CDLL | None:
    """Return the compiled kernel, building it if needed; None if it cannot be had."""
    global _KERNEL
    if _KERNEL is not None:
        return _KERNEL if isinstance(_KERNEL, ctypes.CDLL) else None
    if os.environ.get("COSIM_NATIVE", "1") == "0":
        _KERNEL = False
        return None
    k = _installed()
    if k is None:
        k = _compiled()
    if k is None:
        _KERNEL = False
        return None
    _declare(k)
    _KERNEL = k
    return k


def native_library_path() -> Path | None:
    """Return the file of the native library this process uses (a sandboxed worker preloads it)."""
    k = load_kernel()
    if k is None:
        return None
    return Path(k._name)


def _installed() -> ctypes.CDLL | None:
    """Return the library built at install time, if it is there and of this ABI."""
    for lib in sorted(Path(__file__).parent.glob("_native*.so")):
        try:
            k = ctypes.CDLL(str(lib))
            if k.cosim_native_abi() == ABI:
                return k
        except (OSError, AttributeError):
            continue
        log.info("%s is of another ABI than this cosim; rebuilding (pip install -e . rebuilds it)", lib)
    return None


def _compiled() -> ctypes.CDLL | None:
    """Compile the library once into the cache (a source checkout that was not installed)."""
    here = Path(__file__).parent
    srcs = [here / n for n in _SOURCES]
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in srcs)).hexdigest()[:16]
    lib = _cache_dir() / f"native-{digest}.so"
    if not lib.exists():
        cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            log.warning("no C compiler found: using the slower pure-Python stepping loop")
            return None
        lib.parent.mkdir(parents=True, exist_ok=True)
        log.warning("cosim's native library is not installed (pip install .); compiling it into %s", lib)
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            out = Path(tmp) / lib.name
            cmd = [cc, "-shared", "-fPIC", "-O2", "-ffp-contract=off", "-std=c99", *map(str, srcs), "-o",
                   str(out), "-lm", "-ldl"]  # fmt: skip
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                log.warning(
                    "compiling the native kernel failed (%s): using the Python loop", proc.stderr.strip()
                )
                return None
            os.replace(out, lib)  # atomic: concurrent builds are harmless
    return ctypes.CDLL(str(lib))


def _declare(k: ctypes.CDLL) -> None:
    """Declare the signatures of the library's functions."""
    # the slaves and their count, the tick, t0, h0, jacobi, the three vectors, the result, where
    tick: list[Any] = [POINTER(SlaveEntry), c_int32, c_int64, c_double, c_double, c_int32,
                       c_void_p, c_void_p, c_void_p, POINTER(Result), c_void_p]  # fmt: skip
    k.cosim_tick.restype = c_int32
    k.cosim_tick.argtypes = tick
    k.cosim_run.restype = c_int64
    k.cosim_run.argtypes = [*tick, c_int64, POINTER(Loop), POINTER(c_int32)]
    k.cosim_scan.restype = c_int32
    k.cosim_scan.argtypes = [c_void_p, c_int64, c_void_p, c_void_p, c_void_p, c_int64]


_ = c_uint8
