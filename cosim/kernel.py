"""The kernel's side of the stepping: the plans the native kernel calls, and its driver.

A fault hook and a solved algebraic loop are steps of their own in the step order
(:class:`HookSlave`, :class:`LoopSlave`): the kernel calls them through a C callback as it
calls an FMU's ``doStep``. :class:`NativeStepper` hands the algorithm's plans to
:func:`cosim_tick` (``cosim/native/kernel.c``) for one base step at a time.
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import SimulationError
from .fmi import IoGroup, StepOutcome
from .loops import LoopSolver

log = logging.getLogger(__name__)

__all__ = ["HookSlave", "LoopSlave", "NativeStepper", "HOOK"]

HOOK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


class HookSlave:
    """A step that is a Python function: what the kernel calls for :meth:`FixedStepAlgorithm.add_hook`."""

    native_capable = True
    major = 2

    def __init__(self, fn: Callable[[float], None], model: Any) -> None:
        self.fn = fn
        self.model = model
        self.name = "hook"
        self._c = ctypes.c_void_p(0)

        def call(_c: Any, t: float, h: float, _n: int) -> int:
            try:
                fn(t + h)
            except Exception:  # a fault must not crash the kernel: report it, stop the run
                log.exception("a fault hook failed at t = %g s", t)
                return 3
            return 0

        self._cb = HOOK(call)
        self._do_step = self._cb

    def do_step(self, t: float, h: float) -> StepOutcome:
        """Run the hook (the Python stepping path) with the time the step ends at."""
        self.fn(t + h)
        return StepOutcome.COMPLETE

    def _check(self, function: str, status: int) -> None:
        raise SimulationError(f"a fault hook failed in {function} (status {status}); see the log above")

    def _fname(self, what: str) -> str:
        return "hook"

    def _terminated(self) -> bool:
        return False


class LoopSlave:
    """A step that solves an algebraic loop: what the kernel calls for a folded loop's plan."""

    native_capable = True
    major = 2

    def __init__(self, solver: LoopSolver, model: Any) -> None:
        self.solver = solver
        self.model = model
        self.name = "loop"
        self._c = ctypes.c_void_p(0)
        self.error: BaseException | None = None

        def call(_c: Any, t: float, h: float, _n: int) -> int:
            try:
                solver.step(t, h)
            except BaseException as e:  # the kernel cannot carry it: kept, raised by _check
                self.error = e
                return 3
            return 0

        self._cb = HOOK(call)
        self._do_step = self._cb

    def do_step(self, t: float, h: float) -> StepOutcome:
        """Solve the loop over the step (the Python stepping path)."""
        self.solver.step(t, h)
        return StepOutcome.COMPLETE

    def _check(self, function: str, status: int) -> None:
        err, self.error = self.error, None
        if err is not None:
            raise err
        raise SimulationError(f"solving the algebraic loop {self.solver.group.name} failed (status {status})")

    def _fname(self, what: str) -> str:
        return "loop"

    def _terminated(self) -> bool:
        return False


class NativeStepper:
    """Drives :func:`cosim_tick` of the native kernel over the plans of an algorithm."""

    _SIG = {"Real": 0, "Integer": 1, "Boolean": 2}

    def __init__(self, alg: Any, kernel: Any) -> None:
        from .native import Group, Result, SlaveEntry

        self.alg = alg
        self.kernel = kernel
        self._keep: list[Any] = []
        n = len(alg.plans)
        self.entries = (SlaveEntry * n)()
        for i, p in enumerate(alg.plans):
            ins = (Group * max(len(p.inputs), 1))()
            outs = (Group * max(len(p.outputs), 1))()
            for j, g in enumerate(p.inputs):
                self._fill(ins[j], g.io, g.io._set, g.sig, g.src, g.a, g.b, g.identity)
                # the group's buffer is the FMU's last-set values (the Python path writes it too)
                ins[j].cache, ins[j].primed = 1, 0
            for j, o in enumerate(p.outputs):
                idx = np.arange(o.start, o.stop, dtype=np.int64)
                self._fill(outs[j], o.io, o.io._get, o.sig, idx, None, None, True)
            e = self.entries[i]
            e.comp = p.slave._c.value
            e.do_step = ctypes.cast(p.slave._do_step, ctypes.c_void_p).value
            e.abi = 3 if p.slave.major == 3 else 2
            e.decimation = p.decimation
            e.n_in, e.inp, e.n_out, e.out = len(p.inputs), ins, len(p.outputs), outs
            self._keep += [ins, outs]
        self.result = Result()
        self.vectors = [ctypes.c_void_p(alg._base[st].ctypes.data) for st in ("Real", "Integer", "Boolean")]
        self.jacobi = 1 if alg.algorithm == "jacobi" else 0

    def _fill(self, g: Any, io: IoGroup, fn: Any, sig: str, idx: Any, a: Any, b: Any, identity: bool) -> None:
        g.fn = ctypes.cast(fn, ctypes.c_void_p).value
        g.elem = _elem_code(io)
        g.sig = self._SIG[sig]
        g.n = io.n_values
        g.nvr = len(io.vrs)
        g.vr = ctypes.addressof(io.vrs)
        g.buf = ctypes.addressof(io.buffer)
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        g.idx = idx.ctypes.data
        self._keep.append(idx)
        if not identity:
            a = np.ascontiguousarray(a, dtype=np.float64)
            b = np.ascontiguousarray(b, dtype=np.float64)
            g.a, g.b = a.ctypes.data, b.ctypes.data
            self._keep += [a, b]
        g.identity = 1 if identity else 0

    @classmethod
    def build(cls, alg: Any) -> NativeStepper | None:
        """Return a stepper, or None when the kernel is unavailable or cannot run this system."""
        from .native import load_kernel

        if any(p.overrides for p in alg.plans) or not all(p.slave.native_capable for p in alg.plans):
            return None
        for p in alg.plans:
            for io in [g.io for g in p.inputs] + [o.io for o in p.outputs]:
                if _elem_code(io) < 0:
                    return None
        kernel = load_kernel()
        return cls(alg, kernel) if kernel is not None else None

    def _args(self, tick: int) -> tuple[Any, ...]:
        """cosim_tick's arguments (cosim_run's first ones) for the step from ``tick``."""
        alg = self.alg
        return (self.entries, len(alg.plans), tick, alg.grid.t0, alg.grid.h0, self.jacobi, *self.vectors,
                ctypes.byref(self.result), alg.where_address)  # fmt: skip

    def step(self, tick: int) -> bool:
        """One base step in C; raise the FMU's error on failure."""
        alg = self.alg
        r = self.result
        ok = self.kernel.cosim_tick(*self._args(tick))
        terminated = False
        if r.terminated:
            terminated = True
            alg.terminated_by = alg.plans[r.terminated - 1].name
        if not ok:
            return self.failed(tick) or terminated
        return terminated

    def run(self, tick: int, n: int, loop: Any, why: Any) -> int:
        """Up to ``n`` base steps in C from ``tick`` (:func:`cosim_run`); return the steps completed.

        ``why`` (a c_int32) tells why it returned (:data:`cosim.native.RUN_ALL` ...); a failed
        step is left for :meth:`failed`, a slave's request to terminate in ``terminated_by``.
        """
        alg = self.alg
        done = self.kernel.cosim_run(*self._args(tick), n, ctypes.byref(loop), ctypes.byref(why))
        if self.result.terminated:
            alg.terminated_by = alg.plans[self.result.terminated - 1].name
        return int(done)

    def failed(self, tick: int) -> bool:
        """Raise the error of the step from ``tick`` that failed in C (True: the FMU terminated instead)."""
        alg, r = self.alg, self.result
        p = alg.plans[r.index]
        slave = p.slave
        slave.time = alg.grid.time(tick)
        if r.what == 1:
            name = slave._fname("DoStep")
            if r.status == 2 and slave.major < 3 and slave._terminated():
                alg.terminated_by = p.name
                return True
        else:
            io = p.inputs[r.group].io if r.what == 0 else p.outputs[r.group].io
            name = io._sname if r.what == 0 else io._gname
        slave._check(name, r.status)
        return False


def _elem_code(io: IoGroup) -> int:
    """Return the kernel's element type code of an IoGroup's buffer, or -1 if unsupported."""
    from . import native

    ct = type(io.buffer)._type_
    if io.fmi_type == "Boolean":
        return {
            ctypes.c_int: native.E_BOOL_I32,
            ctypes.c_bool: native.E_BOOL_U8,
            ctypes.c_int8: native.E_BOOL_I8,
        }.get(ct, -1)
    if ct is ctypes.c_double:
        return native.E_F64
    if ct in (ctypes.c_int, ctypes.c_int32) and io.fmi_type in ("Integer", "Enumeration", "Int32"):
        return native.E_I32
    if ct is ctypes.c_int64 and io.fmi_type in ("Int64", "Enumeration"):
        return native.E_I64
    return -1
