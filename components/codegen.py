"""CasADi functions compiled to C and called directly through ctypes.

CasADi generates the C source of a function; it is compiled once with the system
compiler into ``$XDG_CACHE_HOME/cosim/casadi`` (keyed by the hash of the source) and
called with pre-built argument pointers, which costs about a microsecond instead of
the tens of microseconds of a call through CasADi's Python interface. Without a C
compiler the function falls back to CasADi's own virtual machine, with a warning.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

__all__ = ["CompiledFunction"]

log = logging.getLogger(__name__)


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cosim" / "casadi"


class CompiledFunction:
    """A CasADi function with dense vector inputs and outputs, compiled to C.

    Call it with one float64 array per input; it returns one array per output (views
    on internal buffers, overwritten by the next call: copy what you keep).
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self.name = function.name()
        self.n_in = [function.size1_in(i) * function.size2_in(i) for i in range(function.n_in())]
        self.n_out = [function.size1_out(i) * function.size2_out(i) for i in range(function.n_out())]
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise ValueError("CompiledFunction needs dense inputs")
        self._lib = self._compile()
        self.compiled = self._lib is not None
        self._outs = [np.zeros(n) for n in self.n_out]
        self._ins = [np.zeros(n) for n in self.n_in]
        if self._lib is not None:
            self._prepare()

    def _compile(self) -> Any:
        cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            log.warning("no C compiler: %s runs in CasADi's virtual machine (slower)", self.name)
            return None
        with tempfile.TemporaryDirectory() as tmp:
            cg = ca.CodeGenerator(f"{self.name}.c", {"with_header": False})
            cg.add(self.function)
            src = Path(tmp) / f"{self.name}.c"
            cg.generate(str(Path(tmp)) + os.sep)
            code = src.read_bytes()
        digest = hashlib.sha256(code).hexdigest()[:20]
        lib = _cache_dir() / f"{self.name}-{digest}.so"
        if not lib.exists():
            lib.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
                c_file = Path(tmp) / f"{self.name}.c"
                c_file.write_bytes(code)
                out = Path(tmp) / lib.name
                cmd = [cc, "-shared", "-fPIC", "-O2", "-ffp-contract=off", str(c_file), "-o", str(out), "-lm"]
                proc = subprocess.run(cmd, capture_output=True, text=True)
                if proc.returncode != 0:
                    log.warning("compiling %s failed (%s); using CasADi's VM", self.name, proc.stderr[-500:])
                    return None
                os.replace(out, lib)
        return ctypes.CDLL(str(lib))

    def _prepare(self) -> None:
        lib = self._lib
        sz = [ctypes.c_longlong() for _ in range(4)]
        work = getattr(lib, f"{self.name}_work")
        work.restype = ctypes.c_int
        work(*(ctypes.byref(s) for s in sz))
        n_arg, n_res, n_iw, n_w = (int(s.value) for s in sz)
        self._arg = (ctypes.c_void_p * max(n_arg, 1))()
        self._res = (ctypes.c_void_p * max(n_res, 1))()
        for i, a in enumerate(self._ins):
            self._arg[i] = a.ctypes.data
        for i, r in enumerate(self._outs):
            self._res[i] = r.ctypes.data
        self._iw = (ctypes.c_longlong * max(n_iw, 1))()
        self._w = (ctypes.c_double * max(n_w, 1))()
        fn = getattr(lib, self.name)
        fn.restype = ctypes.c_int
        fn.argtypes = None
        self._fn = fn
        self._call_args = (self._arg, self._res, self._iw, self._w, ctypes.c_int(0))

    @property
    def inputs(self) -> list[NDArray[np.float64]]:
        """The input buffers, to fill in place before :meth:`run` (compiled only)."""
        return self._ins

    def run(self) -> list[NDArray[np.float64]]:
        """Evaluate on the input buffers as they are; return the output buffers (compiled only)."""
        if self._fn(*self._call_args):
            raise RuntimeError(f"{self.name} failed")
        return self._outs

    def __call__(self, *inputs: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """Evaluate; each input is copied into the function's buffers."""
        if self._lib is None:
            res = self.function(*inputs)
            res = res if isinstance(res, tuple) else (res,)
            return [np.asarray(r, dtype=float).ravel() for r in res]
        for buf, x in zip(self._ins, inputs, strict=True):
            buf[:] = x
        if self._fn(*self._call_args):
            raise RuntimeError(f"{self.name} failed")
        return self._outs
