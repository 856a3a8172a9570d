"""Fault injection: OSP (libcosim) scenario files, and cosim's own faults, on any signal.

A scenario file (JSON or YAML, as libcosim reads them) lists events::

    {"defaults": {"model": "dvl", "action": "override"},
     "events": [{"time": 5.0, "variable": "valid", "value": false},
                {"time": 10.0, "variable": "valid", "action": "reset"}],
     "end": 60.0}

``time`` is in seconds from the run's start; an event fires on the first step at or after
it. ``model`` is a component, ``variable`` one of its FMU variables. OSP's actions:
``override`` (the signal becomes ``value``), ``bias`` (plus ``value``) and ``reset`` (the
modifier goes). cosim's extensions:

===========  ==============================================  ======================
action       what the consumers receive                      keys
===========  ==============================================  ======================
``stuck``    the value at activation, held                   (``duration``)
``scale``    ``value`` times the signal                      ``value``
``noise``    the signal plus N(0, ``value``²), seeded         ``value`` (``seed``)
``dropout``  the last value before activation, then back     ``duration``
``delay``    the signal ``steps`` steps of its own ago        ``steps``
``drift``    the signal plus ``value`` × (t - t_activation)   ``value``
===========  ==============================================  ======================

Any event may have a ``duration`` (seconds) after which its modifier goes, and may be
triggered by a condition instead of a time: ``"when": "mission.phase == 4"`` (operators
``== != < <= > >=``) fires when the condition becomes true. ``end`` removes every modifier
at that time; without it, modifiers stay until reset (libcosim removes them one step after
its last event fires; cosim keeps them, so a file need not end with resets).

A manipulation acts on the signal as its consumers receive it: an output's modifier changes
the value in the signal table right after its FMU stepped (every consumer gets it, and the
recording shows it); an input's modifier changes what that one input receives. Events are
looked at after each step, before the observers sample: an output fault due at t shows in
the sample at t and feeds every step from t on. A recorded *input* is read from its FMU,
so its sample at t shows what the FMU held over the step that ended at t: an input fault
due at t shows from the next sample. Every event applied is kept
(:attr:`Manipulator.log`), recorded in the MCAP (``/faults`` channel, ``faults``
metadata) and listed in the run summary. The native stepping loop keeps running: the
modifiers are called from it.
"""

from __future__ import annotations

import json
import math
import operator
import re
import zlib
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError

if TYPE_CHECKING:
    from .algorithm import FixedStepAlgorithm
    from .fmi import Slave
    from .system import Port, SystemStructure

__all__ = ["FaultEvent", "FaultScenario", "load_faults", "parse_faults", "Manipulator", "ACTIONS"]

ACTIONS = {"override", "bias", "reset", "stuck", "scale", "noise", "dropout", "delay", "drift"}
_REAL_ONLY = {"scale", "noise", "drift"}
_OPS: dict[str, Callable[[float, float], bool]] = {
    "==": operator.eq,
    "!=": operator.ne,
    "<=": operator.le,
    ">=": operator.ge,
    "<": operator.lt,
    ">": operator.gt,
}
_WHEN = re.compile(r"^\s*(\S+)\s*(==|!=|<=|>=|<|>)\s*(\S+)\s*$")


@dataclass(frozen=True)
class FaultEvent:
    """One event of a scenario file."""

    index: int
    model: str
    variable: str
    action: str
    time: float | None = None
    when: str | None = None
    value: Any = None
    duration: float | None = None
    steps: int | None = None
    seed: int | None = None


@dataclass
class FaultScenario:
    """A scenario file: its events and optional end time (``text``: the file as read)."""

    file: str
    events: list[FaultEvent]
    end: float | None = None
    description: str = ""
    text: str = ""


def load_faults(path: str | Path) -> FaultScenario:
    """Read a scenario file (OSP's format, JSON or YAML, with cosim's extensions)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise InputError(f"The fault scenario '{p}' cannot be read ({e.strerror}).") from e
    return parse_faults(text, p)


def parse_faults(text: str, p: Path) -> FaultScenario:
    """Read a scenario file's ``text`` (``p`` names it, and its suffix says JSON or YAML)."""
    data: Any
    try:
        if p.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except Exception as e:
        raise InputError(
            f"The fault scenario '{p}' is not valid {'JSON' if p.suffix == '.json' else 'YAML'}: {e}"
        ) from e
    if not isinstance(data, dict) or not isinstance(data.get("events"), list):
        raise InputError(f"The fault scenario '{p}' needs an 'events' list (OSP scenario format).")
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, dict):
        raise InputError(f"The fault scenario '{p}': 'defaults' must be a mapping.")
    events = []
    for i, raw in enumerate(data["events"]):
        if not isinstance(raw, dict):
            raise InputError(f"The fault scenario '{p}', event {i}: an event is a mapping of keys.")
        ev = {**defaults, **raw}
        where = f"The fault scenario '{p}', event {i}"
        action = str(ev.get("action", "override"))
        if action not in ACTIONS:
            raise InputError(f"{where}: unknown action '{action}'; use one of {', '.join(sorted(ACTIONS))}.")
        model, variable = ev.get("model"), ev.get("variable")
        if not model or not variable:
            raise InputError(f"{where} names no model or no variable (give them, or defaults for them).")
        t, when = ev.get("time"), ev.get("when")
        if (t is None) == (when is None):
            raise InputError(f"{where}: give exactly one of 'time' (seconds) and 'when' (a condition).")
        if t is not None and not (isinstance(t, int | float) and math.isfinite(t)):
            raise InputError(f"{where}: time '{t}' is not a number of seconds.")
        if when is not None and not _WHEN.match(str(when)):
            raise InputError(
                f"{where}: when '{when}' must read 'component.variable OP value' (OP one of == != < <= > >=)."
            )
        value = ev.get("value")
        if action in ("override", "bias", "scale", "noise", "drift") and value is None:
            raise InputError(f"{where}: action '{action}' needs a 'value'.")
        if action == "dropout" and ev.get("duration") is None:
            raise InputError(f"{where}: action 'dropout' needs a 'duration' (seconds).")
        steps = ev.get("steps", value if action == "delay" else None)
        if action == "delay" and (not isinstance(steps, int) or steps < 1):
            raise InputError(f"{where}: action 'delay' needs 'steps', a whole number of steps >= 1.")
        dur = ev.get("duration")
        if dur is not None and not (isinstance(dur, int | float) and dur > 0):
            raise InputError(f"{where}: duration '{dur}' must be a positive number of seconds.")
        events.append(
            FaultEvent(
                i,
                str(model),
                str(variable),
                action,
                None if t is None else float(t),
                None if when is None else str(when),
                value,
                None if dur is None else float(dur),
                steps if action == "delay" else None,
                ev.get("seed"),
            )
        )
    end = data.get("end")
    return FaultScenario(
        str(p), events, None if end is None else float(end), str(data.get("description", "")), text
    )


# -- modifiers ----------------------------------------------------------------------------


@dataclass
class _Modifier:
    event: FaultEvent
    since: float
    until: float | None
    held: float = 0.0
    #: the value before the fault, put back when an FMU's own input or parameter is released
    original: float = 0.0
    rng: np.random.Generator | None = None
    history: deque[float] = field(default_factory=deque)

    def __call__(self, x: float, t: float) -> float:
        a, v = self.event.action, self.event.value
        if a == "override":
            return float(v)
        if a == "bias":
            return x + float(v)
        if a == "scale":
            return x * float(v)
        if a in ("stuck", "dropout"):
            return self.held
        if a == "noise":
            assert self.rng is not None
            return x + float(self.rng.normal(0.0, float(v)))
        if a == "drift":
            return x + float(v) * (t - self.since)
        if a == "delay":
            n = self.event.steps or 1
            self.history.append(x)
            if len(self.history) > n:
                return self.history.popleft()
            return self.history[0]
        return x


class _Target:
    """Where a modifier acts: an output slot, a spliced input slot, or an FMU input set directly.

    ``true`` is the signal's value without the fault (what its producer last gave).
    """

    def __init__(
        self, port: Port, kind: str, read: Callable[[], float], write: Callable[[float], None]
    ) -> None:
        self.port = port
        self.kind = kind
        self.read = read
        self.write = write
        self.modifier: _Modifier | None = None
        self.true: float = 0.0


class Manipulator:
    """Applies a scenario's events to a run (installed by :class:`~cosim.execution.Execution`).

    Events are looked at after every base step, on the values just computed and before
    the observers sample them: an event due at t changes the sample at t, and the inputs
    of every step from t on.
    """

    def __init__(self, scenario: FaultScenario, seed: int | None = None) -> None:
        self.scenario = scenario
        self.seed = seed
        self.log: list[dict[str, Any]] = []
        self.targets: dict[str, _Target] = {}
        self.pending: list[FaultEvent] = sorted(
            scenario.events, key=lambda e: (e.time if e.time is not None else math.inf, e.index)
        )
        self.conditions: dict[int, bool] = {}
        self.ended = False

    def check(self, s: SystemStructure) -> None:
        """Refuse events on unknown components or variables, or of the wrong kind, naming them."""
        for e in self.scenario.events:
            where = f"The fault scenario '{self.scenario.file}', event {e.index}"
            info = s.components.get(e.model)
            if info is None:
                raise InputError(
                    f"{where}: model '{e.model}' is no component of '{s.name}'; it has "
                    f"{', '.join(s.components)}."
                )
            v = info.model.find(e.variable)
            if v is None:
                raise InputError(
                    f"{where}: component '{e.model}' has no variable '{e.variable}'. `cosim inspect` lists "
                    "them."
                )
            if v.causality not in ("input", "parameter", "output", "calculatedParameter"):
                raise InputError(
                    f"{where}: '{e.model}.{e.variable}' has causality '{v.causality}'; faults act on inputs, "
                    "parameters and outputs."
                )
            if v.signal_type not in ("Real", "Integer", "Boolean"):
                raise InputError(
                    f"{where}: '{e.model}.{e.variable}' is of type {v.type}, which cosim cannot modify."
                )
            if e.action in _REAL_ONLY and v.signal_type != "Real":
                raise InputError(
                    f"{where}: action '{e.action}' needs a Real variable; '{e.variable}' is {v.type}."
                )
            if e.when is not None:
                m = _WHEN.match(e.when)
                assert m is not None
                try:
                    s.port(m.group(1))
                except InputError as err:
                    raise InputError(
                        f"{where}: the condition '{e.when}' names an unknown signal: {err}"
                    ) from err

    # -- its state (a checkpoint) --------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """Return what the manipulator holds at a checkpoint, as JSON-able values."""
        targets = {}
        for name, tg in self.targets.items():
            m = tg.modifier
            targets[name] = {
                "true": tg.true,
                "modifier": None
                if m is None
                else {
                    "event": m.event.index,
                    "since": m.since,
                    "until": m.until,
                    "held": m.held,
                    "original": m.original,
                    "rng": m.rng.bit_generator.state if m.rng is not None else None,
                    "history": list(m.history),
                },
            }
        return {
            "pending": [e.index for e in self.pending],
            "conditions": {str(k): v for k, v in self.conditions.items()},
            "ended": self.ended,
            "log": self.log,
            "targets": targets,
        }

    def load_state(self, state: dict[str, Any], reseed: int | None = None) -> None:
        """Go on from :meth:`state` (after :meth:`install`); ``reseed``: new noise for its modifiers."""
        events = {e.index: e for e in self.scenario.events}
        self.pending = [events[i] for i in state["pending"]]
        self.conditions = {int(k): bool(v) for k, v in state["conditions"].items()}
        self.ended = bool(state["ended"])
        self.log = list(state["log"])
        for name, st in state["targets"].items():
            tg = self.targets[name]
            tg.true = st["true"]
            ms = st["modifier"]
            if ms is None:
                tg.modifier = None
                continue
            m = _Modifier(events[ms["event"]], ms["since"], ms["until"], ms["held"], ms["original"])
            m.history.extend(ms["history"])
            if ms["rng"] is not None:
                m.rng = np.random.default_rng()
                m.rng.bit_generator.state = ms["rng"]
                if reseed is not None:
                    m.rng = np.random.default_rng(np.random.SeedSequence([reseed, m.event.index]))
            tg.modifier = m

    # -- installation ------------------------------------------------------------------------

    def install(self, s: SystemStructure, alg: FixedStepAlgorithm, slaves: dict[str, Slave]) -> None:
        """Install the modifiers into the stepping loop, before the first step.

        The manipulator sees what the execution hands it: the system, its algorithm (signal
        slots and the hooks between steps) and the slaves (an FMU's own inputs).
        """
        self.check(s)
        connected = {c.target.name: c for c in s.connections}
        after: dict[str, list[_Target]] = {}
        before: dict[str, list[_Target]] = {}
        every_tick: list[_Target] = []
        jacobi = alg.algorithm == "jacobi"
        for e in self.scenario.events:
            port = s.port(f"{e.model}.{e.variable}")
            if port.name in self.targets:
                continue
            v = port.variable
            if v.causality in ("output", "calculatedParameter"):
                st, slot = alg.table.slots[port.name]
                vec = alg.values[st]
                target = _Target(port, "output", _reader(vec, slot), _writer(vec, slot, st))
                (every_tick if jacobi else after.setdefault(e.model, [])).append(target)
            elif port.name in connected:
                st, slot = alg.splice_input(port)
                c = connected[port.name]
                sst, src = alg.table.slots[c.source.name]
                svec, a, b = alg.values[sst], c.conversion.a, c.conversion.b
                target = _Target(port, "input", _source(svec, src, a, b), _writer(alg.values[st], slot, st))
                (every_tick if jacobi else before.setdefault(e.model, [])).append(target)
            else:
                io = slaves[e.model].io(v.type, [v.value_reference])
                target = _Target(port, "fmu", _fmu_reader(io), _fmu_writer(io))
            target.true = target.read()
            if target.kind == "input":
                target.write(target.true)
            self.targets[port.name] = target
        for comp, ts in after.items():
            alg.add_hook(comp, "after", self._hook(ts))
        for comp, ts in before.items():
            alg.add_hook(comp, "before", self._hook(ts))
        inputs = [x for x in every_tick if x.kind == "input"]
        if inputs:
            alg.pre_tick.append(self._hook(inputs))
        self._jacobi_outputs = [x for x in every_tick if x.kind == "output"]
        alg.post_tick.append(self._tick)
        self.values = alg.values
        self.structure = s
        self.alg = alg
        self._tick(alg.grid.t0)  # events due at the start change the first sample

    def _hook(self, targets: list[_Target]) -> Callable[[float], None]:
        def run(t: float) -> None:
            self._apply(targets, t)

        return run

    def _apply(self, targets: list[_Target], t: float) -> None:
        """Pass each signal through its modifier (if any), remembering its true value."""
        for tg in targets:
            x = tg.read()
            tg.true = x
            m = tg.modifier
            if m is None:
                if tg.kind == "input":
                    tg.write(x)  # the spliced slot follows the source
                continue
            tg.write(m(x, t))

    # -- events ------------------------------------------------------------------------------

    def _tick(self, t: float) -> None:
        """After a step ending at ``t``: expire, end and fire events; apply new ones at once."""
        if self._jacobi_outputs:
            self._apply(self._jacobi_outputs, t)
        eps = 1e-9 * max(1.0, abs(t)) + 1e-12
        for tg in self.targets.values():
            m = tg.modifier
            if m is not None and m.until is not None and t >= m.until - eps:
                self._record(t, m.event, "expired")
                self._release(tg)
        if self.scenario.end is not None and not self.ended and t >= self.scenario.end - eps:
            self.ended = True
            for tg in self.targets.values():
                if tg.modifier is not None:
                    self._record(t, tg.modifier.event, "ended")
                    self._release(tg)
            self.pending = []
            return
        still = []
        for e in self.pending:
            if e.time is not None:
                if t >= e.time - eps:
                    self._fire(e, t)
                else:
                    still.append(e)
                continue
            cond = _WHEN.match(e.when or "")
            assert cond is not None
            now = self._condition(cond.group(1), cond.group(2), cond.group(3))
            was = self.conditions.get(e.index, False)
            self.conditions[e.index] = now
            if now and not was:
                self._fire(e, t)
            else:
                still.append(e)
        self.pending = still

    def _condition(self, name: str, op: str, text: str) -> bool:
        port = self.structure.port(name)
        st, slot = self.alg.table.slots.get(port.name, (None, None))
        if st is None:
            return False
        x = float(self.values[st][slot])
        try:
            v = float({"true": 1, "false": 0}.get(text.lower(), text))
        except ValueError:
            return False
        return _OPS[op](x, v)

    def _fire(self, e: FaultEvent, t: float) -> None:
        tg = self.targets[self.structure.port(f"{e.model}.{e.variable}").name]
        if e.action == "reset":
            self._release(tg)
            self._record(t, e, "reset")
            return
        if tg.kind == "fmu":
            tg.true = tg.read()
        m = _Modifier(e, t, None if e.duration is None else t + e.duration)
        m.original = tg.modifier.original if tg.modifier is not None else tg.true
        m.held = tg.true
        if e.action == "noise":
            base = self.seed if self.seed is not None else 0
            s = (
                e.seed
                if e.seed is not None
                else (zlib.crc32(f"{e.model}.{e.variable}#{e.index}".encode()) ^ base)
            )
            m.rng = np.random.default_rng(s)
        tg.modifier = m
        tg.write(m(tg.true, t))  # the value just computed (and sampled next) is the faulty one
        self._record(t, e, "applied")

    def _release(self, tg: _Target) -> None:
        """Remove a target's modifier and put its true value back."""
        m = tg.modifier
        tg.modifier = None
        if m is None:
            return
        tg.write(m.original if tg.kind == "fmu" else tg.true)

    def _record(self, t: float, e: FaultEvent, what: str) -> None:
        item = {
            "time": t,
            "event": e.index,
            "model": e.model,
            "variable": e.variable,
            "action": e.action,
            "what": what,
        }
        if e.value is not None:
            item["value"] = e.value if isinstance(e.value, int | float | bool | str) else str(e.value)
        if e.when is not None:
            item["when"] = e.when
        self.log.append(item)


def _source(vec: Any, slot: int, a: float, b: float) -> Callable[[], float]:
    return lambda: a * float(vec[slot]) + b


def _fmu_reader(io: Any) -> Callable[[], float]:
    return lambda: float(io.get()[0])


def _reader(vec: Any, slot: int) -> Callable[[], float]:
    return lambda: float(vec[slot])


def _writer(vec: Any, slot: int, st: str) -> Callable[[float], None]:
    if st == "Real":

        def w(y: float) -> None:
            vec[slot] = y

        return w

    def wi(y: float) -> None:
        vec[slot] = round(y) if st == "Integer" else (y != 0)

    return wi


def _fmu_writer(io: Any) -> Callable[[float], None]:
    def w(y: float) -> None:
        io.values[0] = y
        io.set()

    return w
