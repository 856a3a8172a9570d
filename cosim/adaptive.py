"""Error-controlled communication steps (``--algorithm adaptive``).

Each communication step ``[t, t + H]`` is a Gauss–Seidel sweep in which every coupling
signal is a polynomial of degree ``q`` (default 1) through its source's communication
points: a component is given its input's **mean over the step** (what a held input should
be), interpolated when the source has already stepped to ``t + H`` and extrapolated from the
source's history when it has not (a connection that the step order tears). The scheme is
then of order ``q + 1`` (Arnold, Clauß & Schierz 2013; Busch 2016), where zero-order hold is
of order 1.

A component with direct feed-through (an output that depends on an input) and a state it
can restore steps twice: once with its inputs at the step's *end*, whose outputs it keeps,
and, rolled back, once with their means, whose state it keeps; so its outputs see the
inputs they depend on and its state integrates them to second order. An FMU that follows
input derivatives (``canInterpolateInputs``) is given the polynomial's value and slope at
the step's start instead, and steps once.

**The error estimate** is the predictor–corrector difference on the torn couplings: the
extrapolated mean a component was given against the mean interpolated once the source has
stepped, ``e = max |u_pred − u_corr| / (atol + rtol·|u|)``, whose local order is ``q + 1``.
A step with ``e > 1`` is rejected where every component that stepped can restore its state
(``getFMUstate``/``setFMUstate``): they are rolled back and the step retried shorter. The
next step is ``H·min(f_max, max(f_min, 0.9·e^(-1/(q+1))))``, within the minimum and maximum
steps. Components that cannot restore their state step once the step is accepted (their
error counts for the next step only); with none that can, no step is rejected (the estimate
only chooses the next one). Components that need a fixed step (they cannot take another, or
are given one) keep their rate: the steps land on their communication points.

Each accepted step's size, error estimate and rejected tries are kept in
:attr:`AdaptiveStepper.log` (and recorded on ``/cosim/steps``).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .coupling import AdaptiveSettings
from .errors import SimulationError
from .extrapolation import derivative_weights, mean_weights, point_weights
from .fmi import StepOutcome
from .kernel import HookSlave, LoopSlave

if TYPE_CHECKING:
    from .algorithm import ComponentPlan, FixedStepAlgorithm

__all__ = ["AdaptiveStepper"]

log = logging.getLogger(__name__)


class _Role:
    """How one plan takes part: its slaves to roll back, and how it is fed."""

    __slots__ = (
        "plan",
        "index",
        "slaves",
        "kind",
        "fixed",
        "double",
        "ft_slots",
        "interp",
        "next_time",
        "count",
        "last",
    )

    def __init__(self, plan: ComponentPlan, index: int) -> None:
        self.plan, self.index = plan, index
        self.slaves: list[Any] = []
        #: "R" rolls back with the step, "N" steps once the step is accepted, "F" keeps its rate
        self.kind = "R"
        self.fixed: float | None = None
        #: step twice (end inputs for the outputs, means for the state)
        self.double = False
        #: slots of its outputs that depend on its inputs
        self.ft_slots: NDArray[np.intp] = np.zeros(0, dtype=np.intp)
        #: input value references it may give derivatives for (canInterpolateInputs)
        self.interp: list[tuple[int, int]] = []
        self.next_time = 0.0
        self.count = 0
        self.last = 0.0


class AdaptiveStepper:
    """Steps a :class:`~cosim.algorithm.FixedStepAlgorithm`'s plans with error-controlled steps."""

    def __init__(
        self,
        alg: FixedStepAlgorithm,
        settings: AdaptiveSettings,
        start: float,
        stop: float,
        base_step: float,
        fixed: dict[str, float],
    ) -> None:
        settings.check()
        self.alg = alg
        self.s = settings
        self.t = start
        self.start = start
        self.stop = stop
        self.h_min = settings.min_step or base_step * 1e-3
        self.h_max = settings.max_step or max(base_step, min(10 * base_step, (stop - start) / 50))
        if self.h_min > self.h_max:
            raise SimulationError(
                f"the minimum step {self.h_min:g} s is above the maximum {self.h_max:g} s: give --min-step."
            )
        self.h = min(settings.initial_step or base_step, self.h_max)
        self.base_step = base_step
        self.V = alg._base["Real"]
        self.owner = np.full(self.V.size, -1, dtype=np.intp)
        self.roles = [self._role(p, i, fixed) for i, p in enumerate(alg.plans)]
        self._held_constant()
        #: per slot, the fastest change seen (for the default tolerance: Gauss–Seidel's at the base step)
        self.rate = np.zeros(self.V.size)
        self.can_reject = settings.rollback and any(r.kind == "R" for r in self.roles)
        self.times = [start]
        self.hist = [self.V.copy()]
        self.fresh = np.zeros(len(self.roles) + 1, dtype=bool)
        self.log: list[dict[str, float]] = []
        self.rejected = 0
        self.terminated_by: str | None = None
        self._grew_after_reject = True
        self._pred: dict[int, float] = {}

    # -- setup ---------------------------------------------------------------------------

    def _role(self, p: ComponentPlan, i: int, fixed: dict[str, float]) -> _Role:
        r = _Role(p, i)
        slave = p.slave
        if isinstance(slave, HookSlave):
            r.kind = "H"
            return r
        if isinstance(slave, LoopSlave):
            r.slaves = [q.slave for q in slave.solver.plans if not isinstance(q.slave, HookSlave)]
            produced = [o for q in slave.solver.plans for o in q.outputs]
        else:
            r.slaves = [slave]
            produced = p.outputs
        for o in produced:
            if o.sig == "Real":
                self.owner[o.start : o.stop] = i
        name = p.name
        if name in fixed:
            r.kind, r.fixed = "F", fixed[name]
            r.next_time = self.t + fixed[name]
            r.last = self.t
            return r
        if not all(getattr(s, "major", 0) >= 2 and s.model.can_get_set_state for s in r.slaves):
            r.kind = "N"
        if not self.s.rollback:
            r.kind = "N"
        if isinstance(slave, LoopSlave):
            return r
        model = slave.model
        connected = {g.io.slave for g in p.inputs}
        inputs = [v.name for v in model.variables if v.causality == "input"]
        ft = set()
        for out, deps in model.output_dependencies.items():
            if (deps is None and inputs) or deps:
                ft.add(out)
        owners = self.alg.table.owners["Real"]
        slots = [
            k for o in p.outputs if o.sig == "Real" for k in range(o.start, o.stop) if owners[k][1] in ft
        ]
        r.ft_slots = np.asarray(slots, dtype=np.intp)
        if getattr(model, "can_interpolate_inputs", False) and slave.major == 2 and self.s.order >= 1:
            order = max(1, min(self.s.order, model.max_output_derivative_order or 1))
            r.interp = [(g_i, order) for g_i, g in enumerate(p.inputs) if g.sig == "Real"]
        r.double = bool(slots) and r.kind == "R" and not r.interp and self.s.order >= 1 and bool(connected)
        return r

    def _held_constant(self) -> None:
        """Hold (not extrapolate) what changes in jumps: discrete Reals, fixed-rate components' outputs."""
        alg = self.alg
        owners = alg.table.owners["Real"]
        for k, (comp, var) in enumerate(owners):
            if k >= self.owner.size or self.owner[k] < 0:
                continue
            r = self.roles[self.owner[k]]
            c = alg.structure.components.get(comp)
            v = c.model.by_name.get(var.split("[")[0]) if c is not None else None
            if r.kind == "F" or (v is not None and v.variability == "discrete"):
                self.owner[k] = -1

    # -- the held values -----------------------------------------------------------------

    def _weights(self, h: float) -> None:
        """Make the polynomial weights of this step: extrapolated and interpolated, means and ends."""
        t, q = self.t, self.s.order
        ext = self.times[-(q + 1) :]
        inter = [*self.times[-q:], t + h] if q else [t + h]
        self._n_ext, self._n_int = len(ext), len(inter)
        self._h = h
        self.w_ext_mean = mean_weights(ext, t, t + h)
        self.w_ext_end = point_weights(ext, t + h, h) if len(ext) > 1 else np.ones(1)
        self.w_int_mean = mean_weights(inter, t, t + h) if q else np.ones(1)
        self._hist = np.array(self.hist[-len(ext) :])
        self._hist_int = np.array(self.hist[-(len(inter) - 1) :]) if len(inter) > 1 else None

    def _held(self, src: NDArray[np.intp], end: bool) -> NDArray[np.float64]:
        """Return the values fed for source slots ``src``: means over the step (or values at its end)."""
        V = self.V
        cur = V[src]
        own = self.owner[src]
        fresh = self.fresh[own] & (own >= 0)
        if end:
            pred = self.w_ext_end @ self._hist[:, src]
            new = cur
        else:
            pred = self.w_ext_mean @ self._hist[:, src]
            if self._hist_int is not None:
                new = self.w_int_mean[:-1] @ self._hist_int[:, src] + self.w_int_mean[-1] * cur
            else:
                new = cur
        out = np.where(own < 0, cur, np.where(fresh, new, pred))
        if not end:
            for k in np.flatnonzero((own >= 0) & ~fresh):
                self._pred.setdefault(int(src[k]), float(pred[k]))
        return out

    def _feed(self, r: _Role, end: bool, count: bool = False) -> None:
        """Set a plan's inputs to their held values; ``count``: an end value held is an error too."""
        p = r.plan
        for gi, g in enumerate(p.inputs):
            if g.sig != "Real" or g.io.values.dtype != np.float64:
                g.load()
                continue
            vals = self._held(g.src, end)
            if end and count:  # held at its end over the whole step: its error is end - mean
                for k, slot in enumerate(g.src):
                    if self.owner[slot] >= 0:
                        self._pred.setdefault(int(slot), float(vals[k]))
            if r.interp and not end:
                vals = self._start_and_slope(r, gi, g)
            if not g.identity:
                vals = vals * g.a + g.b
            g.io.values[:] = vals
            g.io.set()
        t = self.t
        for f in p.overrides:
            f(t)

    def _start_and_slope(self, r: _Role, gi: int, g: Any) -> NDArray[np.float64]:
        """For an FMU that interpolates: return the inputs at the step's start; give it their slopes.

        The polynomial runs through the source's last points and, where the source has
        already stepped, its value at the step's end (interpolation), else through its last
        ``q + 1`` points (extrapolation).
        """
        src = g.src
        q = max(1, self.s.order)
        start = self.hist[-1][src]
        own = self.owner[src]
        fresh = (own >= 0) & self.fresh[own]
        ext_nodes = self.times[-(q + 1) :]
        ext = np.array(self.hist[-len(ext_nodes) :])[:, src]
        int_nodes = [*self.times[-q:], self.t + self._h]
        inter = np.vstack([np.array(self.hist[-q:])[:, src], self.V[src]])
        order = dict(r.interp)[gi]
        for k in range(1, order + 1):
            d_ext = derivative_weights(ext_nodes, self.t, k) @ ext if len(ext_nodes) > 1 else 0.0 * start
            d_int = derivative_weights(int_nodes, self.t, k) @ inter[-len(int_nodes) :]
            d = np.where(own < 0, 0.0, np.where(fresh, d_int, d_ext))
            for j, vr in enumerate(g.io.vrs):
                a = 1.0 if g.identity else g.a[j]
                r.plan.slave.set_input_derivative(int(vr), k, float(d[j] * a))
        return np.asarray(start, dtype=np.float64)

    # -- stepping --------------------------------------------------------------------------

    def _step_role(self, r: _Role, h: float, saved: dict[int, list[Any]]) -> bool:
        """Step one plan over ``[t, t + h]``; return True if it ended the simulation."""
        p = r.plan
        t = self.t
        if r.kind == "H":
            p.slave.do_step(t, h)
            return False
        if r.double:
            self._feed(r, end=True)
            p.slave.do_step(t, h)
            for o in p.outputs:
                o.store()
            keep = self.V[r.ft_slots].copy()
            for s, st in zip(r.slaves, saved[r.index], strict=True):
                s.set_state(st)
            self._feed(r, end=False)
            outcome = p.slave.do_step(t, h)
            for o in p.outputs:
                o.store()
            self.V[r.ft_slots] = keep
        else:
            self._feed(r, end=bool(len(r.ft_slots)) and r.kind == "N", count=True)
            outcome = p.slave.do_step(t, h)
            for o in p.outputs:
                o.store()
        self.fresh[r.index] = True
        if outcome is StepOutcome.TERMINATED:
            self.terminated_by = p.name
            return True
        return False

    def _error(self, h: float) -> float:
        """Return the largest scaled difference between a predicted mean and the corrected one."""
        worst = 0.0
        last = self.hist[-1]
        for slot, pred in self._pred.items():
            own = self.owner[slot]
            if own < 0 or not self.fresh[own]:
                continue
            cur = self.V[slot]
            if self._hist_int is not None:
                corr = float(self.w_int_mean[:-1] @ self._hist_int[:, slot] + self.w_int_mean[-1] * cur)
            else:
                corr = float(cur)
            if self.s.rtol is None:  # Gauss–Seidel's held-input error at the base step
                rate = max(self.rate[slot], abs(cur - last[slot]) / h)
                scale = 0.5 * rate * self.base_step + 1e-9 * max(abs(last[slot]), abs(cur)) + 1e-300
            else:
                scale = self.s.atol + self.s.rtol * max(abs(last[slot]), abs(cur))
            worst = max(worst, abs(pred - corr) / scale if scale > 0 else math.inf)
        return worst

    def _next_h(self, h: float, e: float) -> float:
        q = min(self.s.order, len(self.times) - 1)
        if e <= 0:
            f = self.s.grow
        else:
            f = min(self.s.grow, max(self.s.shrink, self.s.safety * e ** (-1.0 / (q + 1))))
        return h * f

    def _clip(self, h: float) -> float:
        """Keep the step within bounds; land on the stop time and on fixed-rate points."""
        h = min(max(h, self.h_min), self.h_max)
        targets = [self.stop] + [r.next_time for r in self.roles if r.kind == "F"]
        nxt = min(x for x in targets if x > self.t + 1e-12 * max(1.0, abs(self.t)))
        gap = nxt - self.t
        if h >= gap * (1 - 1e-9):
            return gap
        if h > gap / 2 and gap <= self.h_max:
            return gap / 2  # two even steps rather than a long and a sliver
        return h

    def advance(self, pre: list[Callable[[float], None]], post: list[Callable[[float], None]]) -> bool:
        """Take one accepted step (rejected tries retried shorter); return True if one terminated."""
        alg = self.alg
        roles = self.roles
        h = self._clip(self.h)
        tries = 0
        saved_vec = {st: v.copy() for st, v in alg._base.items()}
        while True:
            tries += 1
            for f in pre:
                f(self.t)
            self._weights(h)
            self.fresh[:] = False
            self._pred.clear()
            saved: dict[int, list[Any]] = {}
            if self.can_reject or any(r.double for r in roles):
                for r in roles:
                    if r.kind == "R":
                        saved[r.index] = [s.get_state() for s in r.slaves]
            try:
                terminated = False
                for r in roles:
                    if r.kind in ("R", "H"):
                        terminated = self._step_role(r, h, saved) or terminated
                e = self._error(h)
                if self.can_reject and e > 1.0 and h > self.h_min * (1 + 1e-9) and not terminated:
                    for r in roles:
                        if r.kind == "R":
                            for s, st in zip(r.slaves, saved[r.index], strict=True):
                                s.set_state(st)
                    for st, v in saved_vec.items():
                        alg._base[st][:] = v
                    self.rejected += 1
                    h = max(self.h_min, min(h * 0.5, self._next_h(h, e)))
                    h = self._clip(h)
                    self._grew_after_reject = False
                    continue
            finally:
                for index, states in saved.items():
                    for s, st in zip(roles[index].slaves, states, strict=True):
                        s.free_state(st)
            break
        for r in roles:
            if r.kind == "N":
                terminated = self._step_role(r, h, {}) or terminated
        e = max(e, self._error(h))
        t_end = self.t + h
        for x in [self.stop] + [r.next_time for r in roles if r.kind == "F"]:
            if abs(t_end - x) <= 1e-9 * max(1.0, abs(x)):
                t_end = x  # land exactly on the stop time and the fixed-rate points
        for r in roles:
            if r.kind == "F" and abs(r.next_time - t_end) <= 1e-9 * max(1.0, abs(t_end)):
                p = r.plan
                for i in p.inputs:
                    i.load()
                for f in p.overrides:
                    f(r.last)
                if p.slave.do_step(r.last, r.fixed or 0.0) is StepOutcome.TERMINATED:
                    terminated, self.terminated_by = True, p.name
                for o in p.outputs:
                    o.store()
                r.count += 1
                r.last = r.next_time
                r.next_time = self.start + (r.count + 1) * (r.fixed or 0.0)
        alg.update_system_outputs()
        np.maximum(self.rate, np.abs(self.V - self.hist[-1]) / h, out=self.rate)
        self.t = t_end
        self.times.append(t_end)
        self.hist.append(self.V.copy())
        keep = self.s.order + 1
        del self.times[:-keep]
        del self.hist[:-keep]
        self.log.append({"time": t_end, "step": h, "error": e, "rejected": tries - 1})
        nxt = self._next_h(h, e)
        if not self._grew_after_reject:
            nxt = min(nxt, h)
            self._grew_after_reject = True
        self.h = nxt
        for f in post:
            f(t_end)
        return terminated

    def report(self) -> dict[str, Any]:
        """Return the summary's entry: steps, rejections, step sizes and the largest error estimate."""
        steps = [e["step"] for e in self.log]
        return {
            "steps": len(steps),
            "rejected": self.rejected,
            "min_step": min(steps) if steps else None,
            "max_step": max(steps) if steps else None,
            "mean_step": float(np.mean(steps)) if steps else None,
            "max_error": max((e["error"] for e in self.log), default=0.0),
            "rtol": self.s.rtol,
            "atol": self.s.atol,
            "order": self.s.order,
            "rollback": self.can_reject,
            "fixed_rate": [r.plan.name for r in self.roles if r.kind == "F"],
            "after_acceptance": [r.plan.name for r in self.roles if r.kind == "N"],
        }
