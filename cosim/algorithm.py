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
from .signals import DTYPE as _DTYPE
from .signals import SignalTable, element_names, element_ports, n_elements
from .system import Port, ResolvedConnection, SystemStructure
from .time import TimeGrid

__all__ = ["ComponentPlan", "FixedStepAlgorithm", "element_names", "element_ports", "n_elements"]

log = logging.getLogger(__name__)

_OUTPUT_LIKE = {"output", "calculatedParameter"}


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
    """Everything the hot loop needs for one component.

    ``init_inputs`` feed parameters (fixed or structural): they are set during
    initialization only, as FMI allows no later change.
    """

    name: str
    slave: Slave
    decimation: int
    inputs: list[_InputGroup] = field(default_factory=list)
    outputs: list[_OutputGroup] = field(default_factory=list)
    overrides: list[Callable[[float], None]] = field(default_factory=list)
    init_inputs: list[_InputGroup] = field(default_factory=list)
    #: whether the FMU accepts a communication step other than its own (a last shorter step)
    variable_step: bool = True
    #: the tick at which its last step ended
    done: int = 0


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
        spare: int = 0,
    ) -> None:
        if algorithm not in ("gauss-seidel", "jacobi"):
            raise SimulationError(f"Unknown algorithm '{algorithm}'; use gauss-seidel or jacobi.")
        self.structure = structure
        self.slaves = slaves
        self.grid = grid
        self.algorithm = algorithm
        self.table = SignalTable()
        names = list(structure.components)
        edges = component_edges(structure)
        self.order, self.delayed = step_order(names, edges, feedthrough_components(structure))
        if self.delayed and algorithm == "gauss-seidel":
            log.info(
                "Loops in the connection graph are broken by using the previous step's value on: %s",
                ", ".join(f"{a} -> {b}" for a, b in self.delayed),
            )
        self._allocate(structure.connections)
        #: free slots at the end of each vector (for fault injection's spliced inputs)
        self._spare = {st: list(range(n, n + spare)) for st, n in self.table.sizes.items()}
        for st in self.table.sizes:
            self.table.sizes[st] += spare
        self._base: dict[str, NDArray[Any]] = {
            st: np.zeros(max(n, 1), dtype=_DTYPE[st]) for st, n in self.table.sizes.items()
        }
        self.values = {st: self._base[st][: self.table.sizes[st]] for st in _DTYPE}
        self._init_system_values()
        self.plans = [self._plan(n, decimations[n], structure.connections) for n in self.order]
        self._by_name = {p.name: p for p in self.plans}
        self._index = {p.name: i for i, p in enumerate(self.plans)}
        self._schedule_cache: dict[int, list[ComponentPlan]] = {}
        self.terminated_by: str | None = None
        self._native: NativeStepper | bool | None = None
        #: called with the time before every base step (drives system inputs from tables)
        self.pre_tick: list[Callable[[float], None]] = []
        #: called with the time a base step ends at, after it (before the observers sample)
        self.post_tick: list[Callable[[float], None]] = []
        #: two int32 (the plan being stepped, and the call: 0 set, 1 step, 2 get) that a
        #: supervisor reads to name an FMU that hangs or crashes the process; None: not kept
        self.where: Any = None
        self.where_address: int | None = None
        self._outputs_map = self._system_output_map()

    # -- planning --------------------------------------------------------------------------

    def _allocate(self, connections: list[ResolvedConnection]) -> None:
        # every output of every component gets a slot, component by component, so each
        # component's Real outputs are one contiguous slice
        sources = {c.source.name for c in connections}
        sources |= {
            f"{c.source.component}.{c.source.variable.array}" for c in connections if c.source.variable.array
        }
        for name in self.order:
            info = self.structure.components[name]
            for v in info.model.variables:
                if v.signal_type not in _DTYPE or n_elements(v) < 0:
                    continue
                if v.causality in _OUTPUT_LIKE or f"{name}.{v.name}" in sources:
                    self.table.add(Port(name, v))
        for port in self.structure.system_inputs.values():
            self.table.add(port)
        for c in self.structure.system_outputs:
            self.table.add(c.target)

    def _init_system_values(self) -> None:
        for port in self.structure.system_inputs.values():
            st, slot = self.table.slots[port.name]
            self.values[st][slot] = 0

    def _system_output_map(
        self,
    ) -> dict[str, tuple[NDArray[np.intp], NDArray[np.intp], NDArray[Any], NDArray[Any]]]:
        out: dict[str, tuple[list[int], list[int], list[float], list[float]]] = {}
        for c in self.structure.system_outputs:
            st, dst = self.table.slots[c.target.name]
            sst, src = self.table.slots[c.source.name]
            if sst != st:
                raise SimulationError(
                    f"System output '{c.target.name}' is a {st} connector fed by the {sst} output "
                    f"'{c.source.name}'; connect variables of one type."
                )
            o = out.setdefault(st, ([], [], [], []))
            o[0].append(dst)
            o[1].append(src)
            o[2].append(c.conversion.a)
            o[3].append(c.conversion.b)
        return {
            st: (np.array(d, dtype=np.intp), np.array(s_, dtype=np.intp), np.array(a), np.array(b))
            for st, (d, s_, a, b) in out.items()
        }

    def update_system_outputs(self) -> None:
        """Copy (and convert) the sources of the system's output connectors into their slots."""
        for st, (dst, src, a, b) in self._outputs_map.items():
            v = self.values[st]
            if st == "Real":
                v[dst] = a * v[src] + b
            else:
                v[dst] = v[src]

    def set_system_value(self, port: Port, value: Any) -> None:
        """Set a top-level system input or parameter connector."""
        st, slot = self.table.slots[port.name]
        self.values[st][slot] = value

    def _plan(self, name: str, decimation: int, connections: list[ResolvedConnection]) -> ComponentPlan:
        slave = self.slaves[name]
        plan = ComponentPlan(name, slave, decimation)
        plan.variable_step = slave.model.can_handle_variable_step or not slave.native_capable
        by_type: dict[str, list[tuple[Variable, str, int]]] = {}
        for var, st, slot in self.table.by_component.get(name, []):
            by_type.setdefault(var.type, []).append((var, st, slot))
        for fmi_type, items in by_type.items():
            items.sort(key=lambda x: x[2])
            st = items[0][1]
            slots = [s + k for v, _, s in items for k in range(n_elements(v))]
            io = slave.io(fmi_type, [v.value_reference for v, _, _ in items], len(slots))
            vec = self._base[st]
            contiguous = slots == list(range(slots[0], slots[0] + len(slots)))
            direct = contiguous and io.values.dtype == vec.dtype and slave.native_capable
            if direct:
                # make the FMU write straight into the signal vector
                ctype = type(io.buffer)._type_
                addr = vec.ctypes.data + slots[0] * vec.itemsize
                io.buffer = (ctype * len(slots)).from_address(addr)
                io._args = (*io._args[:3], io.buffer, *io._args[4:])
                io.values = vec[slots[0] : slots[0] + len(slots)]
            plan.outputs.append(_OutputGroup(io, vec, slots[0], slots[-1] + 1, direct, st))
        ins: dict[tuple[str, bool], list[tuple[Variable, list[int], float, float, str]]] = {}
        for c in connections:
            if c.target.component != name:
                continue
            st, slot = self.table.slots[c.source.name]
            tv = c.target.variable
            if st != tv.signal_type:
                raise SimulationError(
                    f"Connection {c.source.name} -> {c.target.name} joins a {st} output to a "
                    f"{tv.signal_type} input; connect variables of one type."
                )
            width = self.table.width.get(c.source.name, 1)
            if tv.array:
                raise SimulationError(
                    f"Connection {c.source.name} -> {c.target.name} feeds one element of the array input "
                    f"'{tv.array}'; cosim sets an array input whole: connect the whole array (same shape)."
                )
            tw = n_elements(tv)
            if tw != width:
                raise SimulationError(
                    f"Connection {c.source.name} -> {c.target.name} joins {width} value(s) to {tw}; an array "
                    "connection needs the same shape on both sides."
                )
            init_only = tv.causality in ("parameter", "structuralParameter") and tv.variability in (
                "fixed",
                "constant",
            )
            ins.setdefault((tv.type, init_only), []).append(
                (tv, list(range(slot, slot + width)), c.conversion.a, c.conversion.b, st)
            )
        for (fmi_type, init_only), items2 in ins.items():
            src = [s for _, ss, _, _, _ in items2 for s in ss]
            a = [a_ for _, ss, a_, _, _ in items2 for _ in ss]
            b = [b_ for _, ss, _, b_, _ in items2 for _ in ss]
            io = slave.io(fmi_type, [v.value_reference for v, *_ in items2], len(src))
            vec = self._base[items2[0][4]]
            group = _InputGroup(io, vec, src, a, b, items2[0][4])
            (plan.init_inputs if init_only else plan.inputs).append(group)
        return plan

    def add_hook(self, component: str, where: str, fn: Callable[[float], None]) -> None:
        """Call ``fn(t)`` right ``"after"`` or ``"before"`` a component steps, in the step order.

        ``t`` is the time the component's step ends at.

        Hooks are plans of their own, called by the native kernel like an FMU's step; this
        is how faults act on a signal between its producer and its consumers.
        """
        if self._native is not None:
            raise SimulationError("hooks must be added before the first step")
        base = self._by_name[component]
        hook = ComponentPlan(f"{component}#{where}", _HookSlave(fn, base.slave.model), base.decimation)  # type: ignore[arg-type]
        i = self.plans.index(base)
        self.plans.insert(i + 1 if where == "after" else i, hook)
        self._by_name[hook.name] = hook
        self._index = {p.name: k for k, p in enumerate(self.plans)}
        self._schedule_cache.clear()

    def splice_input(self, port: Port) -> tuple[str, int]:
        """Feed input ``port`` from a slot of its own (which a fault then writes); return it."""
        for p in self.plans:
            if p.name != port.component:
                continue
            for g in p.inputs + p.init_inputs:
                vrs = list(g.io.vrs)
                if port.variable.value_reference not in vrs or g.io.fmi_type != port.variable.type:
                    continue
                k = vrs.index(port.variable.value_reference)
                free = self._spare.get(g.sig)
                if not free:
                    raise SimulationError(f"no free signal slot to inject a fault into {port.name}")
                slot = free.pop(0)
                g.src[k] = slot
                g.a[k], g.b[k] = 1.0, 0.0
                g.identity = bool(np.all(g.a == 1.0) and np.all(g.b == 0.0))
                return g.sig, slot
        raise SimulationError(f"{port.name} is not a connected input of this system")

    def sync_done(self, tick: int) -> None:
        """After stepping every base step before ``tick``: where each component's last step ended."""
        for p in self.plans:
            p.done = -(-tick // p.decimation) * p.decimation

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

    @property
    def max_decimation(self) -> int:
        """The longest communication step, in base steps."""
        return max((p.decimation for p in self.plans), default=1)

    # -- initialization --------------------------------------------------------------------

    def propagate_initial_values(self, max_iterations: int = 100) -> None:
        """In initialization mode: push outputs along connections until nothing changes."""
        self.update_system_outputs()
        for p in self.plans:
            for o in p.outputs:
                o.store()
        for _ in range(max_iterations):
            before = {st: v.copy() for st, v in self.values.items()}
            for p in self.plans:
                for i in p.init_inputs:
                    i.load()
                for i in p.inputs:
                    i.load()
                for f in p.overrides:
                    f(self.grid.t0)
                for o in p.outputs:
                    o.store()
            self.update_system_outputs()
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
        self.update_system_outputs()

    # -- stepping --------------------------------------------------------------------------

    def step(self, tick: int) -> bool:
        """Advance every due component from ``tick``; return True if one terminated."""
        if self.pre_tick:
            t = self.grid.time(tick)
            for f in self.pre_tick:
                f(t)
        if self._native is None:
            self._native = NativeStepper.build(self) or False
        native = self._native
        done = native.step(tick) if isinstance(native, NativeStepper) else self.step_python(tick)
        if self._outputs_map:
            self.update_system_outputs()
        if self.post_tick:
            t = self.grid.time(tick + 1)
            for f in self.post_tick:
                f(t)
        return done

    @property
    def native(self) -> bool:
        """Whether the native kernel steps this system (known after the first step)."""
        return bool(self._native)

    def step_python(self, tick: int, end: int | None = None) -> bool:
        """:meth:`step` in pure Python (used when the native kernel cannot be).

        With ``end`` (the last tick of the run), a component whose period would run past
        it is left for :meth:`step_final`, so that no component steps beyond the stop time.
        """
        due = self.due(tick)
        if end is not None:
            due = [p for p in due if tick + p.decimation <= end or not p.variable_step]
        return self._step_plans(due, tick, [(p.decimation * self.grid.h0) for p in due])

    def watch(self, where: Any) -> None:
        """Keep the slave and call in progress in ``where`` (a ctypes array of three int32)."""
        self.where = where
        self.where_address = ctypes.addressof(where)

    def _at(self, p: ComponentPlan, what: int) -> None:
        if self.where is not None:
            self.where[0] = self._index[p.name]
            self.where[1] = what
            self.where[2] += 1

    def _step_plans(self, due: list[ComponentPlan], tick: int, hs: list[float]) -> bool:
        t0 = self.grid.time(tick)
        terminated = False
        at = self._at if self.where is not None else None
        if self.algorithm == "gauss-seidel":
            for p, h in zip(due, hs, strict=True):
                t = self.grid.time(p.done) if p.done != tick else t0
                if at:
                    at(p, 1)
                for i in p.inputs:
                    i.load()
                for f in p.overrides:
                    f(t)
                if p.slave.do_step(t, h) is StepOutcome.TERMINATED:
                    terminated = True
                    self.terminated_by = p.name
                for o in p.outputs:
                    o.store()
        else:
            for p in due:
                for i in p.inputs:
                    i.load()
                for f in p.overrides:
                    f(self.grid.time(p.done))
            for p, h in zip(due, hs, strict=True):
                if p.slave.do_step(self.grid.time(p.done), h) is StepOutcome.TERMINATED:
                    terminated = True
                    self.terminated_by = p.name
            for p in due:
                for o in p.outputs:
                    o.store()
        for p in due:
            p.done = tick + p.decimation
        return terminated

    def step_near_end(self, tick: int, end: int) -> bool:
        """:meth:`step` for the last base steps: no component steps past tick ``end``."""
        if self.pre_tick:
            t = self.grid.time(tick)
            for f in self.pre_tick:
                f(t)
        done = self.step_python(tick, end)
        if self._outputs_map:
            self.update_system_outputs()
        if self.post_tick:
            t = self.grid.time(tick + 1)
            for f in self.post_tick:
                f(t)
        return done

    def step_final(self, end: int, stop: float) -> tuple[bool, list[str]]:
        """Take each component from the end of its last step to ``stop`` in one shorter step.

        Returns (terminated, the components that cannot take a shorter step and so end
        short of the stop time).
        """
        eps = 1e-9 * max(1.0, abs(stop))
        due, hs, short = [], [], []
        for p in self.plans:
            t = self.grid.time(p.done)
            h = stop - t
            if h <= eps:
                continue
            if not p.variable_step:
                short.append(p.name)
                continue
            due.append(p)
            hs.append(h)
        if not due:
            return False, short
        if self.pre_tick:
            for f in self.pre_tick:
                f(self.grid.time(end))
        terminated = self._step_plans_at(due, hs)
        if self._outputs_map:
            self.update_system_outputs()
        return terminated, short

    def _step_plans_at(self, due: list[ComponentPlan], hs: list[float]) -> bool:
        terminated = False
        ordered = list(zip(due, hs, strict=True))
        if self.algorithm == "gauss-seidel":
            for p, h in ordered:
                for i in p.inputs:
                    i.load()
                t = self.grid.time(p.done)
                for f in p.overrides:
                    f(t)
                if p.slave.do_step(t, h) is StepOutcome.TERMINATED:
                    terminated, self.terminated_by = True, p.name
                for o in p.outputs:
                    o.store()
        else:
            for p, _ in ordered:
                for i in p.inputs:
                    i.load()
            for p, h in ordered:
                if p.slave.do_step(self.grid.time(p.done), h) is StepOutcome.TERMINATED:
                    terminated, self.terminated_by = True, p.name
            for p, _ in ordered:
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


_HOOK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


class _HookSlave:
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

        self._cb = _HOOK(call)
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


def component_edges(structure: SystemStructure) -> dict[str, set[str]]:
    """Component -> the components its outputs feed (system connectors left out)."""
    edges: dict[str, set[str]] = {n: set() for n in structure.components}
    for c in structure.connections:
        a, b = c.source.component, c.target.component
        if a != b and a in edges:
            edges[a].add(b)
    return edges


def feedthrough_components(structure: SystemStructure) -> set[str]:
    """Components that feed another component of their own loop through a direct feed-through.

    Only outputs connected to a component in the same strongly connected component
    (loop) count: feeding a sensor outside the loop from an acceleration output does not
    make a plant a feed-through component of the loop. Undeclared dependencies count
    as dependent on every input.
    """
    names = list(structure.components)
    edges = component_edges(structure)
    scc_of = {n: i for i, scc in enumerate(strongly_connected(names, edges)) for n in scc}
    out = set()
    for c in structure.connections:
        a, b = c.source.component, c.target.component
        if a == b or a not in scc_of or scc_of[a] != scc_of[b]:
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
    def build(cls, alg: FixedStepAlgorithm) -> NativeStepper | None:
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
            alg.where_address,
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
