"""Input extrapolation: what a coupling signal is held at over a step that it cannot see the end of.

A co-simulation FMU holds each input constant over a communication step (unless it declares
``canInterpolateInputs``). When the input's source has not yet stepped to the end of that
step (every connection under Jacobi, a connection that a loop's delay breaks under
Gauss–Seidel), zero-order hold feeds the value at its start: a coupling error of the order
of the step. Extrapolating the source's last ``q + 1`` communication points by a polynomial
of degree ``q`` and holding its *mean over the step* makes that error of order ``q + 1``
(Arnold, Clauß & Schierz 2013; Busch 2016). An FMU that can interpolate inputs is given the
polynomial's value and derivatives at the step's start instead
(``fmi2SetRealInputDerivatives``), and follows the polynomial over the step.

The weights are Lagrange's: for nodes ``tau_i`` and the step ``[a, b]``, the held value is
``sum_i w_i y_i`` with ``w = V^-T m``, ``V`` the Vandermonde matrix of the scaled nodes and
``m`` the scaled monomials' means over the step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .errors import SimulationError

if TYPE_CHECKING:
    from .algorithm import FixedStepAlgorithm

__all__ = ["mean_weights", "point_weights", "derivative_weights", "Extrapolation"]


def _scaled(nodes: Sequence[float], a: float, scale: float) -> NDArray[np.float64]:
    x = (np.asarray(nodes, dtype=float) - a) / scale
    return np.vander(x, len(x), increasing=True)


def mean_weights(nodes: Sequence[float], a: float, b: float) -> NDArray[np.float64]:
    """Weights giving the mean over ``[a, b]`` of the polynomial through values at ``nodes``."""
    n = len(nodes)
    if n == 1:
        return np.ones(1)
    scale = b - a
    moments = 1.0 / np.arange(1, n + 1)
    return np.asarray(np.linalg.solve(_scaled(nodes, a, scale).T, moments), dtype=np.float64)


def point_weights(nodes: Sequence[float], t: float, scale: float = 1.0) -> NDArray[np.float64]:
    """Weights giving the value at ``t`` of the polynomial through values at ``nodes``."""
    n = len(nodes)
    if n == 1:
        return np.ones(1)
    moments = np.zeros(n)
    moments[0] = 1.0
    return np.asarray(np.linalg.solve(_scaled(nodes, t, scale).T, moments), dtype=np.float64)


def derivative_weights(nodes: Sequence[float], t: float, order: int) -> NDArray[np.float64]:
    """Weights giving the ``order``-th time derivative at ``t`` of the polynomial through ``nodes``."""
    n = len(nodes)
    if order >= n:
        return np.zeros(n)
    scale = max(abs(nodes[-1] - nodes[0]), 1e-300)
    moments = np.zeros(n)
    moments[order] = math.factorial(order) / scale**order
    return np.asarray(np.linalg.solve(_scaled(nodes, t, scale).T, moments), dtype=np.float64)


class _Link:
    """One extrapolated input: the target's plan, the slot it now reads, and its source's slot."""

    __slots__ = ("target", "decimation", "spare", "source", "source_decimation", "vr", "slave", "interpolate",
                 "a", "b", "end")  # fmt: skip

    def __init__(self, target: str, decimation: int, spare: int, source: int, source_decimation: int) -> None:
        self.target, self.decimation, self.spare = target, decimation, spare
        self.source, self.source_decimation = source, source_decimation
        self.vr: int | None = None
        self.slave: Any = None
        self.interpolate = 0
        #: the connection's unit conversion (the spliced slot holds the target's value)
        self.a, self.b = 1.0, 0.0
        #: an output of the target depends on this input: hold the value at the step's end
        self.end = False


class Extrapolation:
    """Extrapolated coupling for a fixed-step run: installed on the algorithm's tick hooks.

    ``orders`` maps each input port to extrapolate ("comp.var") to its polynomial degree (1
    or 2). Each such input reads a slot of its own, written before every step of its
    component with the held value (or, for an FMU that interpolates inputs, the value at the
    step's start and its derivatives); each source's communication points are kept after
    every step it ends.
    """

    def __init__(self, alg: FixedStepAlgorithm, orders: dict[str, int]) -> None:
        self.alg = alg
        self.links: list[tuple[_Link, int]] = []
        self.history: dict[int, list[tuple[float, float]]] = {}
        self._vector = alg._base["Real"]
        by_target = {c.target.name: c for c in alg.structure.connections}
        for name, order in sorted(orders.items()):
            if order not in (1, 2):
                raise SimulationError(f"extrapolation of {name}: the order must be 0, 1 or 2, not {order}.")
            conn = by_target.get(name)
            if conn is None or conn.source.name not in alg.table.slots:
                raise SimulationError(
                    f"extrapolation of {name}: it is not an input fed by a connection of this system."
                )
            st, src = alg.table.slots[conn.source.name]
            if st != "Real" or conn.target.variable.type not in ("Real", "Float64", "Float32"):
                raise SimulationError(f"extrapolation of {name}: only Real signals can be extrapolated.")
            target = alg.plan(conn.target.component)
            source_dec = alg.plan(conn.source.component).decimation
            _, spare = alg.splice_input(conn.target)
            link = _Link(target.name, target.decimation, spare, src, source_dec)
            link.a, link.b = conn.conversion.a, conn.conversion.b
            model = alg.structure.components[conn.target.component].model
            var = conn.target.variable.name
            link.end = any(deps is None or var in deps for deps in model.output_dependencies.values())
            self._vector[spare] = link.a * self._vector[src] + link.b
            self._interpolation(link, conn.target, order)
            self.links.append((link, order))
            self.history.setdefault(src, [])
        alg.pre_tick.append(self.before)
        alg.post_tick.append(self.after)
        self._t0 = alg.grid.t0
        for src in self.history:
            self.history[src].append((self._t0, float(self._vector[src])))

    def _interpolation(self, link: _Link, port: Any, order: int) -> None:
        """Use the FMU's own input interpolation where it declares it (FMI 2.0)."""
        slave = self.alg.slaves.get(port.component)
        model = getattr(slave, "model", None)
        if slave is None or model is None or getattr(slave, "major", 2) != 2:
            return
        if getattr(model, "can_interpolate_inputs", False):
            link.interpolate = min(
                order, max(1, int(getattr(model, "max_output_derivative_order", order) or order))
            )
            link.vr = port.variable.value_reference
            link.slave = slave

    def before(self, t: float) -> None:
        """Write each due input's held value (or start value and derivatives)."""
        alg = self.alg
        tick = alg.grid.ticks(t - self._t0)
        h0 = alg.grid.h0
        vec = self._vector
        for link, order in self.links:
            if tick % link.decimation:
                continue
            pts = self.history[link.source][-(order + 1) :]
            nodes = [p[0] for p in pts]
            ys = np.array([p[1] for p in pts])
            if link.interpolate:
                value = float(point_weights(nodes, t, max(nodes[-1] - nodes[0], h0)) @ ys)
                for k in range(1, link.interpolate + 1):
                    d = float(derivative_weights(nodes, t, k) @ ys)
                    link.slave.set_input_derivative(link.vr, k, link.a * d)
            elif link.end:
                value = float(point_weights(nodes, t + link.decimation * h0, link.decimation * h0) @ ys)
            else:
                value = float(mean_weights(nodes, t, t + link.decimation * h0) @ ys)
            vec[link.spare] = link.a * value + link.b

    def after(self, t: float) -> None:
        """Keep each source's value at the end of a step it ended."""
        tick = self.alg.grid.ticks(t - self._t0)
        vec = self._vector
        for link, _ in self.links:
            if tick % link.source_decimation == 0:
                hist = self.history[link.source]
                if not hist or hist[-1][0] != t:
                    hist.append((t, float(vec[link.source])))
                    del hist[:-3]

    def state(self) -> dict[str, Any]:
        """Return the history, for a checkpoint."""
        return {str(k): v for k, v in self.history.items()}

    def load_state(self, state: dict[str, Any]) -> None:
        """Take the history back from a checkpoint."""
        for k, v in state.items():
            self.history[int(k)] = [(float(a), float(b)) for a, b in v]


def extrapolated_inputs(alg: FixedStepAlgorithm, order: int, per_input: dict[str, int]) -> dict[str, int]:
    """Return the inputs to extrapolate and their orders.

    ``order`` (the system's) applies to every connection under Jacobi and to the connections
    a delay breaks under Gauss–Seidel; ``per_input`` (target port -> order) overrides it.
    """
    out: dict[str, int] = {}
    solved = {c for grp in alg.loops if grp.broken is None for c in grp.connections}
    if order:
        position = {n: i for i, n in enumerate(alg.order)}
        for c in alg.structure.connections:
            a, b = c.source.component, c.target.component
            if a not in position or b not in position or c.source.variable.type not in ("Real", "Float64"):
                continue
            if f"{c.source.name} -> {c.target.name}" in solved:
                continue  # solved at every step: nothing to extrapolate
            if alg.algorithm == "jacobi" or position[a] >= position[b]:
                out[c.target.name] = order
    for name, k in per_input.items():
        if k:
            out[name] = k
        else:
            out.pop(name, None)
    return out
