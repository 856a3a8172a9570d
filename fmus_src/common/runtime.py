"""The runtime half of the export helper: the base class of every Python FMU.

An FMU adapter declares its variables once, as a tuple of :class:`Var`, and
implements :meth:`ComponentFmu.step`. This module is bundled into each FMU's
resources; it depends on pythonfmu only (never on cosim), so the FMU runs in any
FMI 2.0 master that can load pythonfmu FMUs.
"""

from __future__ import annotations

import ctypes
import io
import math
import operator
import pickle
import sys
import threading
import weakref
from dataclasses import dataclass
from typing import Any, ClassVar

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

__all__ = ["Var", "ComponentFmu", "FmuInputError", "loads_state"]

#: what a Python FMU's state may be made of: the models of components/ and the adapters of
#: fmus_src/, numpy's arrays and generators, and Python's plain containers. A state is
#: unpickled with nothing else allowed, so a checkpoint file from elsewhere cannot run code.
_STATE_MODULES = ("components.", "fmus_src.", "numpy.", "numpy", "collections", "pathlib")
_STATE_BUILTINS = frozenset(
    {"set", "frozenset", "list", "dict", "tuple", "complex", "slice", "range", "bytearray", "bytes", "str",
     "int", "float", "bool", "object"}
)  # fmt: skip


class _StateUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if module == "builtins" and name in _STATE_BUILTINS:
            return super().find_class(module, name)
        if module == "copyreg" and name == "_reconstructor":
            return super().find_class(module, name)
        if module.startswith(_STATE_MODULES) or module in ("numpy", "collections", "pathlib"):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"a saved FMU state may not hold {module}.{name}")


def loads_state(data: bytes) -> Any:
    """Unpickle a saved state, allowing only the classes a state is made of."""
    return _StateUnpickler(io.BytesIO(data)).load()


@dataclass(frozen=True)
class Var:
    """One FMU variable, declared once.

    ``depends_on`` lists, for an output, the inputs it depends on directly within a
    step (feed-through); ``()`` means none (the usual case for a state output), None
    means all inputs.
    """

    name: str
    causality: str
    type: str = "Real"
    start: float | int | bool | str | None = None
    unit: str | None = None
    min: float | None = None
    max: float | None = None
    description: str = ""
    variability: str | None = None
    depends_on: tuple[str, ...] | None = ()

    @property
    def resolved_variability(self) -> str:
        """The variability written to the modelDescription."""
        if self.variability:
            return self.variability
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.type == "Real" else "discrete"

    @property
    def initial(self) -> str | None:
        """The ``initial`` attribute written to the modelDescription."""
        if self.causality in ("parameter", "input"):
            return None
        if self.causality == "output":
            return "exact" if self.start is not None else "calculated"
        return "exact" if self.start is not None else "calculated"


class _Access:
    """A set of variables a master reads or writes together: their names, a getter, the tunable ones."""

    __slots__ = ("names", "values", "tunable")

    def __init__(self, names: tuple[str, ...], tunable: frozenset[str]) -> None:
        self.names = names
        self.tunable = frozenset(n for n in names if n in tunable)
        if len(names) == 1:  # operator.itemgetter of one name returns the value, not a tuple
            (name,) = names
            self.values = lambda v: (v[name],)
        else:
            self.values = operator.itemgetter(*names) if names else (lambda v: ())


class FmuInputError(ValueError):
    """A parameter or input value the component cannot accept (the FMU returns Error)."""


_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_DEFAULT = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}


# -- the bridge: gets and sets served by cosim's guard from memory (pyfmu_guard.c) ------------
#
# PythonFMU's exporter answers every fmi2Get*/fmi2Set* by calling into Python (a list of
# value references built, a method looked up by name, the log queue read): about 3 us a
# call, several calls a step for each FMU. While the FMU steps, its values also live in
# the arrays below, one per type, indexed through ``slot[vr]``; the guard in front of the
# exporter reads and writes them directly (no Python, no GIL) and calls :meth:`_cosim_step`
# for fmi2DoStep, which moves the inputs set since the last step into ``self.v``, steps,
# and moves the outputs back. What the arrays cannot serve (a String, a parameter set while
# stepping, an unknown reference, anything in initialization mode) the guard forwards to
# the exporter as before. The layout must equal ``Bridge`` in pyfmu_guard.c.

_BRIDGE_ABI = 2
_KINDS = (("Real", 1, ctypes.c_double, float), ("Integer", 2, ctypes.c_int32, int),
          ("Boolean", 3, ctypes.c_int32, int))  # fmt: skip
_INPUT = 4  # the kind's flag of a variable the master may set while stepping (an input)


class _BridgeStruct(ctypes.Structure):
    _fields_ = [
        ("abi", ctypes.c_int32),
        ("active", ctypes.c_int32),  # 1: the guard serves gets and sets (stepping)
        ("nvr", ctypes.c_int32),
        ("dirty", ctypes.c_int32),  # bit 1 << kind: an input of that kind was set since the last step
        ("slot", ctypes.POINTER(ctypes.c_int32)),
        ("kind", ctypes.POINTER(ctypes.c_uint8)),
        ("real", ctypes.POINTER(ctypes.c_double)),
        ("integer", ctypes.POINTER(ctypes.c_int32)),
        ("boolean", ctypes.POINTER(ctypes.c_int32)),
        # quiescence (ComponentFmu.sleep_while_below): the guard skips the steps while the Real
        # at wake_slot is below wake_below, counting them in skipped; -1: every step runs
        ("wake_slot", ctypes.c_int32),
        ("reserved", ctypes.c_int32),
        ("wake_below", ctypes.c_double),
        ("skipped", ctypes.c_int64),
    ]


class _Values:
    """One type's array: the outputs and locals first, then the inputs, then the parameters."""

    __slots__ = ("array", "n_out", "out", "inputs", "n_in", "all", "n_all", "cast", "slot")

    def __init__(self, ctype: Any, cast: Any, outs: list[str], inputs: list[str], params: list[str]) -> None:
        names = outs + inputs + params
        self.array = (ctype * max(len(names), 1))()
        self.n_out, self.n_in, self.n_all = len(outs), len(inputs), len(names)
        self.out = _Access(tuple(outs), frozenset()).values
        self.all = _Access(tuple(names), frozenset()).values
        self.inputs = tuple(inputs)
        self.cast = cast
        self.slot = {name: k for k, name in enumerate(names)}


class _Bridge:
    """The arrays the guard serves an FMU's gets and sets from, while it steps."""

    def __init__(self, variables: tuple[Var, ...]) -> None:
        n = len(variables)
        self.struct = s = _BridgeStruct()
        self._slot = (ctypes.c_int32 * max(n, 1))()
        self._kind = (ctypes.c_uint8 * max(n, 1))()
        self.types: dict[str, _Values] = {}
        for type_, code, ctype, cast in _KINDS:
            mine = [(vr, v) for vr, v in enumerate(variables) if v.type == type_]
            outs = [v.name for _, v in mine if v.causality not in ("input", "parameter")]
            inputs = [v.name for _, v in mine if v.causality == "input"]
            params = [v.name for _, v in mine if v.causality == "parameter"]
            vals = _Values(ctype, cast, outs, inputs, params)
            self.types[type_] = vals
            for vr, v in mine:
                self._slot[vr] = vals.slot[v.name]
                self._kind[vr] = code | (_INPUT if v.causality == "input" else 0)
        self.real, self.integer, self.boolean = (self.types[t] for t in ("Real", "Integer", "Boolean"))
        s.abi, s.active, s.nvr, s.dirty = _BRIDGE_ABI, 0, n, 0
        s.wake_slot, s.wake_below, s.skipped = -1, 0.0, 0
        s.slot = ctypes.cast(self._slot, ctypes.POINTER(ctypes.c_int32))
        s.kind = ctypes.cast(self._kind, ctypes.POINTER(ctypes.c_uint8))
        s.real = ctypes.cast(self.real.array, ctypes.POINTER(ctypes.c_double))
        s.integer = ctypes.cast(self.integer.array, ctypes.POINTER(ctypes.c_int32))
        s.boolean = ctypes.cast(self.boolean.array, ctypes.POINTER(ctypes.c_int32))
        self._plan()

    def _plan(self) -> None:
        """Lay out what a step moves: each type's inputs and outputs that there are.

        Inputs: (the type's dirty bit, its array, their slice, their names, a cast or None);
        outputs: (the array, their slice, their getter, a cast or None).
        """
        self._ins, self._outs = [], []
        for type_, code, _, _ in _KINDS:
            t = self.types[type_]
            if t.n_in:
                self._ins.append((1 << code, t.array, slice(t.n_out, t.n_out + t.n_in), t.inputs,
                                  bool if type_ == "Boolean" else None))  # fmt: skip
            if t.n_out:
                self._outs.append((t.array, slice(0, t.n_out), t.out, None if type_ == "Real" else t.cast))

    def pull(self, v: dict[str, Any]) -> None:
        """Move the inputs the master set since the last step into ``v``."""
        s = self.struct
        dirty = s.dirty
        if not dirty:
            return
        s.dirty = 0
        for bit, array, sl, names, cast in self._ins:
            if dirty & bit:  # (the names and the slice are of one length: zip need not check)
                v.update(zip(names, array[sl] if cast is None else map(cast, array[sl])))  # noqa: B905

    def push(self, v: dict[str, Any], everything: bool = False) -> None:
        """Write ``v``'s outputs (``everything``: all its values) into the arrays.

        A c_double takes what ``float()`` takes (a numpy scalar, a bool), so the Reals go in as
        they are; Integers and Booleans are cast (a numpy integer or bool is no C int).
        """
        if not everything:
            for array, sl, get, cast in self._outs:
                array[sl] = get(v) if cast is None else list(map(cast, get(v)))
            return
        r = self.real
        if r.n_all:
            r.array[: r.n_all] = r.all(v)
        for t in (self.integer, self.boolean):
            if t.n_all:
                t.array[: t.n_all] = list(map(t.cast, t.all(v)))

    def put(self, kind: str, names: tuple[str, ...], values: list[Any]) -> None:
        """Write values set through the exporter (while stepping) into the arrays too."""
        t = self.types.get(kind)
        if t is not None:
            for name, x in zip(names, values, strict=True):
                t.array[t.slot[name]] = t.cast(x)


def _announce(fmu: ComponentFmu) -> None:
    """Leave the instance where the guard finds it after fmi2Instantiate (per thread: the caller's)."""
    pending = getattr(sys, "_cosim_bridge_pending", None)
    if pending is None:
        pending = {}
        sys._cosim_bridge_pending = pending  # type: ignore[attr-defined]
    pending[threading.get_ident()] = weakref.ref(fmu)


def _guard(name: str, fn: Any) -> Any:
    """Wrap an FMI entry point so that its failure is logged (fmi2Error), never raised."""

    def call(self: ComponentFmu, *args: Any) -> Any:
        try:
            return fn(self, *args)
        except Exception as e:
            self._failed(f"fmi2{name.title().replace('_', '')}", e)
            return None

    call._cosim_guarded = True  # type: ignore[attr-defined]
    call.__doc__ = fn.__doc__
    return call


class ComponentFmu(Fmi2Slave):
    """Base class of cosim's Python FMUs.

    Subclasses set ``VARIABLES`` and implement :meth:`step`; they may override
    :meth:`initialize` (called at exit of initialization mode, when parameters are
    final). Values live in ``self.v`` by variable name.
    """

    VARIABLES: ClassVar[tuple[Var, ...]] = ()
    DESCRIPTION: ClassVar[str] = ""
    #: Default communication step in seconds (DefaultExperiment stepSize).
    STEP_SIZE: ClassVar[float | None] = None
    #: why this FMU's state cannot be saved (None: it can; the modelDescription says which)
    NO_STATE: ClassVar[str | None] = None
    #: attributes holding what is not state (a socket, a cache), left out of a saved state
    STATE_EXCLUDE: ClassVar[frozenset[str]] = frozenset()
    #: attributes holding a resource (a physics client): closed when a restored state replaces them
    RESOURCES: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """An adapter's own FMI entry points (a terminate that closes a resource) are guarded too."""
        super().__init_subclass__(**kwargs)
        for name in ("terminate", "setup_experiment"):
            fn = cls.__dict__.get(name)
            if fn is not None and not getattr(fn, "_cosim_guarded", False):
                setattr(cls, name, _guard(name, fn))

    def __init__(self, **kwargs: Any) -> None:
        # PythonFMU's constructor draws a uuid1, whose node Python finds by opening a socket to
        # ask for a MAC address: a random node instead (what uuid falls back to anyway), so that a
        # sandboxed FMU (cosim --sandbox) opens no socket it does not need
        import uuid

        if getattr(uuid, "_node", None) is None:
            uuid._node = uuid._random_getnode()  # type: ignore[attr-defined]
        uuid._generate_time_safe = None  # type: ignore[attr-defined]  # (libuuid asks the network card)
        super().__init__(**kwargs)
        self._initializing = False
        self._dirty = False
        self.v: dict[str, Any] = {}
        for var in self.VARIABLES:
            self.v[var.name] = _DEFAULT[var.type] if var.start is None else var.start
            self._register(var)
        # value reference -> name, per type, for the vectorized get/set below
        self._names = {t: {i: v.name for i, v in enumerate(self.VARIABLES) if v.type == t} for t in _TYPES}
        self._real_inputs = [v.name for v in self.VARIABLES if v.causality == "input" and v.type == "Real"]
        self._real_input_values = _Access(tuple(self._real_inputs), frozenset()).values
        self._name_cache: dict[tuple[Any, ...], _Access] = {}
        self._tunable = frozenset(
            v.name
            for v in self.VARIABLES
            if v.causality == "parameter" and v.resolved_variability == "tunable"
        )
        self._stepping = False
        #: tunable parameters set while stepping, for :meth:`retune` before the next step
        self._retuned: set[str] = set()
        #: the arrays cosim's guard serves gets and sets from (None: loaded without the guard)
        self._bridge: _Bridge | None = None
        # what the exporter and this base class keep is not the model's state
        self._not_state = frozenset(vars(self)) - {"v", "_initializing", "_dirty", "_retuned", "_stepping"}
        _announce(self)

    def _register(self, var: Var) -> None:
        name = var.name
        kwargs: dict[str, Any] = {
            "causality": getattr(Fmi2Causality, var.causality),
            "variability": getattr(Fmi2Variability, var.resolved_variability),
            "getter": lambda: self.v[name],
        }
        if var.resolved_variability != "constant":
            kwargs["setter"] = lambda value: self._set(name, value)
        self.register_variable(_TYPES[var.type](name, **kwargs), nested=False)

    def _set(self, name: str, value: Any) -> None:
        self.v[name] = value
        self._dirty = True

    # -- the guard's bridge (see _Bridge) ---------------------------------------------------

    def _cosim_bind(self, abi: int, name: str) -> int:
        """Make the arrays the guard serves gets and sets from; return their address (0: none).

        Called by the guard (pyfmu_guard.c) right after fmi2Instantiate, with its layout's
        version and the instance's name (a check that it found this instance).
        """
        if abi != _BRIDGE_ABI or name != self.instance_name:
            return 0
        self._bridge = _Bridge(self.VARIABLES)
        self._serve(self._stepping)  # (not stepping yet: the guard forwards until initialized)
        return ctypes.addressof(self._bridge.struct)

    def _cosim_step(self, t: float, h: float) -> int:
        """fmi2DoStep for the guard: the inputs in, the step, the outputs out.

        Returns bit 1 when the step failed, bit 0 when the model logged messages (the
        guard has the exporter deliver them).
        """
        b = self._bridge
        ok = False
        try:
            if b is not None:
                if b.struct.wake_slot >= 0 or b.struct.skipped:
                    self._wake()
                b.pull(self.v)
            ok = self.do_step(t, h)
            if b is not None:
                b.push(self.v)
        except Exception as e:  # an output that is no number: the step fails, saying which
            self._failed(f"fmi2DoStep at t = {t:g} s", e)
            ok = False
        return (0 if ok else 2) | (1 if self.log_queue else 0)

    # -- quiescence: steps that would change nothing, skipped by the guard --------------------

    def sleep_while_below(self, name: str, bound: float) -> None:
        """Have the guard skip this model's steps while the Real input ``name`` is below ``bound``.

        Call it from :meth:`step`, after a step, when no step of the model changes anything
        (state, outputs) while that input stays below the bound, whatever the other inputs do;
        the guard then answers fmi2DoStep itself, and the model next runs (its inputs then the
        latest) at the first step where the input is not below the bound (or is NaN), after
        :meth:`slept` has been told how many steps it skipped. A saved state counts them too.
        Without the guard's bridge (not stepping yet) every step runs.
        """
        b = self._bridge
        if b is None or not b.struct.active:
            return
        b.struct.wake_slot = b.real.slot[name]
        b.struct.wake_below = bound

    def slept(self, steps: int) -> None:
        """Account for ``steps`` steps the guard skipped (:meth:`sleep_while_below`; override as needed)."""

    def _wake(self, keep_sleeping: bool = False) -> None:
        """Take over the steps the guard skipped; end the quiescence unless ``keep_sleeping``."""
        b = self._bridge
        if b is None:
            return
        n, b.struct.skipped = int(b.struct.skipped), 0
        if not keep_sleeping:
            b.struct.wake_slot = -1
        if n:
            self.slept(n)

    def _serve(self, on: bool) -> None:
        """Start (after initialization, its values written) or stop the guard's serving."""
        b = self._bridge
        if b is not None:
            self._wake()
            if on:
                b.push(self.v, everything=True)
            else:
                b.pull(self.v)
            b.struct.active = 1 if on else 0

    def _enter_initialization(self) -> None:
        """Compute the initial outputs from the parameters set so far."""
        self._serve(False)
        self._initializing = True
        self._check_values()
        self.initialize()
        self._dirty = False

    def _refresh(self) -> None:
        # in initialization mode, outputs follow the latest parameters and inputs
        if self._initializing and self._dirty:
            self._check_values()
            self.initialize()
            self._dirty = False

    def _access(self, kind: str, vrs: list[int]) -> _Access:
        """How to reach the variables ``vrs``: made once per set (a master asks for the same every step)."""
        key = (kind, *vrs)
        acc = self._name_cache.get(key)
        if acc is None:
            table = self._names[kind]
            try:
                names = tuple(table[vr] for vr in vrs)
            except KeyError as e:
                raise TypeError(f"value reference {e} is not a {kind} variable") from None
            acc = _Access(names, self._tunable)
            self._name_cache[key] = acc
        return acc

    def _names_of(self, kind: str, vrs: list[int]) -> tuple[str, ...]:
        """The variable names of ``vrs``."""
        return self._access(kind, vrs).names

    def _get(self, kind: str, vrs: list[int], cast: Any) -> list[Any]:
        if self._initializing and self._dirty:
            self._refresh()
        if self._bridge is not None and self._bridge.struct.dirty:
            self._bridge.pull(self.v)
        return list(map(cast, self._access(kind, vrs).values(self.v)))

    def _put(self, kind: str, vrs: list[int], values: list[Any]) -> None:
        acc = self._access(kind, vrs)
        if len(acc.names) != len(values):
            raise ValueError(f"{len(vrs)} value references but {len(values)} values")
        b = self._bridge
        if b is not None and b.struct.active:  # a value the guard did not take (a parameter)
            b.pull(self.v)
            b.put(kind, acc.names, values)
        self.v.update(zip(acc.names, values, strict=True))
        self._dirty = True
        if acc.tunable and self._stepping:
            self._retuned.update(acc.tunable)
            self._wake()  # a retuned model runs its next step (the change may wake it)

    # -- the FMU state (fmi2GetFMUstate ... fmi2DeSerializeFMUstate) ------------------------

    def checkpoint(self) -> dict[str, Any]:
        """Return the model's state: every attribute but the exporter's and :attr:`STATE_EXCLUDE`.

        A model object with a resource of its own (a pybullet world) pickles itself
        (``__getstate__``/``__setstate__``); the rest are plain values, arrays and generators.
        """
        skip = self._not_state | self.STATE_EXCLUDE
        return {k: x for k, x in vars(self).items() if k not in skip}

    def restore(self, state: dict[str, Any]) -> None:
        """Make ``state`` (from :meth:`checkpoint`, unpickled afresh) the model's state."""
        for name in self.RESOURCES:
            old = getattr(self, name, None)
            if old is not None and name in state and state[name] is not old:
                old.close()
        vars(self).update(state)

    def _get_fmu_state(self) -> dict[str, Any]:  # type: ignore[override]
        try:
            if self.NO_STATE:
                raise RuntimeError(f"this FMU's state cannot be saved: {self.NO_STATE}")
            if self._bridge is not None:  # the inputs set since the last step are state too
                self._wake(keep_sleeping=True)  # (the steps skipped so far are in the state)
                self._bridge.pull(self.v)
            return {"cosim": pickle.dumps(self.checkpoint(), protocol=pickle.HIGHEST_PROTOCOL)}
        except Exception as e:
            self._failed("fmi2GetFMUstate", e)
            return {"cosim": b""}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:  # type: ignore[override]
        try:
            if self.NO_STATE:
                raise RuntimeError(f"this FMU's state cannot be set: {self.NO_STATE}")
            self.restore(loads_state(state["cosim"]))
            if self._bridge is not None:  # the restored model decides at its next step
                self._bridge.struct.wake_slot, self._bridge.struct.skipped = -1, 0
            if self._bridge is not None and self._bridge.struct.active:
                self._bridge.struct.dirty = 0  # (inputs set before the restore: the state's replace them)
                self._bridge.push(self.v, everything=True)
        except Exception as e:
            self._failed("fmi2SetFMUstate", e)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:  # type: ignore[override]
        return bytes(state["cosim"])

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:  # type: ignore[override]
        return {"cosim": bytes(state)}

    # -- tunable parameters -------------------------------------------------------------

    def retune(self, names: set[str]) -> None:
        """React to tunable parameters set while stepping (called before the next step).

        The default re-seeds the model's generators when ``seed`` changed (a branch of a
        study continues with other noise); an adapter with other tunable parameters
        overrides this and calls it for the seed.
        """
        if "seed" in names:
            self.reseed(int(self.v["seed"]))

    def generators(self) -> list[Any]:
        """Return the model's random generators, in a fixed order.

        Each a ``numpy.random.Generator`` or cosim's shared ``components.noise.Noise`` (whose
        C twin draws the same numbers).
        """
        return []

    def reseed(self, seed: int) -> None:
        """Give every generator of :meth:`generators` a new stream, derived from ``seed``.

        A shared generator follows the C layer's rule (``Noise.reseed``: stream 1 of the new
        seed, nothing for the same seed), so a C FMU and its Python twin branch alike.
        """
        import numpy as np

        for k, g in enumerate(self.generators()):
            if hasattr(g, "bit_generator"):
                g.bit_generator.state = np.random.PCG64(np.random.SeedSequence([seed, k])).state
            else:
                g.reseed(seed)

    # -- the FMI calls: no exception reaches PythonFMU ---------------------------------------
    #
    # PythonFMU (0.7) answers an exception by releasing the instance's Python objects, after
    # which any further call (masters make them) crashes the process. So each call logs its
    # failure with the status fmi2Error and returns; cosim's guard in front of the exporter
    # (pyfmu_guard.c) sees the status and returns fmi2Error for this and every later call.

    def _failed(self, call: str, e: BaseException) -> None:
        msg = f"{call}: {e}" if isinstance(e, FmuInputError) else f"{call}: {type(e).__name__}: {e}"
        self.log(msg, Fmi2Status.error)

    def get_real(self, vrs: list[int]) -> list[float]:  # type: ignore[override]
        try:
            return self._get("Real", vrs, float)
        except Exception as e:
            self._failed("fmi2GetReal", e)
            return [0.0] * len(vrs)

    def get_integer(self, vrs: list[int]) -> list[int]:  # type: ignore[override]
        try:
            return self._get("Integer", vrs, int)
        except Exception as e:
            self._failed("fmi2GetInteger", e)
            return [0] * len(vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:  # type: ignore[override]
        try:
            return self._get("Boolean", vrs, bool)
        except Exception as e:
            self._failed("fmi2GetBoolean", e)
            return [False] * len(vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:  # type: ignore[override]
        try:
            self._put("Real", vrs, values)
        except Exception as e:
            self._failed("fmi2SetReal", e)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:  # type: ignore[override]
        try:
            self._put("Integer", vrs, values)
        except Exception as e:
            self._failed("fmi2SetInteger", e)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:  # type: ignore[override]
        try:
            self._put("Boolean", vrs, values)
        except Exception as e:
            self._failed("fmi2SetBoolean", e)

    def enter_initialization_mode(self) -> None:
        """Compute the initial outputs from the parameters set so far."""
        try:
            self._enter_initialization()
        except Exception as e:
            self._failed("fmi2EnterInitializationMode", e)

    def exit_initialization_mode(self) -> None:
        """Check parameters (no NaN, within range), then let the component initialize."""
        try:
            self._check_values()
            self.initialize()
            self._initializing = False
            self._stepping = True
            self._dirty = False
            self._serve(True)
        except Exception as e:
            self._failed("fmi2ExitInitializationMode", e)

    def terminate(self) -> None:
        """End the simulation (the model's own terminate, if it has one)."""
        try:
            super().terminate()
        except Exception as e:
            self._failed("fmi2Terminate", e)

    def _check_values(self) -> None:
        for var in self.VARIABLES:
            if var.type == "Real" and var.causality in ("parameter", "input"):
                x = self.v[var.name]
                if not math.isfinite(x):
                    raise FmuInputError(f"{var.causality} '{var.name}' is {x!r}; it must be finite")
                if (var.min is not None and x < var.min) or (var.max is not None and x > var.max):
                    raise FmuInputError(
                        f"{var.causality} '{var.name}' = {x!r} is outside its range [{var.min}, {var.max}]"
                    )

    def initialize(self) -> None:
        """Set up the component from the parameters and inputs (override as needed).

        Called on entering initialization mode, whenever an output is read there after
        a value was set, and on leaving it; so it must compute from scratch (idempotent).
        """

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Check the inputs for NaN, then advance the component by one step.

        A failure is logged with the status fmi2Error (PythonFMU delivers log messages only
        to instances created with loggingOn = true) and the step reports it.
        """
        try:
            return self._do_step(current_time, step_size)
        except Exception as e:
            self._failed(f"fmi2DoStep at t = {current_time:g} s", e)
            return False

    def _do_step(self, current_time: float, step_size: float) -> bool:
        vals = self.v
        # the sum is finite when every input is (when it overflowed, the loop finds nothing)
        if not math.isfinite(sum(self._real_input_values(vals))):
            for name in self._real_inputs:
                if not math.isfinite(vals[name]):
                    raise FmuInputError(f"input '{name}' is {vals[name]!r} at t = {current_time:g} s")
        if self._retuned:
            names, self._retuned = set(self._retuned), set()
            self.retune(names)
        self.step(current_time, step_size)
        return True

    def step(self, t: float, dt: float) -> None:
        """Advance from ``t`` by ``dt`` seconds, reading inputs and writing outputs in ``self.v``."""
        raise NotImplementedError
