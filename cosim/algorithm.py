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

from .errors import SignalError, SimulationError
from .fmi import IoGroup, Slave, StepOutcome, Variable
from .graph import feedthrough_loops, step_order, strongly_connected
from .kernel import HookSlave, LoopSlave, NativeStepper
from .loops import LoopGroup, LoopSettings, LoopSolver, find_loops, solve_initial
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
        loops: LoopSettings | None = None,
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
        #: (signal type, spare slot) -> the (component, input) a fault feeds from it
        self._spliced: dict[tuple[str, int], tuple[str, str]] = {}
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
        self.loop_settings = loops or LoopSettings()
        self.loop_settings.check()
        #: the system's algebraic loops (:mod:`cosim.loops`): solved at every step, or broken
        self.loops = find_loops(structure, self.order)
        self._loop_solvers: list[LoopSolver] = []
        self._folded = False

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
        hook = ComponentPlan(f"{component}#{where}", HookSlave(fn, base.slave.model), base.decimation)  # type: ignore[arg-type]
        i = self.plans.index(base)
        self.plans.insert(i + 1 if where == "after" else i, hook)
        self._by_name[hook.name] = hook
        self._index = {p.name: k for k, p in enumerate(self.plans)}
        self._schedule_cache.clear()

    def splice_input(self, port: Port) -> tuple[str, int]:
        """Feed input ``port`` from a slot of its own (which a fault then writes); return it."""
        p = self._by_name.get(port.component)
        if p is not None:  # (a loop's member is no longer in the step order, but has its plan)
            for g in p.inputs + p.init_inputs:
                vrs = list(g.io.vrs)
                if port.variable.value_reference not in vrs or g.io.fmi_type != port.variable.type:
                    continue
                k = vrs.index(port.variable.value_reference)
                free = self._spare.get(g.sig)
                if not free:
                    raise SimulationError(f"no free signal slot to inject a fault into {port.name}")
                slot = free.pop(0)
                self._spliced[(g.sig, slot)] = (port.component, port.variable.name)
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
        """In initialization mode: push outputs along connections until nothing changes.

        The algebraic loops are solved first (unless they are to be broken by a delay), so
        that the sweeps start from their solution; then sweeps run until no value changes
        (or, in a system with loops, until none changes by more than the loops' tolerance).
        """
        self.update_system_outputs()
        for p in self.plans:
            for o in p.outputs:
                o.store()
        solving = self.loops if self.loop_settings.mode == "solve" else []
        if solving:
            solve_initial(solving, self._torn_slots(solving), self._sweep, self.loop_settings)
        tol = self.loop_settings.tolerance if solving else 0.0
        for _ in range(max_iterations):
            before = {st: v.copy() for st, v in self.values.items()}
            self._sweep()
            if all(_close(before[st], v, tol) for st, v in self.values.items()):
                return
        loops = self.algebraic_loops()
        where = "; ".join(" -> ".join(loop) for loop in loops) or "unknown"
        raise SimulationError(
            f"Initialization did not converge in {max_iterations} iterations of output "
            f"propagation. Algebraic loops (direct feed-through cycles): {where}. Break a "
            "loop with a component that has no direct feed-through, or declare the FMU's "
            "output dependencies."
        )

    def _sweep(self) -> None:
        """Set every component's inputs and read its outputs once, in step order (initialization)."""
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

    def _torn_slots(self, groups: list[LoopGroup]) -> list[tuple[NDArray[Any], int]]:
        """Where the unknowns of these loops live: (signal vector, slot) of each torn source."""
        out = []
        for grp in groups:
            for src in grp.torn_sources:
                st, slot = self.table.slots[src]
                out.append((self._base[st], slot))
        return out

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
        """Read every component's outputs (after initialization); then fold the loops to solve."""
        for p in self.plans:
            for o in p.outputs:
                o.store()
        self.update_system_outputs()
        self._fold_loops()

    # -- algebraic loops -------------------------------------------------------------------

    def _why_not_solved(self, grp: LoopGroup) -> str | None:
        """Return why a loop is broken by a delay rather than solved (None: it is solved)."""
        if self.loop_settings.mode == "delay":
            return "--algebraic-loops delay"
        plans = [self._by_name[n] for n in grp.components]
        cannot = [p.name for p in plans if p.slave.major < 2 or not p.slave.model.can_get_set_state]
        if cannot:
            return (f"{', '.join(cannot)} cannot restore its state (canGetAndSetFMUstate), which "
                    "iterating a step needs")  # fmt: skip
        if len({p.decimation for p in plans}) > 1:
            return "its components step at different rates"
        if any(self.table.slots[src][0] != "Real" for src in grp.torn_sources):
            return "it passes Integer or Boolean values"
        return None

    def _fold_loops(self) -> None:
        """Put each loop to solve in the step order as one plan that solves it (once, before stepping)."""
        if self._folded:
            return
        self._folded = True
        for grp in self.loops:
            grp.broken = self._why_not_solved(grp)
            if grp.broken is not None:
                log.warning("the algebraic loop %s is broken by a one-step delay: %s", grp.name, grp.broken)
                continue
            members = [self._by_name[n] for n in grp.components]
            names = set(grp.components)
            # each member with the fault hooks beside it, in the step order
            inner = [p for p in self.plans if p.name.split("#")[0] in names]
            solver = LoopSolver(grp, inner, self._torn_slots([grp]), self.loop_settings)
            self._loop_solvers.append(solver)
            if not grp.init_outputs:
                solver.at_start(self.grid.t0, self.grid.h0 * 1e-9)
            slave = LoopSlave(solver, members[0].slave.model)
            plan = ComponentPlan(f"loop:{grp.components[0]}", slave, members[0].decimation)  # type: ignore[arg-type]
            plan.done = members[0].done
            first = self.plans.index(inner[0])
            self.plans = [p for p in self.plans if p not in inner]
            self.plans.insert(first, plan)
            self._by_name[plan.name] = plan
        if self._loop_solvers:
            self.update_system_outputs()
        self._index = {p.name: i for i, p in enumerate(self.plans)}
        self._schedule_cache.clear()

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
            owners = self.table.owners["Real"]
            # a slot past the table's is a fault's, spliced into an input (splice_input)
            comp, var = owners[slot] if slot < len(owners) else self._spliced.get(("Real", slot), ("?", "?"))
            raise SignalError(comp, var, float(r[slot]), time)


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


def _close(a: NDArray[Any], b: NDArray[Any], tol: float) -> bool:
    """Whether two signal vectors agree: bit for bit, or (tol > 0) within tol relative."""
    if np.array_equal(a, b, equal_nan=True):
        return True
    if tol <= 0 or a.dtype.kind != "f":
        return False
    return bool(np.all(np.abs(a - b) <= tol * (1.0 + np.abs(b))))
