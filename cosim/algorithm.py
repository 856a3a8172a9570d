"""The fixed-step, multi-rate master algorithm.

Signals live in one numpy vector per signal type (Real, Integer, Boolean), one slot
per source variable. Each component's Real outputs occupy a contiguous slice, and the
FMU writes them straight into that slice (the C buffer *is* the slice), so getting
outputs costs one FMI call and no copy. Setting inputs is one gather with the
precomputed affine conversion ``a * x + b`` and one FMI call per type.

Components step when their period boundary is reached (``tick % decimation == 0``), in
Gauss–Seidel order from the connection graph, or all from the previous step's values
(Jacobi).
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import FmiError, SignalError, SimulationError
from .fmi import IoGroup, Slave, StepOutcome, Variable
from .graph import feedthrough_loops, step_order, strongly_connected
from .system import Port, ResolvedConnection, SystemStructure
from .time import TimeGrid

__all__ = ["SignalTable", "ComponentPlan", "FixedStepAlgorithm"]

log = logging.getLogger(__name__)

_DTYPE = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_}
_OUTPUT_LIKE = {"output", "calculatedParameter"}


@dataclass
class SignalTable:
    """Where each source variable's current value lives: (signal type, slot)."""

    slots: dict[str, tuple[str, int]] = field(default_factory=dict)
    sizes: dict[str, int] = field(default_factory=lambda: {"Real": 0, "Integer": 0, "Boolean": 0})
    names: dict[str, list[str]] = field(default_factory=lambda: {"Real": [], "Integer": [], "Boolean": []})
    owners: dict[str, list[tuple[str, str]]] = field(
        default_factory=lambda: {"Real": [], "Integer": [], "Boolean": []}
    )
    by_component: dict[str, list[tuple[Variable, str, int]]] = field(default_factory=dict)

    def add(self, port: Port) -> tuple[str, int]:
        """Give ``port`` a slot (once) and return it."""
        key = port.name
        if key not in self.slots:
            st = port.variable.signal_type
            if st not in _DTYPE or not port.variable.is_scalar:
                kind = port.variable.type + (" array" if port.variable.shape else "")
                raise SimulationError(
                    f"Variable '{key}' is of type {kind}; "
                    "cosim exchanges scalar Real, Integer and Boolean signals. Leave it unconnected or "
                    "convert it in the FMU."
                )
            self.slots[key] = (st, self.sizes[st])
            self.sizes[st] += 1
            self.names[st].append(key)
            self.owners[st].append((port.component, port.variable.name))
            self.by_component.setdefault(port.component, []).append((port.variable, st, self.sizes[st] - 1))
        return self.slots[key]


class _InputGroup:
    """Inputs of one FMI type of one component, fed from the signal vectors."""

    __slots__ = ("io", "src", "a", "b", "identity", "vector", "dtype_ok", "sig")

    def __init__(
        self,
        io: IoGroup,
        vector: NDArray[Any],
        src: Sequence[int],
        a: Sequence[float],
        b: Sequence[float],
        sig: str,
    ) -> None:
        self.io = io
        self.sig = sig
        self.vector = vector
        self.src = np.asarray(src, dtype=np.intp)
        self.a = np.asarray(a, dtype=np.float64)
        self.b = np.asarray(b, dtype=np.float64)
        self.identity = bool(np.all(self.a == 1.0) and np.all(self.b == 0.0))
        self.dtype_ok = io.values.dtype == vector.dtype

    def load(self) -> None:
        """Gather, convert and write the inputs into the FMU."""
        vals = self.io.values
        if self.identity and self.dtype_ok:
            np.take(self.vector, self.src, out=vals)
        elif self.identity:
            vals[:] = self.vector[self.src]
        elif vals.dtype == np.float64:
            np.multiply(self.vector[self.src], self.a, out=vals)
            vals += self.b
        else:  # Integer target with a conversion: round to nearest
            vals[:] = np.rint(self.vector[self.src] * self.a + self.b)
        self.io.set()


class _OutputGroup:
    """Outputs of one FMI type of one component, read into the signal vectors."""

    __slots__ = ("io", "vector", "start", "stop", "direct", "sig")

    def __init__(
        self, io: IoGroup, vector: NDArray[Any], start: int, stop: int, direct: bool, sig: str
    ) -> None:
        self.io, self.vector, self.start, self.stop, self.direct = io, vector, start, stop, direct
        self.sig = sig

    def store(self) -> None:
        """Read the outputs (directly into the vector when the C types agree)."""
        if self.direct:
            st = self.io._get(*self.io._args)
            if st:
                self.io.slave._check(self.io._gname, st)
        else:
            self.vector[self.start : self.stop] = self.io.get()


@dataclass
class ComponentPlan:
    """Everything the hot loop needs for one component."""

    name: str
    slave: Slave
    decimation: int
    inputs: list[_InputGroup] = field(default_factory=list)
    outputs: list[_OutputGroup] = field(default_factory=list)
    overrides: list[Callable[[float], None]] = field(default_factory=list)


class FixedStepAlgorithm:
    """Fixed-step multi-rate stepping of a set of instantiated slaves.

    Parameters
    ----------
    structure
        The resolved system.
    slaves
        One instantiated slave per component, by component name.
    grid
        The base time grid.
    decimations
        Per component: its communication step in base steps.
    algorithm
        ``"gauss-seidel"`` (default) or ``"jacobi"``.
    """

    def __init__(
        self,
        structure: SystemStructure,
        slaves: dict[str, Slave],
        grid: TimeGrid,
        decimations: dict[str, int],
        algorithm: str = "gauss-seidel",
    ) -> None:
        if algorithm not in ("gauss-seidel", "jacobi"):
            raise SimulationError(f"Unknown algorithm '{algorithm}'; use gauss-seidel or jacobi.")
        self.structure = structure
        self.slaves = slaves
        self.grid = grid
        self.algorithm = algorithm
        self.table = SignalTable()
        names = list(structure.components)
        edges: dict[str, set[str]] = {n: set() for n in names}
        for c in structure.connections:
            if c.source.component != c.target.component:
                edges[c.source.component].add(c.target.component)
        self.order, self.delayed = step_order(names, edges, feedthrough_components(structure))
        if self.delayed and algorithm == "gauss-seidel":
            log.info(
                "Loops in the connection graph are broken by using the previous step's value on: %s",
                ", ".join(f"{a} -> {b}" for a, b in self.delayed),
            )
        self._allocate(structure.connections)
        self._base: dict[str, NDArray[Any]] = {
            st: np.zeros(max(n, 1), dtype=_DTYPE[st]) for st, n in self.table.sizes.items()
        }
        self.values = {st: self._base[st][: self.table.sizes[st]] for st in _DTYPE}
        self.plans = [self._plan(n, decimations[n], structure.connections) for n in self.order]
        self._by_name = {p.name: p for p in self.plans}
        self._schedule_cache: dict[int, list[ComponentPlan]] = {}
        self.terminated_by: str | None = None
        self._native: NativeStepper | bool | None = None

    # -- planning --------------------------------------------------------------------------

    def _allocate(self, connections: list[ResolvedConnection]) -> None:
        # every output of every component gets a slot, component by component, so each
        # component's Real outputs are one contiguous slice
        sources = {c.source.name for c in connections}
        for name in self.order:
            info = self.structure.components[name]
            for v in info.model.variables:
                if v.signal_type not in _DTYPE or not v.is_scalar:
                    continue
                if v.causality in _OUTPUT_LIKE or f"{name}.{v.name}" in sources:
                    self.table.add(Port(name, v))

    def _plan(self, name: str, decimation: int, connections: list[ResolvedConnection]) -> ComponentPlan:
        slave = self.slaves[name]
        plan = ComponentPlan(name, slave, decimation)
        by_type: dict[str, list[tuple[Variable, str, int]]] = {}
        for var, st, slot in self.table.by_component.get(name, []):
            by_type.setdefault(var.type, []).append((var, st, slot))
        for fmi_type, items in by_type.items():
            items.sort(key=lambda x: x[2])
            st = items[0][1]
            slots = [s for _, _, s in items]
            io = slave.io(fmi_type, [v.value_reference for v, _, _ in items])
            vec = self._base[st]
            contiguous = slots == list(range(slots[0], slots[0] + len(slots)))
            direct = contiguous and io.values.dtype == vec.dtype
            if direct:
                # make the FMU write straight into the signal vector
                ctype = type(io.buffer)._type_
                addr = vec.ctypes.data + slots[0] * vec.itemsize
                io.buffer = (ctype * len(slots)).from_address(addr)
                io._args = (*io._args[:3], io.buffer, *io._args[4:])
                io.values = vec[slots[0] : slots[0] + len(slots)]
            plan.outputs.append(_OutputGroup(io, vec, slots[0], slots[-1] + 1, direct and contiguous, st))
        ins: dict[str, list[tuple[Variable, int, float, float, str]]] = {}
        for c in connections:
            if c.target.component != name:
                continue
            st, slot = self.table.slots[c.source.name]
            if st != c.target.variable.signal_type:
                raise SimulationError(
                    f"Connection {c.source.name} -> {c.target.name} joins a {st} output to a "
                    f"{c.target.variable.signal_type} input; connect variables of one type."
                )
            ins.setdefault(c.target.variable.type, []).append(
                (c.target.variable, slot, c.conversion.a, c.conversion.b, st)
            )
        for fmi_type, items2 in ins.items():
            io = slave.io(fmi_type, [v.value_reference for v, *_ in items2])
            vec = self._base[items2[0][4]]
            plan.inputs.append(
                _InputGroup(
                    io,
                    vec,
                    [s for _, s, _, _, _ in items2],
                    [a for *_, a, _, _ in items2],
                    [b for *_, b, _ in items2],
                    items2[0][4],
                )
            )
        return plan

    def plan(self, name: str) -> ComponentPlan:
        """Return the plan of component ``name``."""
        return self._by_name[name]

    def due(self, tick: int) -> list[ComponentPlan]:
        """Return the components that step at ``tick``, in step order."""
        key = tick
        if key in self._schedule_cache:
            return self._schedule_cache[key]
        due = [p for p in self.plans if tick % p.decimation == 0]
        if len(self._schedule_cache) < 4096:
            self._schedule_cache[key] = due
        return due

    # -- initialization --------------------------------------------------------------------

    def propagate_initial_values(self, max_iterations: int = 100) -> None:
        """In initialization mode: push outputs along connections until nothing changes."""
        for p in self.plans:
            for o in p.outputs:
                o.store()
        for _ in range(max_iterations):
            before = {st: v.copy() for st, v in self.values.items()}
            for p in self.plans:
                for i in p.inputs:
                    i.load()
                for f in p.overrides:
                    f(self.grid.t0)
                for o in p.outputs:
                    o.store()
            if all(np.array_equal(before[st], v, equal_nan=True) for st, v in self.values.items()):
                return
        loops = self.algebraic_loops()
        where = "; ".join(" -> ".join(loop) for loop in loops) or "unknown"
        raise SimulationError(
            f"Initialization did not converge in {max_iterations} iterations of output "
            f"propagation. Algebraic loops (direct feed-through cycles): {where}. Break a "
            "loop with a component that has no direct feed-through, or declare the FMU's "
            "output dependencies."
        )

    def algebraic_loops(self) -> list[list[str]]:
        """Return the cycles through direct feed-through, as lists of port names."""
        edges: dict[str, set[str]] = {}
        for c in self.structure.connections:
            edges.setdefault(c.source.name, set()).add(c.target.name)
        for name, info in self.structure.components.items():
            inputs = [v.name for v in info.model.variables if v.causality == "input"]
            for out, deps in info.model.output_dependencies.items():
                for d in inputs if deps is None else deps:
                    edges.setdefault(f"{name}.{d}", set()).add(f"{name}.{out}")
        return feedthrough_loops(edges)

    def refresh_outputs(self) -> None:
        """Read every component's outputs (after initialization)."""
        for p in self.plans:
            for o in p.outputs:
                o.store()

    # -- stepping --------------------------------------------------------------------------

    def step(self, tick: int) -> bool:
        """Advance every due component from ``tick``; return True if one terminated."""
        if self._native is None:
            self._native = NativeStepper.build(self) or False
        if isinstance(self._native, NativeStepper):
            return self._native.step(tick)
        return self.step_python(tick)

    @property
    def native(self) -> bool:
        """Whether the native kernel steps this system (known after the first step)."""
        return bool(self._native)

    def step_python(self, tick: int) -> bool:
        """:meth:`step` in pure Python (used when the native kernel cannot be)."""
        due = self.due(tick)
        t = self.grid.time(tick)
        h0 = self.grid.h0
        terminated = False
        if self.algorithm == "gauss-seidel":
            for p in due:
                for i in p.inputs:
                    i.load()
                for f in p.overrides:
                    f(t)
                if p.slave.do_step(t, p.decimation * h0) is StepOutcome.TERMINATED:
                    terminated = True
                    self.terminated_by = p.name
                for o in p.outputs:
                    o.store()
        else:
            for p in due:
                for i in p.inputs:
                    i.load()
                for f in p.overrides:
                    f(t)
            for p in due:
                if p.slave.do_step(t, p.decimation * h0) is StepOutcome.TERMINATED:
                    terminated = True
                    self.terminated_by = p.name
            for p in due:
                for o in p.outputs:
                    o.store()
        return terminated

    def check_finite(self, time: float) -> None:
        """Raise :class:`SignalError` naming the first NaN/Inf Real signal."""
        r = self.values["Real"]
        if r.size and not np.isfinite(r).all():
            slot = int(np.flatnonzero(~np.isfinite(r))[0])
            comp, var = self.table.owners["Real"][slot]
            raise SignalError(comp, var, float(r[slot]), time)


def feedthrough_components(structure: SystemStructure) -> set[str]:
    """Components that feed another component of their own loop through a direct feed-through.

    Only outputs connected to a component in the same strongly connected component
    (loop) count: feeding a sensor outside the loop from an acceleration output does not
    make a plant a feed-through component of the loop. Undeclared dependencies count
    as dependent on every input.
    """
    names = list(structure.components)
    edges: dict[str, set[str]] = {n: set() for n in names}
    for c in structure.connections:
        if c.source.component != c.target.component:
            edges[c.source.component].add(c.target.component)
    scc_of = {n: i for i, scc in enumerate(strongly_connected(names, edges)) for n in scc}
    out = set()
    for c in structure.connections:
        a, b = c.source.component, c.target.component
        if a == b or scc_of[a] != scc_of[b]:
            continue
        model = structure.components[a].model
        deps = model.output_dependencies.get(c.source.variable.name)
        has_inputs = any(v.causality == "input" for v in model.variables)
        if has_inputs and (deps is None or deps):
            out.add(a)
    return out


class NativeStepper:
    """Drives :func:`cosim_tick` of the native kernel over the plans of an algorithm."""

    _SIG = {"Real": 0, "Integer": 1, "Boolean": 2}

    def __init__(self, alg: FixedStepAlgorithm, kernel: Any) -> None:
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
        g.n = len(io.vrs)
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
    def build(cls, alg: FixedStepAlgorithm) -> NativeStepper | None:
        """Return a stepper, or None when the kernel is unavailable or cannot run this system."""
        from .native import load_kernel

        if any(p.overrides for p in alg.plans):
            return None
        for p in alg.plans:
            for io in [g.io for g in p.inputs] + [o.io for o in p.outputs]:
                if _elem_code(io) < 0:
                    return None
        kernel = load_kernel()
        return cls(alg, kernel) if kernel is not None else None

    def step(self, tick: int) -> bool:
        """One base step in C; raise the FMU's error on failure."""
        alg = self.alg
        r = self.result
        ok = self.kernel.cosim_tick(
            self.entries,
            len(alg.plans),
            tick,
            alg.grid.t0,
            alg.grid.h0,
            self.jacobi,
            *self.vectors,
            ctypes.byref(r),
        )
        terminated = False
        if r.terminated:
            terminated = True
            alg.terminated_by = alg.plans[r.terminated - 1].name
        if not ok:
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
        return terminated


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


_ = FmiError
