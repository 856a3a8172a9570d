"""Algebraic loops: cycles of direct feed-through, solved at every communication point.

In a co-simulation FMU's Step Mode (FMI 2.0 section 4.2.4, FMI 3.0 section 4.2), an output
cannot be read again after new inputs without a ``doStep``: a loop of direct feed-through
connections is solved by iterating the *step*, rolling every FMU of the loop back to its
state at the communication point before each try (``getFMUstate``/``setFMUstate``, in
memory). The unknowns are the values of the connections the step order cuts (the *torn*
ones, whose source steps after its target); one try sets them, steps the loop's FMUs in
order, and reads what their sources produced: the residual is the difference. The solver
is Anderson's acceleration of that fixed point (Walker & Ni 2011), which solves a linear
loop in at most n + 1 tries whatever its gain, or Newton's method with a Jacobian from
finite differences (SciPy's ``hybr``). At initialization, where setting inputs and reading
outputs is allowed, the same residual is evaluated without stepping.

A loop whose FMUs cannot restore their state, or that spans components of different rates,
is broken by a one-step delay instead, and the run says so; so is every loop with
``--algebraic-loops delay`` (the behaviour before loops were solved).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .coupling import LoopSettings
from .errors import CosimError, SimulationError
from .graph import strongly_connected

if TYPE_CHECKING:
    from .system import SystemStructure

#: a plan of the algorithm (:class:`cosim.algorithm.ComponentPlan`; not imported: it imports this)
ComponentPlan = Any

__all__ = ["LoopGroup", "find_loops", "anderson", "LoopSolver", "solve_initial"]

log = logging.getLogger(__name__)


@dataclass
class LoopGroup:
    """One algebraic loop: its components (in step order), its connections and its torn ones."""

    components: list[str]
    #: every connection of the loop, "source -> target" (ports)
    connections: list[str]
    #: the torn connections' source ports (the unknowns are their values)
    torn_sources: list[str]
    #: why it is not solved (None: it is), said at the start of the run
    broken: str | None = None
    #: whether its outputs respond to its inputs in Initialization Mode (False: only in a step)
    init_outputs: bool = True
    #: what the run did: steps solved, tries in all, the most in one step, the largest residual
    steps: int = 0
    iterations: int = 0
    max_iterations: int = 0
    max_residual: float = 0.0

    @property
    def name(self) -> str:
        """The loop as the user reads it: its components."""
        return " <-> ".join(self.components)

    def report(self) -> dict[str, Any]:
        """Return the summary's entry for this loop."""
        return {
            "components": self.components,
            "connections": self.connections,
            "solved": self.broken is None,
            "why_not": self.broken,
            "steps": self.steps,
            "iterations": self.iterations,
            "max_iterations_per_step": self.max_iterations,
            "max_residual": self.max_residual,
        }


def find_loops(structure: SystemStructure, order: list[str]) -> list[LoopGroup]:
    """Return the system's algebraic loops, from the connections and the declared dependencies.

    The graph's nodes are ports; its edges the connections and, inside each FMU, every input
    to each output that depends on it (an output whose dependencies are not declared depends
    on every input). A strongly connected set of ports is a loop.
    """
    edges: dict[str, set[str]] = {}
    conns: dict[tuple[str, str], str] = {}
    for c in structure.connections:
        if c.source.component not in structure.components or c.target.component not in structure.components:
            continue
        edges.setdefault(c.source.name, set()).add(c.target.name)
        conns[(c.source.name, c.target.name)] = f"{c.source.name} -> {c.target.name}"
    owner: dict[str, str] = {}
    for name, info in structure.components.items():
        inputs = [v.name for v in info.model.variables if v.causality == "input"]
        for output, deps in info.model.output_dependencies.items():
            for d in inputs if deps is None else deps:
                edges.setdefault(f"{name}.{d}", set()).add(f"{name}.{output}")
        for v in info.model.variables:
            owner[f"{name}.{v.name}"] = name
    nodes = sorted(set(edges) | {t for ts in edges.values() for t in ts})
    rank = {n: i for i, n in enumerate(order)}
    out = []
    for scc in strongly_connected(nodes, edges):
        members = set(scc)
        if len(scc) == 1 and scc[0] not in edges.get(scc[0], set()):
            continue
        comps = sorted({owner.get(p, p.split(".")[0]) for p in scc}, key=lambda n: rank.get(n, len(rank)))
        inner = [(a, b) for (a, b) in conns if a in members and b in members]
        pos = {n: i for i, n in enumerate(comps)}
        torn = sorted({a for (a, b) in inner if pos[owner[a]] >= pos[owner[b]]})
        out.append(LoopGroup(comps, [conns[k] for k in sorted(inner)], torn))
    return out


class TryFailed(Exception):
    """An FMU of the loop failed at the values tried (its error is ``args[0]``)."""


def anderson(
    g: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x0: NDArray[np.float64],
    tolerance: float,
    max_iterations: int,
    depth: int = 5,
) -> tuple[NDArray[np.float64], int, float]:
    """Solve x = g(x) by Anderson's acceleration (type II, mixing 1); return (x, tries, residual).

    Converged when every |g(x) - x| <= tolerance * (1 + |x|). A linear map is solved in at
    most n + 1 tries. Raises :class:`ArithmeticError` when the limit is reached. A try at
    which an FMU fails (``g`` raises :class:`TryFailed`) is retried halfway back to the last
    values that it took.
    """
    x = np.array(x0, dtype=float)
    dx: list[NDArray[np.float64]] = []
    df: list[NDArray[np.float64]] = []
    f_prev = x_prev = None
    res = np.inf
    for k in range(1, max_iterations + 1):
        try:
            gx = g(x)
        except TryFailed:
            if x_prev is None or k == max_iterations:
                raise
            x = x_prev + 0.5 * (x - x_prev)  # back off towards the last point the FMUs took
            dx.clear()
            df.clear()
            continue
        f = gx - x
        res = float(np.max(np.abs(f) / (1.0 + np.abs(x)))) if f.size else 0.0
        if res <= tolerance:
            return gx, k, res
        if f_prev is not None and x_prev is not None:
            dx.append(x - x_prev)
            df.append(f - f_prev)
            if len(dx) > depth:
                dx.pop(0)
                df.pop(0)
        x_prev, f_prev = x, f
        if df:
            dfm = np.column_stack(df)
            gamma = np.linalg.lstsq(dfm, f, rcond=None)[0]
            x = x + f - (np.column_stack(dx) + dfm) @ gamma
        else:
            x = gx
        if not np.all(np.isfinite(x)):
            break
    raise ArithmeticError(res)


class LoopSolver:
    """Steps one loop's FMUs to a consistent communication point (a plan of the algorithm)."""

    def __init__(
        self,
        group: LoopGroup,
        plans: list[ComponentPlan],
        slots: list[tuple[NDArray[Any], int]],
        settings: LoopSettings,
    ) -> None:
        self.group = group
        self.plans = plans
        #: where each unknown lives: (signal vector, slot) of a torn connection's source
        self.slots = slots
        self.settings = settings
        for p in plans:  # the loop's steps are repeated from an earlier state
            p.slave.no_set_prior = 0

    def _values(self) -> NDArray[np.float64]:
        return np.array([float(v[i]) for v, i in self.slots])

    def _put(self, x: NDArray[np.float64]) -> None:
        for (v, i), xi in zip(self.slots, x, strict=True):
            v[i] = xi

    def step(self, t: float, h: float) -> None:
        """Solve the loop over the step from ``t`` to ``t + h``; its FMUs end there, consistent."""
        slaves = [p.slave for p in self.plans]
        states = [s.get_state() for s in slaves]
        tries = [0]

        def g(x: NDArray[np.float64]) -> NDArray[np.float64]:
            if tries[0]:
                for s, st in zip(slaves, states, strict=True):
                    s.set_state(st)
            tries[0] += 1
            self._put(x)
            try:
                for p in self.plans:
                    for i in p.inputs:
                        i.load()
                    for f in p.overrides:
                        f(t)
                    p.slave.do_step(t, h)
                    for o in p.outputs:
                        o.store()
            except CosimError as e:
                raise TryFailed(e) from e
            return self._values()

        try:
            x, k, res = self._solve(g, self._values())
            if not np.array_equal(x, self._values()):  # the solution was not the last try
                g(x)
        finally:
            for s, st in zip(slaves, states, strict=True):
                s.free_state(st)
        self._record(k, res)

    def at_start(self, t: float, h: float) -> None:
        """Make the loop consistent at the start time when its FMUs compute no outputs before a step.

        Their outputs are those of a step of ``h`` (a billionth of the base step), after which
        every FMU of the loop is rolled back: the signals hold the loop's solution at ``t``
        within the change over ``h``, and the FMUs are where initialization left them.
        """
        slaves = [p.slave for p in self.plans]
        states = [s.get_state() for s in slaves]
        try:
            self.step(t, h)
            for s, st in zip(slaves, states, strict=True):
                s.set_state(st)
        finally:
            for s, st in zip(slaves, states, strict=True):
                s.free_state(st)
        self.group.steps -= 1

    def _solve(
        self, g: Callable[[NDArray[np.float64]], NDArray[np.float64]], x0: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], int, float]:
        s = self.settings
        try:
            if s.solver == "newton":
                return _newton(g, x0, s.tolerance, s.max_iterations)
            return anderson(g, x0, s.tolerance, s.max_iterations)
        except TryFailed as e:
            raise SimulationError(
                f"Solving the algebraic loop {self.group.name}, an FMU failed at every value tried "
                f"near its last good one: {e.args[0]}. Its connections: {'; '.join(self.group.connections)}. "
                "Give its inputs start values nearer the solution, or try --loop-solver newton."
            ) from None
        except ArithmeticError as e:
            res = e.args[0] if e.args else float("nan")
            raise SimulationError(
                f"The algebraic loop {self.group.name} did not converge in {s.max_iterations} tries "
                f"({s.solver}; the residual is {res:.3g}, the tolerance {s.tolerance:g}). Its "
                f"connections: {'; '.join(self.group.connections)}. Raise --loop-iterations, try "
                "--loop-solver newton, or break the loop with a component that has no direct "
                "feed-through."
            ) from None

    def _record(self, k: int, res: float) -> None:
        grp = self.group
        grp.steps += 1
        grp.iterations += k
        grp.max_iterations = max(grp.max_iterations, k)
        grp.max_residual = max(grp.max_residual, res)


def _newton(
    g: Callable[[NDArray[np.float64]], NDArray[np.float64]], x0: NDArray[np.float64], tol: float, limit: int
) -> tuple[NDArray[np.float64], int, float]:
    """Solve g(x) - x = 0 with SciPy's hybrid Newton method (Jacobian by finite differences)."""
    from scipy.optimize import root

    calls = [0]

    def f(x: NDArray[np.float64]) -> NDArray[np.float64]:
        calls[0] += 1
        return g(np.asarray(x, dtype=float)) - x

    sol = root(f, x0, method="hybr", options={"xtol": tol, "maxfev": limit * (len(x0) + 1)})
    x = np.asarray(sol.x, dtype=float)
    gx = g(x)
    calls[0] += 1
    res = float(np.max(np.abs(gx - x) / (1.0 + np.abs(x)))) if x.size else 0.0
    if res > tol:
        raise ArithmeticError(res)
    return gx, calls[0], res


def solve_initial(
    groups: list[LoopGroup],
    slots: list[tuple[NDArray[Any], int]],
    sweep: Callable[[], None],
    settings: LoopSettings,
) -> None:
    """Solve the loops in Initialization Mode, where inputs may be set and outputs read.

    ``sweep`` sets every component's inputs and reads its outputs once, in step order; the
    unknowns are the torn connections' values (``slots``). A loop whose outputs do not move
    when its inputs do (an FMU that computes its outputs only in a step) is marked so.
    """

    def values() -> NDArray[np.float64]:
        return np.array([float(v[i]) for v, i in slots])

    def put(x: NDArray[np.float64]) -> None:
        for (v, i), xi in zip(slots, x, strict=True):
            v[i] = xi

    def g(x: NDArray[np.float64]) -> NDArray[np.float64]:
        put(x)
        try:
            sweep()
        except CosimError as e:
            raise TryFailed(e) from e
        return values()

    try:
        x, _, _ = anderson(g, values(), settings.tolerance, settings.max_iterations)
    except TryFailed as e:
        raise SimulationError(
            f"Initialization: solving the algebraic loops {', '.join(grp.name for grp in groups)}, an "
            f"FMU failed: {e.args[0]}. Give the loops' inputs start values nearer the solution."
        ) from None
    except ArithmeticError as e:
        res = e.args[0] if e.args else float("nan")
        names = "; ".join(c for grp in groups for c in grp.connections)
        raise SimulationError(
            f"Initialization: the algebraic loops {', '.join(grp.name for grp in groups)} did not "
            f"converge in {settings.max_iterations} tries (the residual is {res:.3g}, the tolerance "
            f"{settings.tolerance:g}). Their connections: {names}. Give their inputs start values "
            "nearer the solution, raise --loop-iterations, or break a loop with a component that "
            "has no direct feed-through."
        ) from None
    g(x)
    k = 0
    for grp in groups:
        n = len(grp.torn_sources)
        part = slice(k, k + n)
        k += n
        probe = x.copy()
        probe[part] += 1e-3 * (1.0 + np.abs(x[part]))
        try:
            moved = g(probe)
            grp.init_outputs = not np.array_equal(moved[part], x[part])
        except TryFailed:  # it failed at other inputs: it computes its outputs from them
            grp.init_outputs = True
        g(x)
