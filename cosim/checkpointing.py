"""Taking checkpoints of a running execution, and going on from one (the execution's half).

:class:`Checkpointing` is a part of :class:`cosim.execution.Execution`: it checks before a
run that every FMU can save its state, takes a checkpoint at the ticks the run asks for
(after the step, before the observers look), and restores one into a freshly initialized
execution: every FMU's state, the signals, the manipulators and the monitor, then what the
branch changes (tunable parameters, inputs, the seed of the noise, more faults).

What a branch may change, and what it may not (FMI 2.0 section 4.2.4): after a restore an
FMU accepts its inputs and tunable parameters; a fixed parameter with another value than at
the checkpoint is refused by name.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .checkpoint import Checkpoint, incompatibilities, load_observer_state, manifest, observer_state
from .errors import InputError, UsageError
from .values import component_seed, parse_value

if TYPE_CHECKING:
    from .algorithm import FixedStepAlgorithm
    from .faults import Manipulator
    from .fmi import Slave
    from .monitors import RangeMonitor
    from .system import Port, SystemStructure
    from .time import TimeGrid

__all__ = ["Checkpointing", "checkpoint_name"]

log = logging.getLogger(__name__)


def checkpoint_name(stem: str, time: float) -> str:
    """Return the file name of a checkpoint at ``time``: ``<stem>.t<time>.checkpoint``."""
    return f"{stem}.t{time:g}.checkpoint"


class Checkpointing:
    """Checkpoints of an execution (mixed into :class:`~cosim.execution.Execution`)."""

    structure: SystemStructure
    slaves: dict[str, Slave]
    algorithm: FixedStepAlgorithm | None
    grid: TimeGrid
    observers: list[Any]
    manipulators: list[Manipulator]
    range_monitor: RangeMonitor | None
    range_violations: dict[str, tuple[float, float, int]]
    decimations: dict[str, int]
    start_time: float
    stop_time: float
    stop_when: str | None
    algorithm_name: str
    tick: int
    options: Any
    start_from: Checkpoint | None
    #: the checkpoints this run wrote: (time, file)
    checkpoints_written: list[tuple[float, Path]]

    # -- before the run ----------------------------------------------------------------------

    def _check_state_support(self) -> None:
        """Refuse, before anything runs, a checkpoint of a system whose FMUs cannot save their state."""
        from .fmi.slave import state_support

        o = self.options
        if not (o.checkpoint_at or o.checkpoint_every or self.start_from is not None):
            return
        why = []
        for name, c in self.structure.components.items():
            reason = state_support(c.model)
            if reason is None and c.interface == "ModelExchange" and not c.model.can_get_set_state:
                reason = "its model-exchange interface does not declare canGetAndSetFMUstate"
            if reason is not None:
                why.append(f"'{name}' ({Path(c.source).name}): {reason}")
        if why:
            what = "go on from a checkpoint" if self.start_from is not None else "take a checkpoint"
            raise UsageError(
                f"Cannot {what} of '{self.structure.shown}': a checkpoint holds every FMU's state, and "
                f"{len(why)} of its FMUs cannot save theirs: {'; '.join(why)}. Nothing was run. Run "
                "without checkpoints, or replace the component(s) with FMUs that declare "
                "canGetAndSetFMUstate and canSerializeFMUstate."
            )

    def _checkpoint_ticks(self, n_end: int) -> tuple[list[int], int | None]:
        """Return the ticks of ``checkpoint_at`` (sorted, within the run) and the rolling period."""
        o = self.options
        ticks = []
        for t in o.checkpoint_at:
            k = math.ceil((float(t) - self.start_time) / self.grid.h0 - 1e-9)
            if k <= self.tick or k > n_end:
                log.warning("a checkpoint at t = %g s is outside this run (%g to %g s): not taken",
                            t, self.grid.time(self.tick), self.stop_time)  # fmt: skip
                continue
            ticks.append(k)
        every = None
        if o.checkpoint_every:
            every = max(1, self.grid.ticks(float(o.checkpoint_every)))
        return sorted(set(ticks)), every

    # -- taking one ------------------------------------------------------------------------

    def checkpoint(self) -> Checkpoint:
        """Return a checkpoint of the execution as it is now (between two steps)."""
        alg = self.algorithm
        if alg is None:
            raise UsageError("Execution.checkpoint(): the execution is not initialized yet.")
        states = {name: s.save_state() for name, s in self.slaves.items()}
        observers: dict[str, bytes] = {}
        for ob in self.observers:
            take = getattr(ob, "checkpoint", None)
            if take is not None:
                observers.setdefault(type(ob).__name__, observer_state(take()))
        extrapolation = getattr(self, "extrapolation", None)
        master = {
            "manipulators": [m.state() for m in self.manipulators],
            "extrapolation": extrapolation.state() if extrapolation is not None else None,
            "range_violations": {
                k: list(v) for k, v in (self.range_monitor.violations if self.range_monitor else {}).items()
            },
        }
        run = {
            "start_time": self.start_time,
            "stop_time": self.stop_time,
            "base_step": self.grid.h0,
            "decimations": dict(self.decimations),
            "algorithm": self.algorithm_name,
            "stop_when": self.stop_when,
            "seed": self._trunk_seed(),
            "params": {k: _jsonable(v) for k, v in self._trunk_params().items()},
        }
        recording = {"path": str(self.options.recording) if self.options.recording else None}
        t = self.grid.time(self.tick)
        faults = [(m.scenario.file, m.scenario.text) for m in self.manipulators]
        return Checkpoint(
            manifest(self.structure, self.tick, t, run, recording),
            states,
            {st: v.copy() for st, v in alg.values.items()},
            master,
            observers,
            faults,
        )

    def _write_checkpoint(self, path: Path) -> Path:
        cp = self.checkpoint()
        cp.write(path)
        self.checkpoints_written.append((cp.time, path))
        log.info("checkpoint at t = %g s: %s", cp.time, path)
        return path

    def _trunk_params(self) -> dict[str, Any]:
        if self.start_from is not None:
            return {**self.start_from.run["params"], **self.options.params}
        return dict(self.options.params)

    def _trunk_seed(self) -> int | None:
        if self.start_from is not None and self.options.seed is None:
            seed: int | None = self.start_from.run["seed"]
            return seed
        seed = self.options.seed
        return None if seed is None else int(seed)

    # -- going on from one ---------------------------------------------------------------------

    def _adopt(self, cp: Checkpoint) -> None:
        """Take the checkpoint's run settings (before the times are resolved) and check its identity."""
        bad = incompatibilities(cp, self.structure)
        if bad:
            raise InputError(
                f"The checkpoint '{cp.path}' is not of this system ('{self.structure.shown}'): "
                f"{'; '.join(bad)}. Nothing was run. Go on from a checkpoint of this very system "
                "(the same FMUs and files), or take a new one."
            )
        run = cp.run
        o = self.options
        o.start_time = run["start_time"]
        o.step_size = run["base_step"]
        o.component_steps = {
            n: run["base_step"] * d for n, d in run["decimations"].items() if n in self.structure.components
        }
        o.algorithm = o.algorithm or run["algorithm"]
        if o.algorithm != run["algorithm"]:
            raise UsageError(
                f"--algorithm {o.algorithm}: the checkpoint '{cp.path}' was taken under {run['algorithm']}; "
                "a run goes on under the master algorithm it was taken with."
            )
        if o.stop_time is None and run["stop_time"] > cp.time + 0.5 * run["base_step"]:
            # the run it was taken from goes on to its stop time; a run that stopped at its
            # checkpoint (a trunk) leaves the system's own stop time to the runs gone on from it
            o.stop_time = run["stop_time"]
        if o.stop_when is None:
            o.stop_when = run["stop_when"]

    def _restore(self, cp: Checkpoint) -> None:
        """After initialization: make the checkpoint the execution's state, then apply the branch."""
        alg = self.algorithm
        assert alg is not None
        for name, s in self.slaves.items():
            s.load_state(cp.fmu_states[name])
        for st, v in alg.values.items():
            saved = cp.signals[st]
            v[: len(saved)] = saved[: len(v)]
        self.tick = cp.tick
        alg.sync_done(cp.tick)
        reseed = (
            self.options.seed
            if self.options.seed is not None and self.options.seed != cp.run["seed"]
            else None
        )
        for m, st in zip(self.manipulators, cp.master["manipulators"], strict=False):
            m.load_state(st, reseed)
        extrapolation = getattr(self, "extrapolation", None)
        if extrapolation is not None and cp.master.get("extrapolation"):
            extrapolation.load_state(cp.master["extrapolation"])
        self._branch(cp, reseed)

    def _branch(self, cp: Checkpoint, reseed: int | None) -> None:
        """Apply what a branch changes: parameters and inputs, and the seed of every FMU's noise."""
        changes: list[tuple[Port, Any]] = []
        refused = []
        for key, text in self.options.params.items():
            if key in getattr(self, "_tolerance_params", set()):
                continue
            port = self.structure.port(key)
            v = port.variable
            was = cp.run["params"].get(key)
            value = parse_value(port, text)
            if v.causality == "parameter" and v.variability in ("fixed", "constant"):
                if was is None or parse_value(port, was) != value:
                    held = was if was is not None else "its start value"
                    refused.append(f"{port.name} ({v.variability}; {held} at the checkpoint)")
                continue
            changes.append((port, value))
        if refused:
            raise UsageError(
                f"Going on from the checkpoint '{cp.path}' (t = {cp.time:g} s) cannot change a fixed "
                f"parameter: {', '.join(refused)}. FMI lets an FMU's inputs and tunable parameters change "
                "after a restore, not its fixed parameters: vary it from the start (a run, or a study's "
                "trunk), or make the parameter tunable in the FMU."
            )
        if reseed is not None:
            for name, c in self.structure.components.items():
                sv = c.model.by_name.get("seed")
                if sv is None or sv.causality != "parameter" or sv.signal_type != "Integer":
                    continue
                if sv.variability == "tunable":
                    from .system import Port

                    changes.append((Port(name, sv), component_seed(reseed, name)))
                else:
                    log.warning("component %s: its seed is %s, so its noise goes on as at the checkpoint",
                                name, sv.variability)  # fmt: skip
        for port, value in changes:
            if port.component not in self.slaves:
                assert self.algorithm is not None
                self.algorithm.set_system_value(port, value)
                continue
            vals = list(value) if isinstance(value, tuple) else [value]
            self.slaves[port.component].set_values(port.variable.type, [port.variable.value_reference], vals)

    def _restore_observer(self, ob: Any, cp: Checkpoint) -> None:
        data = cp.observers.get(type(ob).__name__)
        restore = getattr(ob, "restore", None)
        if data is not None and restore is not None:
            restore(load_observer_state(data))


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, tuple | list):
        return [_jsonable(v) for v in x]
    if isinstance(x, str | int | float | bool) or x is None:
        return x
    return str(x)
