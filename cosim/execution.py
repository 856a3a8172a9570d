"""Execution: owns the slaves, the algorithm and the observers of one run.

Lifecycle: ``with Execution(structure, ...) as ex: result = ex.run()``. Entering
instantiates every slave; :meth:`Execution.run` initializes, steps to the stop
condition and tells the observers; leaving terminates and frees every slave, also
when something failed. A failure is raised after the observers have closed their
recordings, so a run that fails at time t leaves a valid recording up to t.
"""

from __future__ import annotations

import ctypes
import logging
import math
import time as _time
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .adaptive import AdaptiveStepper
from .algorithm import FixedStepAlgorithm
from .checkpoint import Checkpoint, read_checkpoint
from .checkpointing import Checkpointing, checkpoint_name
from .coupling import MASTER_PARAMS, Coupling, resolve
from .errors import CosimError, UsageError
from .extrapolation import Extrapolation
from .faults import FaultScenario, Manipulator, load_faults, parse_faults
from .fmi import Slave
from .inputs import install_inputs
from .monitors import RangeMonitor, contract_rate_violations, contracts
from .signals import Signals, n_elements
from .ssp.annotations import Contract
from .stepping import Pacer, Stepping
from .system import Port, SystemStructure
from .time import TimeGrid, common_base_step, decimation
from .values import component_seed, parse_value

__all__ = ["RunOptions", "RunResult", "Observer", "Execution", "parse_value", "component_seed", "Beacon"]

log = logging.getLogger(__name__)


class Beacon(ctypes.Structure):
    """Where a run is, kept in memory a supervising process can read (``cosim run``).

    ``phase`` is one of :attr:`PHASES`; ``component`` indexes the system's components,
    ``where`` (during stepping) is {the plan being stepped, the call (0 set, 1 step,
    2 get), a call counter}, written by the stepping loop itself.
    """

    _fields_ = [
        ("tick", ctypes.c_int64),
        ("time", ctypes.c_double),
        ("phase", ctypes.c_int32),
        ("component", ctypes.c_int32),
        ("where", ctypes.c_int32 * 3),
        ("pad", ctypes.c_int32),
    ]
    PHASES = ("loading", "instantiating", "initializing", "stepping", "terminating", "done")

    def at(self, phase: str, component: int = -1) -> None:
        """Record the phase (and component) the run enters."""
        self.phase = self.PHASES.index(phase)
        self.component = component
        self.where[2] += 1


@dataclass
class RunOptions:
    """How to run a system; None means "from the SSD, the FMU, or the default"."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    stop_when: str | None = None
    seed: int | None = None
    component_steps: Mapping[str, float] = field(default_factory=dict)
    inputs: Mapping[str, tuple[NDArray[Any], NDArray[Any]]] = field(default_factory=dict)
    check_finite: bool = True
    debug_logging: bool = False
    progress: Callable[[float, float], None] | None = None
    #: time each component's do_step (the Python stepping path is used, so the total is
    #: a little slower than an unprofiled run); results in :attr:`Execution.profile`
    profile: bool = False
    #: what a Real signal outside its declared min/max does: "off", "warn" (once per
    #: variable, counted in the result) or "stop" (a RangeError naming it)
    range_policy: str = "warn"
    #: pace the steps to the wall clock: simulated seconds per wall second (None: as fast
    #: as possible); overruns (steps finished after their wall-clock deadline) are counted
    realtime: float | None = None
    #: relative tolerance of model-exchange FMUs: one value for all, or per component
    tolerance: float | None = None
    tolerances: Mapping[str, float] = field(default_factory=dict)
    #: components hosted in worker processes of their own ("all" for every one); the SSD's
    #: ``cosim:Component isolate="true"`` adds to it, ``no_isolate`` removes from it
    isolate: Collection[str] | str = ()
    no_isolate: Collection[str] = ()
    #: seconds an isolated FMU's call may take before its worker is killed (None: no limit)
    step_timeout: float | None = None
    #: components confined by the kernel in their worker (:mod:`cosim.sandbox`; "all" for every
    #: one); the SSD's ``cosim:Component sandbox="true"`` adds to it, ``no_sandbox`` removes
    sandbox: Collection[str] | str = ()
    no_sandbox: Collection[str] = ()
    #: per sandboxed component, the HOST:PORT endpoints it may reach
    allow_net: Mapping[str, Sequence[str]] = field(default_factory=dict)
    #: a sandboxed FMU's data memory, in bytes (None: 4 GiB)
    memory_limit: int | None = None
    #: where the run is, for a supervising process (see :class:`Beacon`)
    beacon: Beacon | None = None
    #: fault scenario files (OSP's format, and cosim's extensions: :mod:`cosim.faults`)
    faults: Sequence[str | Path] = ()
    #: simulated times at which to write a checkpoint into ``checkpoint_dir`` (:mod:`cosim.checkpoint`)
    checkpoint_at: Sequence[float] = ()
    checkpoint_dir: Path | None = None
    #: the name the checkpoints' files start with (default: the system's name)
    checkpoint_stem: str | None = None
    #: a rolling checkpoint every so many simulated seconds, overwriting ``checkpoint_file``
    checkpoint_every: float | None = None
    checkpoint_file: Path | None = None
    #: go on from this checkpoint (a :class:`~cosim.checkpoint.Checkpoint` or its file)
    start_from: Any = None
    #: the recording this run writes, named in its checkpoints (so that a run that goes on from
    #: one continues it)
    recording: Path | None = None
    #: algebraic loops, extrapolation and the adaptive master's settings (:mod:`cosim.coupling`)
    coupling: Coupling = field(default_factory=Coupling)


@dataclass
class RunResult:
    """What a run achieved."""

    success: bool
    stop_reason: str
    start_time: float
    end_time: float
    steps: int
    wall_time: float
    failure: str | None = None
    error: CosimError | None = None
    #: signals that left their declared range: "comp.var" -> (first time, value, count)
    range_violations: dict[str, tuple[float, float, int]] = field(default_factory=dict)
    #: with --realtime: factor, steps, overruns, worst lateness (s)
    realtime: dict[str, float] | None = None
    #: why the run ended short of the stop time, or other things the user should know
    notes: list[str] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return (self.end_time - self.start_time) / self.wall_time if self.wall_time > 0 else math.inf


class Observer(Protocol):
    """Read-only watcher of a run (recorders, progress). Called in this order."""

    def start(self, execution: Execution) -> None:
        """Prepare, once, after initialization and before the first step (time = start)."""

    def sample(self, tick: int, time: float) -> None:
        """See the state after every base step (at ``time``)."""

    def finish(self, result: RunResult) -> None:
        """Close, once, at the end (also after a failure)."""


class Execution(Checkpointing, Stepping):
    """One run of a :class:`~cosim.system.SystemStructure`."""

    def __init__(
        self,
        structure: SystemStructure,
        options: RunOptions | None = None,
        observers: Sequence[Observer] = (),
    ) -> None:
        self.structure = structure
        self.options = options or RunOptions()
        self.observers = list(observers)
        self.slaves: dict[str, Slave] = {}
        self._tolerance_params: set[str] = set()
        self.algorithm: FixedStepAlgorithm | None = None
        self._contracts: dict[tuple[str, str], Contract] = {}
        self.range_monitor: RangeMonitor | None = None
        self.range_violations: dict[str, tuple[float, float, int]] = {}
        self.tick = 0
        self.manipulators: list[Manipulator] = []
        self.checkpoints_written: list[tuple[float, Path]] = []
        #: per sandboxed component, what it may do and was denied (filled as the workers end)
        self.sandboxes: dict[str, Any] = {}
        self.start_from: Checkpoint | None = None
        self.extrapolation: Extrapolation | None = None
        if self.options.start_from is not None:
            cp = self.options.start_from
            self.start_from = cp if isinstance(cp, Checkpoint) else read_checkpoint(cp)
            self._adopt(self.start_from)
        self._resolve_times()

    # -- settings --------------------------------------------------------------------------

    def _resolve_times(self) -> None:
        s, o = self.structure, self.options
        ssd = s.ssd
        de = ssd.default_experiment if ssd else None
        models = [c.model for c in s.components.values()]
        single = models[0] if len(models) == 1 and ssd is None else None
        self.start_time = next(
            (
                x
                for x in (
                    o.start_time,
                    de.start_time if de else None,
                    single.default_start if single else None,
                )
                if x is not None
            ),
            0.0,
        )
        stop = next(
            (
                x
                for x in (o.stop_time, de.stop_time if de else None, single.default_stop if single else None)
                if x is not None
            ),
            None,
        )
        self.stop_time = float(stop) if stop is not None else self.start_time + 1.0
        if not self.stop_time > self.start_time:
            raise UsageError(
                f"The stop time ({self.stop_time:g} s) must be after the start time ({self.start_time:g} s)."
            )
        # component step: command line > SSD annotation > (the FMU's DefaultExperiment
        # stepSize, only when no base step is given) > the base step
        base = o.step_size or (ssd.master.base_step if ssd else None)
        steps: dict[str, float | None] = {}
        for name, c in s.components.items():
            h = o.component_steps.get(name) or c.step_size or (None if base else c.model.default_step)
            if single is not None and o.step_size:
                h = o.step_size
            steps[name] = h
        known = [h for h in steps.values() if h]
        if base is None:
            base = common_base_step(known) if known else (self.stop_time - self.start_time) / 500
        self.grid = TimeGrid(self.start_time, base)
        self.decimations = {
            n: decimation(h or base, base, what=f"communication step of component '{n}'")
            for n, h in steps.items()
        }
        for n, h in steps.items():
            if h and h != base * self.decimations[n] and not s.components[n].model.can_handle_variable_step:
                log.warning("component %s: step %g rounded to %g", n, h, base * self.decimations[n])
        if s.system_inputs or s.system_outputs:
            self.decimations[s.system_name] = 1
        self.algorithm_name = o.algorithm or (ssd.master.algorithm if ssd else None) or "gauss-seidel"
        self.stop_when = o.stop_when or (ssd.master.stop_when if ssd else None)
        self.coupling = resolve(o.coupling, ssd.master.coupling if ssd else None, o.params)
        self.stepper: AdaptiveStepper | None = None
        if self.algorithm_name == "adaptive" and (o.checkpoint_at or o.checkpoint_every or o.start_from):
            raise UsageError(
                "--algorithm adaptive takes steps of its own choosing; checkpoints (--checkpoint-at, "
                "--checkpoint-every, --from) are taken on the fixed-step grid: run gauss-seidel or jacobi."
            )

    # -- lifecycle -------------------------------------------------------------------------

    @property
    def fault_log(self) -> list[dict[str, Any]]:
        """Every fault event applied (activations, resets, expiries), in time order."""
        out: list[dict[str, Any]] = []
        for m in getattr(self, "manipulators", []):
            out += [dict(e, scenario=m.scenario.file) for e in m.log]
        return sorted(out, key=lambda e: e["time"])

    def _tolerance_param(self, name: str) -> float | None:
        """``--param COMP.tolerance=X`` for a model-exchange component without such a variable."""
        c = self.structure.components[name]
        single = self.structure.ssd is None
        for key in (f"{name}.tolerance", "tolerance") if single else (f"{name}.tolerance",):
            if key in self.options.params and "tolerance" not in c.model.by_name:
                self._tolerance_params.add(key)
                try:
                    return float(self.options.params[key])
                except (TypeError, ValueError):
                    raise UsageError(f"--param {key}={self.options.params[key]}: not a number.") from None
        return None

    @property
    def signals(self) -> Signals:
        """The signal vectors and their slots, for observers (known once initialized)."""
        if self.algorithm is None:
            raise UsageError("Execution.signals: the execution is not initialized yet.")
        return Signals(self.algorithm.values, self.algorithm.table)

    @property
    def step_order(self) -> list[str]:
        """The steps in the order they run: each component and the fault hooks beside it."""
        return [p.name for p in self.algorithm.plans] if self.algorithm is not None else []

    def sandboxed(self, name: str) -> bool:
        """Whether component ``name`` runs confined by the kernel (in a worker of its own)."""
        o = self.options
        if name in o.no_sandbox:
            return False
        return o.sandbox == "all" or name in o.sandbox or self.structure.components[name].sandbox

    def isolated(self, name: str) -> bool:
        """Whether component ``name`` runs in a worker process of its own."""
        o = self.options
        if self.sandboxed(name):
            return True
        if name in o.no_isolate or o.no_isolate == "all":
            return False
        return o.isolate == "all" or name in o.isolate or self.structure.components[name].isolate

    def sandbox_report(self) -> dict[str, Any]:
        """Per sandboxed component: what it may do and what it tried and was denied."""
        out: dict[str, Any] = {}
        for name, s in self.slaves.items():
            policy = getattr(s, "sandbox", None)
            if policy is None:
                continue
            s.read_denials()  # type: ignore[attr-defined]
            entry = {"allow_net": list(policy.allow_net), "memory_limit_MiB": policy.memory_limit >> 20}
            denials = getattr(s, "denials", None)
            entry.update(denials.report() if denials is not None else {})
            out[name] = entry
        return out

    def _make_slave(self, name: str) -> Slave:
        c = self.structure.components[name]
        if self.isolated(name):
            from .fmi.remote import RemoteSlave

            tol = None
            if c.interface == "ModelExchange":
                tol = (
                    self._tolerance_param(name)
                    or self.options.tolerances.get(name)
                    or self.options.tolerance
                    or c.tolerance
                )
            policy = None
            if self.sandboxed(name):
                from .sandbox import DEFAULT_MEMORY, SANDBOX_STEP_TIMEOUT_S, SandboxPolicy

                allowed = list(self.options.allow_net.get(name, ()))
                policy = SandboxPolicy(name, allowed, self.options.memory_limit or DEFAULT_MEMORY)
            return RemoteSlave(
                c.model,
                name,
                logging_on=self.options.debug_logging,
                interface=c.interface,
                tolerance=tol,
                timeout=self.options.step_timeout or (SANDBOX_STEP_TIMEOUT_S if policy is not None else None),
                sandbox=policy,
            )
        if c.interface == "ModelExchange":
            from .fmi.me import ModelExchangeSlave

            tol = (
                self._tolerance_param(name)
                or self.options.tolerances.get(name)
                or self.options.tolerance
                or c.tolerance
            )
            return ModelExchangeSlave(c.model, name, logging_on=self.options.debug_logging, tolerance=tol)
        return Slave(c.model, name, logging_on=self.options.debug_logging)

    def __enter__(self) -> Execution:
        beacon = self.options.beacon
        self._check_state_support()
        if any(self.sandboxed(n) for n in self.structure.components):
            from .sandbox import require

            self.host = require()  # refused, naming what is missing, before anything runs
        unknown = sorted(set(self.options.allow_net) - set(self.structure.components))
        if unknown:
            raise UsageError(f"--allow-net names {', '.join(unknown)}, which the system does not have.")
        try:
            for i, name in enumerate(self.structure.components):
                if beacon is not None:
                    beacon.at("instantiating", i)
                slave = self._make_slave(name)
                self.slaves[name] = slave
                slave.instantiate()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Terminate and free every slave (errors are logged, never raised)."""
        beacon = self.options.beacon
        names = list(self.structure.components)
        for name, s in reversed(list(self.slaves.items())):
            if beacon is not None:
                beacon.at("terminating", names.index(name))
            s.close()
        self.sandboxes.update(self.sandbox_report())  # (the workers' last reports are in now)
        self.slaves.clear()
        if beacon is not None:
            beacon.at("done")

    # -- initialization --------------------------------------------------------------------

    def _assignments(self) -> list[tuple[Port, Any, str]]:
        """Return the start values and parameters to set, in order (later ones win).

        Going on from a checkpoint, the FMUs are initialized as the checkpoint's run was
        (its parameters and seed); what the branch changes comes after the restore.
        """
        out: list[tuple[Port, Any, str]] = [(a.port, a.value, a.origin) for a in self.structure.parameters]
        cp = self.start_from
        seed = cp.run["seed"] if cp is not None else self.options.seed
        params = cp.run["params"] if cp is not None else self.options.params
        if seed is not None:
            for name, c in self.structure.components.items():
                v = c.model.by_name.get("seed")
                if v is not None and v.causality == "parameter" and v.signal_type == "Integer":
                    out.append((Port(name, v), component_seed(seed, name), "--seed"))
        for key, value in params.items():
            if key in self._tolerance_params:
                continue
            if key in MASTER_PARAMS and key.split(".")[0] not in self.structure.components:
                continue  # the master's loop settings (cosim.coupling)
            port = self.structure.port(key)
            if port.variable.causality not in ("parameter", "input"):
                raise UsageError(
                    f"--param {key}: variable '{port.name}' has causality "
                    f"'{port.variable.causality}'; only parameters and inputs can be set."
                )
            out.append((port, parse_value(port, value), "--param"))
        return out

    def _apply(self, assignments: list[tuple[Port, Any, str]]) -> None:
        final: dict[str, tuple[Port, Any]] = {}
        for port, value, _ in assignments:
            final[port.name] = (port, value)  # later assignments take precedence
        grouped: dict[tuple[str, str], tuple[list[int], list[Any]]] = {}
        self._system_values: list[tuple[Port, Any]] = []
        for port, value in final.values():
            if port.component not in self.slaves:
                self._system_values.append((port, value))  # a system connector: set in the signal table
                continue
            vrs, vals = grouped.setdefault((port.component, port.variable.type), ([], []))
            vrs.append(port.variable.value_reference)
            if isinstance(value, tuple | list):
                vals.extend(value)
            else:
                vals.append(value)
        for (comp, fmi_type), (vrs, vals) in grouped.items():
            try:
                self.slaves[comp].set_values(fmi_type, vrs, vals)
            except CosimError as e:
                names = [
                    p.name for p, _ in final.values() if p.component == comp and p.variable.type == fmi_type
                ]
                raise type(e)(f"{e} (setting the start values/parameters {', '.join(names[:6])})") from e

    def initialize(self) -> None:
        """Set up the experiment, apply parameters and propagate initial outputs."""
        if not self.slaves:
            raise UsageError("Execution.initialize() called outside the `with` block.")
        beacon = self.options.beacon
        names = list(self.structure.components)
        for name, s in self.slaves.items():
            if beacon is not None:
                beacon.at("initializing", names.index(name))
            s.setup(self.start_time, self.stop_time)
        self._apply(self._assignments())
        self.manipulators = [Manipulator(sc, self._trunk_seed()) for sc in self._fault_scenarios()]
        spare = sum(len(m.scenario.events) for m in self.manipulators)
        cp = self.coupling
        if cp.extrapolation or cp.extrapolate:
            spare += len(self.structure.connections)
        name = "gauss-seidel" if self.algorithm_name == "adaptive" else self.algorithm_name
        self.algorithm = FixedStepAlgorithm(
            self.structure, self.slaves, self.grid, self.decimations, name, spare, loops=cp.loops
        )
        for port, value in self._system_values:
            self.algorithm.set_system_value(port, value)
        install_inputs(self.structure, self.algorithm, self.slaves, self.options.inputs, self.start_time)
        for m in self.manipulators:
            m.install(self.structure, self.algorithm, self.slaves)
        for name, s in self.slaves.items():
            if beacon is not None:
                beacon.at("initializing", names.index(name))
            s.enter_initialization()
        if beacon is not None:
            beacon.at("initializing", -1)
        self.algorithm.propagate_initial_values()
        for name, s in self.slaves.items():
            if beacon is not None:
                beacon.at("initializing", names.index(name))
            s.exit_initialization()
        if beacon is not None:
            beacon.at("initializing", -1)
            self.algorithm.watch(beacon.where)
        self.algorithm.refresh_outputs()
        self._contracts = contracts(self.structure)
        self._couple()
        self._stop_slot = self._stop_signal()
        self.contract_violations = contract_rate_violations(self._contracts, self.grid, self.decimations)
        if self.options.profile:
            self._install_profiler()
        if self.start_from is not None:
            self._restore(self.start_from)

    def _fault_scenarios(self) -> list[FaultScenario]:
        """Return the run's fault scenarios: a checkpoint's (as it read them), then the run's own."""
        out = []
        if self.start_from is not None:
            out = [parse_faults(text, Path(name)) for name, text in self.start_from.faults]
        seen = {sc.text for sc in out}
        for f in self.options.faults:
            sc = load_faults(f)
            if sc.text not in seen:  # the trunk's own file given again: it is already there
                out.append(sc)
        return out

    def _install_profiler(self) -> None:
        """Wrap every component's do_step with a wall-clock timer."""
        assert self.algorithm is not None
        self.algorithm._native = False  # time each call in Python
        self.profile: dict[str, list[float]] = {}
        for name, slave in self.slaves.items():
            cell = self.profile.setdefault(name, [0.0, 0.0])  # seconds, calls
            inner = slave.do_step

            def timed(t: float, h: float, _inner: Any = inner, _cell: list[float] = cell) -> Any:
                t0 = _time.perf_counter()
                try:
                    return _inner(t, h)
                finally:
                    _cell[0] += _time.perf_counter() - t0
                    _cell[1] += 1

            slave.do_step = timed  # type: ignore[method-assign]

    def _stop_signal(self) -> tuple[str, int] | None:
        if not self.stop_when:
            return None
        port = self.structure.port(self.stop_when)
        if port.variable.signal_type != "Boolean":
            raise UsageError(
                f"--stop-when {self.stop_when}: the variable is {port.variable.type}; it must be a "
                "Boolean output."
            )
        assert self.algorithm is not None
        slot = self.algorithm.table.slots.get(port.name)
        if slot is None:
            raise UsageError(f"--stop-when {self.stop_when}: the variable is not an output.")
        return slot

    # -- values ----------------------------------------------------------------------------

    def reader(self, ports: Sequence[Port]) -> Callable[[], NDArray[np.float64]]:
        """Return a function giving the current values of ``ports`` as floats.

        Outputs come from the signal vectors at no FMI cost; any other variable
        (locals, states, parameters, inputs) is read from its FMU when called.
        """
        assert self.algorithm is not None
        alg = self.algorithm
        row = np.zeros(len(ports))
        direct: dict[str, tuple[list[int], list[int]]] = {}
        extra: list[tuple[Any, list[int], Any]] = []  # (IoGroup, row positions, values taken)
        by_comp: dict[tuple[str, str], tuple[list[int], list[int]]] = {}
        for i, p in enumerate(ports):
            slot = alg.table.slots.get(p.name)
            if slot is not None:
                d = direct.setdefault(slot[0], ([], []))
                d[0].append(i)
                d[1].append(slot[1])
            else:
                b = by_comp.setdefault((p.component, p.variable.type), ([], []))
                b[0].append(i)
                b[1].append(p.variable.value_reference)
        for (comp, fmi_type), (idx, vrs) in by_comp.items():
            model = self.structure.components[comp].model
            uniq: list[int] = []
            offset: dict[int, int] = {}
            n = 0
            for vr in vrs:
                if vr not in offset:
                    offset[vr] = n
                    uniq.append(vr)
                    var = next(
                        (v for v in model.variables if v.value_reference == vr and v.type == fmi_type), None
                    )
                    n += max(1, n_elements(var)) if var is not None else 1
            group = self.slaves[comp].io(fmi_type, uniq, n)
            pos = [offset[ports[i].variable.value_reference] + ports[i].variable.index for i in idx]
            extra.append((group, idx, np.asarray(pos, dtype=np.intp)))
        direct_np = [(alg.values[st], np.asarray(i), np.asarray(sl)) for st, (i, sl) in direct.items()]

        def read() -> NDArray[np.float64]:
            for vec, idx, slots in direct_np:
                row[idx] = vec[slots]
            for io, pos, sel in extra:
                row[pos] = io.get()[sel]
            return row

        return read

    # -- running ---------------------------------------------------------------------------

    def run(self) -> RunResult:
        """Initialize (if not done), step to the stop condition and return the result."""
        t_wall = _time.perf_counter()
        self.tick = getattr(self, "tick", 0)
        result: RunResult | None = None
        started: list[Observer] = []
        try:
            if self.algorithm is None:
                self.initialize()
            assert self.algorithm is not None
            for ob in self.observers:
                ob.start(self)
                started.append(ob)
                if self.start_from is not None:
                    self._restore_observer(ob, self.start_from)
            t = self.grid.time(self.tick)
            for ob in self.observers:
                ob.sample(self.tick, t)
            if self.options.check_finite:
                self.algorithm.check_finite(t)
            self.range_monitor = RangeMonitor.build(
                self.structure, self.signals, self._contracts, self.options.range_policy
            )
            self.range_violations = self.range_monitor.violations if self.range_monitor else {}
            if self.start_from is not None:
                saved = self.start_from.master.get("range_violations", {})
                self.range_violations.update({k: (v[0], v[1], int(v[2])) for k, v in saved.items()})
            pacer = Pacer(self.options.realtime, self.grid.time(self.tick))
            if self.options.beacon is not None:
                self.options.beacon.at("stepping")
            notes = self._loop_notes()
            if self.stepper is not None:
                reason = self._adaptive_loop(pacer) or "stop time"
                end_time = self.stepper.t
            else:
                n_end = self.grid.ticks(self.stop_time - self.start_time)
                early = self._step_loop(n_end, pacer)
                end_time = self.grid.time(self.tick)
                if early is None:
                    reason, end_time = self._last_step(notes)
                else:
                    reason = early
            wall = _time.perf_counter() - t_wall
            result = RunResult(True, reason, self.start_time, end_time, self.tick, wall)
            result.notes = notes
            result.range_violations = self.range_violations
            result.realtime = pacer.report(self.tick)
            return result
        except CosimError as e:
            result = self._failed(t_wall, "error", str(e), e)
            raise
        finally:
            if result is None:
                result = self._failed(t_wall, "interrupted", "interrupted")
                self._final_time = self.grid.time(self.tick)
            for ob in started:
                try:
                    ob.finish(result)
                except Exception:
                    log.exception("observer %r failed to finish", ob)
            self.result = result

    def _failed(self, t_wall: float, reason: str, failure: str, error: CosimError | None = None) -> RunResult:
        t = self.stepper.t if self.stepper is not None else self.grid.time(self.tick)
        wall = _time.perf_counter() - t_wall
        return RunResult(False, reason, self.start_time, t, self.tick, wall, failure, error)

    def _checkpoint_due(self, t: float, asked: bool, rolling: bool) -> None:
        """Write the checkpoint(s) due at ``t``: one asked for at this time, the rolling one."""
        o = self.options
        stem = o.checkpoint_stem or self.structure.name
        if asked:
            folder = Path(o.checkpoint_dir) if o.checkpoint_dir is not None else Path.cwd()
            self._write_checkpoint(folder / checkpoint_name(stem, t))
        if rolling:
            self._write_checkpoint(Path(o.checkpoint_file or f"{stem}.checkpoint"))
