"""How an execution steps: on the fixed grid, or with the adaptive master's own steps.

On the fixed grid, the native kernel's loop then a last shorter step; with
``--algorithm adaptive``, error-controlled steps (:mod:`cosim.adaptive`); and what the run
says of its algebraic loops.

Mixed into :class:`~cosim.execution.Execution`.
"""

from __future__ import annotations

import functools
import logging
import time as _time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .adaptive import AdaptiveStepper
from .extrapolation import Extrapolation, extrapolated_inputs
from .native_loop import RUN_ALL, RUN_FAILED, RUN_LOOK, RUN_TERMINATED, NativeLoop

if TYPE_CHECKING:
    from .algorithm import FixedStepAlgorithm
    from .coupling import ResolvedCoupling
    from .monitors import RangeMonitor
    from .ssp.annotations import Contract
    from .system import SystemStructure
    from .time import TimeGrid

__all__ = ["Stepping", "Pacer"]

log = logging.getLogger(__name__)


def _scanner(alg: FixedStepAlgorithm, check: bool, ranges: RangeMonitor | None) -> Callable[[], int] | None:
    """Return the native kernel's look at the Real signals after a step (None: look in Python).

    It tells, in one pass and one call, whether the finite check (``check``) or the range
    monitor has anything to say; only then do they run in Python, which names the signal.
    """
    from .native import load_kernel

    k = load_kernel()
    r = alg.values["Real"]
    if k is None or not (check or ranges is not None) or not r.size:
        return None
    if r.dtype != np.float64 or not r.flags.c_contiguous:
        return None
    none = np.zeros(0)
    idx, lo, hi = np.zeros(0, dtype=np.int64), none, none
    if ranges is not None:
        if ranges.values.ctypes.data != r.ctypes.data:  # (another vector than the algorithm's)
            return None
        idx = np.ascontiguousarray(ranges.idx, dtype=np.int64)
        lo = np.ascontiguousarray(ranges.lo, dtype=np.float64)
        hi = np.ascontiguousarray(ranges.hi, dtype=np.float64)
    scan = functools.partial(
        k.cosim_scan,
        r.ctypes.data,
        r.size if check else 0,
        idx.ctypes.data,
        lo.ctypes.data,
        hi.ctypes.data,
        len(idx),
    )
    scan.arrays = (r, idx, lo, hi)  # type: ignore[attr-defined]  # (alive as long as the scan)
    return scan


def _sample_final(ob: Any, tick: int, time: float) -> None:
    """Give an observer the state at the stop time when it is not on the grid."""
    fn = getattr(ob, "sample_final", None)
    if fn is not None:
        fn(tick, time)
    else:
        ob.sample(tick, time)


class Stepping:
    """The stepping loops of an execution (mixed into :class:`~cosim.execution.Execution`)."""

    structure: SystemStructure
    algorithm: FixedStepAlgorithm | None
    grid: TimeGrid
    observers: list[Any]
    options: Any
    range_monitor: RangeMonitor | None
    decimations: dict[str, int]
    start_time: float
    stop_time: float
    stop_when: str | None
    algorithm_name: str
    tick: int
    coupling: ResolvedCoupling
    stepper: AdaptiveStepper | None
    extrapolation: Extrapolation | None
    _contracts: dict[tuple[str, str], Contract]
    _stop_slot: tuple[str, int] | None

    if TYPE_CHECKING:

        def _checkpoint_ticks(self, n_end: int) -> tuple[list[int], int | None]: ...

        def _checkpoint_due(self, t: float, asked: bool, rolling: bool) -> None: ...

    def _couple(self) -> None:
        """After initialization: extrapolated couplings, or the adaptive master's stepper."""
        alg, cp = self.algorithm, self.coupling
        assert alg is not None
        if self.algorithm_name == "adaptive":
            # a component keeps its rate when its FMU needs a fixed step, when it is given a step
            # of its own, or when a contract gives an output of its a rate (a sampled design)
            rated = {comp for (comp, conn), c in self._contracts.items() if c.rate
                     and self.structure.components[comp].connectors[conn].kind == "output"}  # fmt: skip
            fixed = {}
            for n, dec in self.decimations.items():
                c = self.structure.components.get(n)
                if c is not None and (dec > 1 or not c.model.can_handle_variable_step or n in rated):
                    fixed[n] = dec * self.grid.h0
            self.stepper = AdaptiveStepper(
                alg, cp.adaptive, self.start_time, self.stop_time, self.grid.h0, fixed
            )
            self.decimations = {n: 1 for n in self.decimations}  # every accepted step is recorded
            return
        inputs = extrapolated_inputs(alg, cp.extrapolation, cp.extrapolate)
        if inputs:
            self.extrapolation = Extrapolation(alg, inputs)

    def _step_loop(self, n_end: int, pacer: Pacer) -> str | None:
        """Step from :attr:`tick` to ``n_end``; return why it stopped early (None: it did not)."""
        alg = self.algorithm
        assert alg is not None
        stop_vec = alg.values[self._stop_slot[0]] if self._stop_slot else None
        stop_idx = self._stop_slot[1] if self._stop_slot else 0
        check = self.options.check_finite
        progress = self.options.progress
        observers = self.observers
        grid = self.grid
        beacon = self.options.beacon
        ranges = self.range_monitor
        scan = _scanner(alg, check, ranges)
        every = max(1, n_end // 200)
        at, rolling = self._checkpoint_ticks(n_end)
        due = set(at)
        # near the end, a component whose period would run past the stop time waits for the
        # last, shorter step; before that the (native) loop runs undisturbed
        n_safe = max(0, n_end - alg.max_decimation + 1)
        tick = self.tick
        # runs of steps in C where nothing in Python needs each one (after the first step,
        # which builds the native stepper): the same steps, rows and bits (cosim.native_loop)
        loop: NativeLoop | None = None
        try_loop = not pacer.factor
        stop = (self._stop_slot[0], self._stop_slot[1]) if self._stop_slot else None
        try:
            while tick < n_end:
                terminated = None
                if try_loop and tick < n_safe and alg._native is not None:
                    if loop is None:
                        needs = bool(check or ranges is not None)
                        loop = NativeLoop.build(alg, observers, scan, needs, stop, beacon)
                        try_loop = loop is not None
                    if loop is not None:
                        n = loop.limit(tick, n_safe, at, rolling, every if progress is not None else None)
                        if n > 0:
                            done, why = loop.run(tick, n)
                            tick += done
                            self.tick = tick
                            if why == RUN_LOOK:  # the last step's look found something: checked below
                                terminated = bool(loop.stepper.result.terminated)
                            elif why == RUN_FAILED:  # the next step failed: its error (or its end)
                                terminated = loop.stepper.failed(tick)
                                tick += 1
                                self.tick = tick
                                if beacon is not None:
                                    beacon.tick, beacon.time = tick, grid.time(tick)
                            else:  # every step done and recorded (the last maybe the run's end)
                                if progress is not None and tick % every == 0:
                                    progress(grid.time(tick), self.stop_time)
                                if why == RUN_TERMINATED:
                                    return f"terminated by component '{alg.terminated_by}'"
                                if why != RUN_ALL:
                                    return f"stop-when {self.stop_when}"
                                continue
                if terminated is None:
                    if tick < n_safe:
                        terminated = alg.step(tick)
                    else:
                        if tick == n_safe:
                            alg.sync_done(tick)
                        terminated = alg.step_near_end(tick, n_end)
                    tick += 1
                    self.tick = tick
                    if beacon is not None:
                        beacon.tick = tick
                        beacon.time = grid.time(tick)
                t = grid.time(tick)
                if scan is None or scan():  # (the kernel's look found something, or there is none)
                    if check:
                        alg.check_finite(t)
                    if ranges is not None:
                        ranges.check(t)
                if tick in due or (rolling and tick % rolling == 0):  # after the step, before the observers
                    self._checkpoint_due(t, tick in due, bool(rolling and tick % rolling == 0))
                for ob in observers:  # a stopping violation leaves the last good sample last
                    ob.sample(tick, t)
                if pacer.factor:
                    pacer.wait(t)
                if progress is not None and tick % every == 0:
                    progress(t, self.stop_time)
                if terminated:
                    return f"terminated by component '{alg.terminated_by}'"
                if stop_vec is not None and stop_vec[stop_idx]:
                    return f"stop-when {self.stop_when}"
        finally:
            self.tick = tick
        if n_safe >= n_end:
            alg.sync_done(tick)  # the native loop ran to the end: where each step ended
        return None

    def _adaptive_loop(self, pacer: Pacer) -> str | None:
        """Step with error-controlled steps to the stop time; return why it stopped early, or None."""
        alg, stepper = self.algorithm, self.stepper
        assert alg is not None and stepper is not None
        stop_vec = alg.values[self._stop_slot[0]] if self._stop_slot else None
        stop_idx = self._stop_slot[1] if self._stop_slot else 0
        progress, ranges = self.options.progress, self.range_monitor
        while stepper.t < self.stop_time:
            terminated = stepper.advance(alg.pre_tick, alg.post_tick)
            self.tick += 1
            t = stepper.t
            if self.options.check_finite:
                alg.check_finite(t)
            if ranges is not None:
                ranges.check(t)
            for ob in self.observers:
                ob.sample(self.tick, t)
            if pacer.factor:
                pacer.wait(t)
            if progress is not None:
                progress(t, self.stop_time)
            if terminated:
                return f"terminated by component '{stepper.terminated_by}'"
            if stop_vec is not None and stop_vec[stop_idx]:
                return f"stop-when {self.stop_when}"
        return None

    def _loop_notes(self) -> list[str]:
        """Return what the run says of the algebraic loops it breaks by a delay rather than solves."""
        assert self.algorithm is not None
        return [
            f"the algebraic loop {g.name} is broken by a one-step delay ({g.broken}): its outputs lag "
            "its inputs by a step"
            for g in self.algorithm.loops
            if g.broken is not None
        ]

    @property
    def step_log(self) -> list[dict[str, float]]:
        """With ``--algorithm adaptive``: each accepted step's end time, size, error and rejections."""
        return self.stepper.log if self.stepper is not None else []

    def _last_step(self, notes: list[str]) -> tuple[str, float]:
        """Take every component to the stop time in one shorter step; return (reason, end time)."""
        alg, grid, tick = self.algorithm, self.grid, self.tick
        assert alg is not None
        reason = "stop time"
        end_time = grid.time(tick)
        terminated, short = alg.step_final(tick, self.stop_time)
        if abs(self.stop_time - grid.time(tick)) > 1e-9 * max(1.0, abs(self.stop_time)) and not short:
            end_time = self.stop_time
            if self.options.check_finite:
                alg.check_finite(end_time)
            for ob in self.observers:
                _sample_final(ob, tick + 1, end_time)
        if terminated:
            reason = f"terminated by component '{alg.terminated_by}'"
        if short:
            notes.append(
                f"the stop time {self.stop_time:g} s is not a multiple of the communication step of "
                f"{', '.join(short)}, whose FMU cannot take a shorter last step "
                "(canHandleVariableCommunicationStepSize is false): the run ends at "
                f"{grid.time(tick):g} s. Choose a step that divides the stop time to reach it."
            )
            log.warning("%s", notes[-1])
        return reason, end_time


class Pacer:
    """Paces the steps to the wall clock (``--realtime``), counting the steps finished late."""

    def __init__(self, factor: float | None, t0: float) -> None:
        self.factor = factor
        self.t0 = t0
        self.wall0 = _time.perf_counter()
        self.overruns = 0
        self.worst = 0.0

    def wait(self, t: float) -> None:
        """Sleep until the wall clock reaches simulated time ``t`` (or count it late)."""
        assert self.factor
        late = _time.perf_counter() - (self.wall0 + (t - self.t0) / self.factor)
        if late > 0:
            self.overruns += 1
            self.worst = max(self.worst, late)
        else:
            _time.sleep(-late)

    def report(self, steps: int) -> dict[str, float] | None:
        """Return the summary's ``realtime`` entry (None without pacing)."""
        if not self.factor:
            return None
        return {
            "factor": self.factor,
            "steps": steps,
            "overruns": self.overruns,
            "overrun_fraction": self.overruns / steps if steps else 0.0,
            "worst_lateness_s": self.worst,
        }
