"""Runs of base steps in the native kernel's loop, when nothing in Python needs each one.

The fixed-grid loop (:meth:`cosim.stepping.Stepping._step_loop`) does, after each base step,
the supervisor's beacon, the finite and range checks, the checkpoints due, the observers,
the pacing, the progress and the stop condition. When the system steps in C (no Python
hooks around the steps, no pacing) and the observers only read the recorder's snapshot,
:func:`cosim_run` does the per-step part itself over a run of steps: the beacon, the look
of :func:`cosim_scan`, the recorder's snapshot row and the stop condition; a run ends
before any step whose aftermath needs Python (a checkpoint due, the recorder's flush, the
progress shown), at a failure, or where the look finds something, and Python's loop does
that step's part as before. Same steps, same rows, same bits; about 10 us less a step.
"""

from __future__ import annotations

import ctypes
import math
from typing import Any

from .native import RUN_ALL, RUN_FAILED, RUN_LOOK, RUN_STOP, RUN_TERMINATED, Loop

__all__ = ["NativeLoop", "RUN_ALL", "RUN_FAILED", "RUN_LOOK", "RUN_STOP", "RUN_TERMINATED"]

_SIG = {"Real": 0, "Integer": 1, "Boolean": 2}


class NativeLoop:
    """The kernel's loop over runs of base steps, for one stepping loop (see the module)."""

    #: the longest run of steps in C: Python regains control at least this often (a Ctrl-C is
    #: seen between runs, which a run with no recorder would otherwise leave to its end)
    MAX_RUN = 1000

    def __init__(
        self, stepper: Any, recorder: Any, scan: Any, stop: tuple[str, int] | None, beacon: Any
    ) -> None:
        self.stepper = stepper
        self.recorder = recorder
        self.grid = stepper.alg.grid
        self.why = ctypes.c_int32(0)
        self.loop = lp = Loop()
        if scan is not None:  # cosim_scan's bound arguments (stepping._scanner)
            _, lp.n_checked, lp.idx, lp.lo, lp.hi, lp.m = scan.args
        self._scan = scan  # (its arrays stay alive with it)
        lp.stop_sig, lp.stop_slot = (_SIG[stop[0]], stop[1]) if stop is not None else (-1, 0)
        if beacon is not None:
            lp.beacon_tick = ctypes.addressof(beacon) + type(beacon).tick.offset
            lp.beacon_time = ctypes.addressof(beacon) + type(beacon).time.offset

    @classmethod
    def build(
        cls,
        alg: Any,
        observers: list[Any],
        scan: Any,
        needs_scan: bool,
        stop: tuple[str, int] | None,
        beacon: Any,
    ) -> NativeLoop | None:
        """Return the loop for this algorithm and these observers, or None when Python must see each step."""
        from .kernel import NativeStepper

        stepper = alg._native
        if not isinstance(stepper, NativeStepper) or alg.pre_tick or alg.post_tick or alg._outputs_map:
            return None
        if needs_scan and scan is None:
            return None
        recorder = None
        for ob in observers:
            if getattr(ob, "quiet_sample", False):
                continue
            take = getattr(ob, "rows_free", None)
            if recorder is not None or take is None or take() is None:
                return None
            recorder = ob
        if recorder is not None and not recorder.same_vectors(alg._base):
            return None
        return cls(stepper, recorder, scan, stop, beacon)

    def limit(self, tick: int, n_safe: int, due: list[int], rolling: int | None, every: int | None) -> int:
        """Return how many steps from ``tick`` may run in C.

        None of them may need Python afterwards, but the last may be the recorder's flush or
        the progress shown; a checkpoint's step is left to Python.
        """
        n = min(n_safe - tick, self.MAX_RUN)
        for d in due:  # (sorted) a checkpoint after the step, before the observers: in Python
            if d > tick:
                n = min(n, d - 1 - tick)
                break
        if rolling:
            n = min(n, (tick // rolling + 1) * rolling - 1 - tick)
        if every:
            n = min(n, (tick // every + 1) * every - tick)
        rec = self.recorder
        if rec is not None and n > 0:
            n = min(n, rec.rows_free(), self._first_at(tick + 1, rec.next_flush) - tick)
        return max(n, 0)

    def _first_at(self, c: int, t: float) -> int:
        """Return the first tick from ``c`` on whose time is at least ``t`` (the grid's own times)."""
        g = self.grid
        if g.time(c) >= t:
            return c
        k = max(c, math.ceil((t - g.t0) / g.h0))
        while g.time(k) < t:
            k += 1
        while k - 1 > c and g.time(k - 1) >= t:
            k -= 1
        return k

    def run(self, tick: int, n: int) -> tuple[int, int]:
        """Step ``n`` base steps from ``tick`` in C; return the steps completed and why it returned.

        The rows recorded are handed to the recorder (all the steps completed, but the last
        after RUN_LOOK, which Python checks and records).
        """
        rec, lp = self.recorder, self.loop
        if rec is not None:
            ticks, times, vectors = rec.row_pointers()
            lp.ticks, lp.times = ticks, times
            (lp.snap_r, lp.n_r), (lp.snap_i, lp.n_i), (lp.snap_b, lp.n_b) = vectors
        done = self.stepper.run(tick, n, lp, self.why)
        why = self.why.value
        if rec is not None:
            rec.took(done - 1 if why == RUN_LOOK else done)
        return done, why
