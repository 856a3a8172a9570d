"""One FMU instance behind one snake_case API, for FMI 1.0, 2.0 and 3.0 co-simulation.

Call order: ``instantiate`` -> ``setup`` -> (set start values / parameters) ->
``enter_initialization`` -> (set inputs, get outputs) -> ``exit_initialization`` ->
``do_step`` ... -> ``terminate`` -> ``free``. :meth:`Slave.close` (also the context
manager exit) terminates and frees whatever state the instance reached, on error too.

Every FMI call ends in :meth:`Slave._check`, the one choke point that turns a status
worse than Warning into :class:`~cosim.errors.FmiError` carrying the instance, the
function, the status and the FMU's last log messages. Hot-path calls (vectorized
get/set and doStep) go straight to the C functions with pre-built argument tuples;
nothing is allocated per step.
"""

from __future__ import annotations

import ctypes
import enum
import logging
from collections.abc import Sequence
from ctypes import byref, c_bool, c_double, c_int, c_size_t, c_uint, c_void_p
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FmiError, FmuLoadError
from . import logbridge
from .model import FmuModel

__all__ = ["Slave", "StepOutcome", "IoGroup", "state_support"]


def state_support(model: FmuModel) -> str | None:
    """Return why an FMU's state cannot be saved to bytes and restored, or None if it can.

    FMI 2.0 and 3.0 declare it with ``canGetAndSetFMUstate`` and ``canSerializeFMUstate``
    (FMI 3.0: ``...FMUState``); FMI 1.0 has no state functions.
    """
    if model.major < 2:
        return "it is an FMI 1.0 FMU, which has no state functions"
    if not model.can_get_set_state:
        return "its modelDescription does not declare canGetAndSetFMUstate"
    if not model.can_serialize_state:
        return "its modelDescription declares canGetAndSetFMUstate but not canSerializeFMUstate"
    return None


log = logging.getLogger(__name__)


class StepOutcome(enum.Enum):
    """What a ``do_step`` call achieved."""

    COMPLETE = "complete"
    TERMINATED = "terminated"


# FMI type -> (function suffix, ctypes type) per FMI major version
_CT12 = {
    "Real": ("Real", ctypes.c_double),
    "Integer": ("Integer", ctypes.c_int),
    "Enumeration": ("Integer", ctypes.c_int),
    "String": ("String", ctypes.c_char_p),
}
_CT3 = {
    "Float64": ("Float64", ctypes.c_double),
    "Float32": ("Float32", ctypes.c_float),
    "Int8": ("Int8", ctypes.c_int8),
    "UInt8": ("UInt8", ctypes.c_uint8),
    "Int16": ("Int16", ctypes.c_int16),
    "UInt16": ("UInt16", ctypes.c_uint16),
    "Int32": ("Int32", ctypes.c_int32),
    "UInt32": ("UInt32", ctypes.c_uint32),
    "Int64": ("Int64", ctypes.c_int64),
    "UInt64": ("UInt64", ctypes.c_uint64),
    "Enumeration": ("Int64", ctypes.c_int64),
    "Boolean": ("Boolean", ctypes.c_bool),
    "String": ("String", ctypes.c_char_p),
}


_LOGGERS: dict[Any, Any] = {}


def _c_logger(prototype: Any) -> Any:
    """One C callback per prototype, alive for the whole process.

    fmpy's native proxy keeps a global pointer to it, so it must never be collected.
    """
    if prototype not in _LOGGERS:
        _LOGGERS[prototype] = prototype(logbridge.fmi12_logger)
    return _LOGGERS[prototype]


class IoGroup:
    """Preallocated, vectorized access to variables of one FMI type of one slave.

    ``values`` is a numpy view on the C buffer: write it, then :meth:`set`; or
    :meth:`get`, then read it. One C call per group.
    """

    __slots__ = (
        "slave", "fmi_type", "vrs", "buffer", "values", "_get", "_set", "_args", "_gname", "_sname",
        "n_values",
    )  # fmt: skip

    def __init__(self, slave: Slave, fmi_type: str, vrs: Sequence[int], n_values: int | None = None) -> None:
        self.slave = slave
        self.fmi_type = fmi_type
        nvr = len(vrs)
        n = nvr if n_values is None else n_values  # FMI 3.0 arrays: more values than references
        self.n_values = n
        suffix, ctype = slave._ctype(fmi_type)
        self.vrs = (ctypes.c_uint * nvr)(*vrs)
        self.buffer = (ctype * n)()
        self.values: NDArray[Any] = (
            np.ctypeslib.as_array(self.buffer) if ctype is not ctypes.c_char_p else np.empty(0)
        )
        self._gname, self._sname = slave._fname("Get" + suffix), slave._fname("Set" + suffix)
        self._get = slave._raw(self._gname)
        self._set = slave._raw(self._sname)
        c = slave._c
        self._args: tuple[Any, ...]
        if slave.major == 3:
            self._args = (c, self.vrs, ctypes.c_size_t(nvr), self.buffer, ctypes.c_size_t(n))
        else:
            self._args = (c, self.vrs, ctypes.c_size_t(nvr), self.buffer)

    def get(self) -> NDArray[Any]:
        """Read the FMU's values into :attr:`values` and return it."""
        st = self._get(*self._args)
        if st:
            self.slave._check(self._gname, st)
        return self.values

    def set(self) -> None:
        """Write :attr:`values` into the FMU."""
        st = self._set(*self._args)
        if st:
            self.slave._check(self._sname, st)


class Slave:
    """One instance of a co-simulation FMU.

    Parameters
    ----------
    model
        The loaded FMU (:func:`cosim.fmi.load_model`).
    instance_name
        The instance (component) name, used in every message.
    logging_on
        Ask the FMU for debug logging (``fmi2SetDebugLogging`` with all categories).
        Instances are always created with ``loggingOn = true``, since some exporters
        (PythonFMU) otherwise drop even their error messages; OK-status messages are
        routed to :mod:`logging` at DEBUG level.
    """

    #: whether the native kernel may call this slave's FMI functions directly
    native_capable = True
    #: ``noSetFMUStatePriorToCurrentPoint`` of its steps: 0 while a loop solver may roll it back
    no_set_prior = 1

    def __init__(self, model: FmuModel, instance_name: str, *, logging_on: bool = False) -> None:
        self.model = model
        self.name = instance_name
        self.major = model.major
        self.logging_on = logging_on
        self.time: float | None = None
        self._state = "loaded"
        self._start = 0.0
        self._stop: float | None = None
        self._tolerance: float | None = None
        self._messages = logbridge.register(instance_name)
        self._fmu = self._load()
        self._dll = self._fmu.dll
        self._c = c_void_p()
        self._keep: list[Any] = []
        if self.major == 3:
            self._ev, self._term, self._early = c_bool(), c_bool(), c_bool()
            self._last = c_double()
            self._step_refs = (byref(self._ev), byref(self._term), byref(self._early), byref(self._last))
        self._do_step = self._raw(self._fname("DoStep"))

    # -- loading -------------------------------------------------------------------------

    def _load(self) -> Any:
        from fmpy.fmi1 import FMU1Slave
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        if self.model.cs_identifier is None:
            raise FmuLoadError(f"FMU '{self.model.path}' has no co-simulation interface.")
        lib = self.model.binary_path(self.model.cs_identifier)
        cls = {1: FMU1Slave, 2: FMU2Slave, 3: FMU3Slave}.get(self.major)
        if cls is None:
            raise FmuLoadError(
                f"FMU '{self.model.path}' has unsupported FMI version {self.model.fmi_version}."
            )
        try:
            return cls(
                guid=self.model.guid,
                unzipDirectory=str(self.model.directory),
                modelIdentifier=self.model.cs_identifier,
                instanceName=self.name,
                libraryPath=str(lib),
            )
        except Exception as e:
            if isinstance(e, AttributeError):
                raise FmuLoadError(
                    f"Component '{self.name}': the binary of FMU '{self.model.path.name}' lacks an "
                    f"FMI function ({e}). The FMU is broken or of another FMI version than declared."
                ) from e
            raise FmuLoadError(
                f"Component '{self.name}': the shared library of FMU '{self.model.path.name}' "
                f"cannot be loaded ({e}). A library it depends on is probably missing on this "
                "machine: `ldd` on the binary shows which; install it or ask the supplier."
            ) from e

    def _fname(self, what: str) -> str:
        if self.major == 1:
            return f"{self.model.model_identifier}_fmi{what}"
        return f"fmi{self.major}{what}"

    def _raw(self, cname: str) -> Any:
        try:
            fn = self._dll[cname]
        except AttributeError:
            return self._missing(cname)
        fn.restype = c_int
        fn.argtypes = None
        return fn

    def _missing(self, cname: str) -> Any:
        def fail(*args: Any) -> int:
            raise FmiError(self.name, cname, "missing (the binary does not export it)", [])

        return fail

    def _ctype(self, fmi_type: str) -> tuple[str, Any]:
        if self.major == 3:
            table = _CT3
        else:
            table = dict(_CT12)
            table["Boolean"] = ("Boolean", ctypes.c_int if self.major == 2 else ctypes.c_int8)
        try:
            return table[fmi_type]
        except KeyError:
            raise FmiError(self.name, f"get/set of {fmi_type}", "unsupported type", []) from None

    # -- the choke point ------------------------------------------------------------------

    def _check(self, function: str, status: int) -> None:
        """Accept OK and Warning; raise :class:`FmiError` for anything else."""
        if status == 0:
            return
        if status == 1:
            log.debug("%s: %s returned Warning", self.name, function)
            return
        name = logbridge.LOG_STATUS[status] if 0 <= status < 6 else f"illegal status {status}"
        if status == 4:  # Fatal: the FMI standard allows no further call but freeing
            self._state = "fatal"
        raise FmiError(self.name, function, name, list(self._messages), self.time)

    def _call(self, function: str, thunk: Any) -> Any:
        """Run an fmpy lifecycle call, mapping its exceptions to :class:`FmiError`."""
        from fmpy.fmi1 import FMICallException

        try:
            return thunk()
        except FMICallException as e:
            self._check(function, int(e.status))
            return None
        except FmiError:
            raise
        except Exception as e:
            raise FmiError(self.name, function, f"failed ({e})", list(self._messages), self.time) from e

    # -- lifecycle -------------------------------------------------------------------------

    def instantiate(self) -> None:
        """Create the FMU instance."""
        f = self._fmu
        if self.major == 3:
            cb = logbridge.fmi3_logger_for(self.name)
            self._call("fmi3InstantiateCoSimulation", lambda: f.instantiate(loggingOn=True, logMessage=cb))
        elif self.major == 2:
            from fmpy.fmi2 import (
                calloc,
                fmi2CallbackAllocateMemoryTYPE,
                fmi2CallbackFreeMemoryTYPE,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
                free,
            )
            from fmpy.logging import addLoggerProxy

            cbs = fmi2CallbackFunctions()
            cbs.logger = _c_logger(fmi2CallbackLoggerTYPE)
            cbs.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cbs.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(byref(cbs))
            self._keep.append(cbs)
            self._call("fmi2Instantiate", lambda: f.instantiate(callbacks=cbs, loggingOn=True))
        else:
            from fmpy.fmi1 import (
                calloc,
                fmi1CallbackAllocateMemoryTYPE,
                fmi1CallbackFreeMemoryTYPE,
                fmi1CallbackFunctions,
                fmi1CallbackLoggerTYPE,
                free,
            )
            from fmpy.logging import addLoggerProxy

            cbs1 = fmi1CallbackFunctions()
            cbs1.logger = _c_logger(fmi1CallbackLoggerTYPE)
            cbs1.allocateMemory = fmi1CallbackAllocateMemoryTYPE(calloc)
            cbs1.freeMemory = fmi1CallbackFreeMemoryTYPE(free)
            addLoggerProxy(byref(cbs1))
            self._keep.append(cbs1)
            self._call("fmiInstantiateSlave", lambda: f.instantiate(functions=cbs1, loggingOn=True))
        if not f.component:
            raise FmiError(self.name, "instantiate", "returned NULL", list(self._messages))
        self._c.value = f.component
        self._state = "instantiated"
        if self.logging_on and self.major == 2:
            cats = [c.name for c in self.model.description.logCategories]
            self._call("fmi2SetDebugLogging", lambda: f.setDebugLogging(True, cats))

    def setup(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """Set up the experiment (FMI 2.0 setupExperiment; stored for 1.0 and 3.0)."""
        self._start, self._stop, self._tolerance = start_time, stop_time, tolerance
        self.time = start_time
        if self.major == 2:
            f = self._fmu
            self._call("fmi2SetupExperiment", lambda: f.setupExperiment(tolerance, start_time, stop_time))

    def enter_initialization(self) -> None:
        """Enter initialization mode (no-op in FMI 1.0, which initializes in one call)."""
        f = self._fmu
        if self.major == 3:
            self._call(
                "fmi3EnterInitializationMode",
                lambda: f.enterInitializationMode(self._tolerance, self._start, self._stop),
            )
        elif self.major == 2:
            self._call("fmi2EnterInitializationMode", f.enterInitializationMode)
        self._state = "initializing"

    def exit_initialization(self) -> None:
        """Leave initialization mode; the instance is then ready to step."""
        f = self._fmu
        if self.major == 1:
            self._call("fmiInitializeSlave", lambda: f.initialize(self._start, self._stop))
        else:
            self._call(f"fmi{self.major}ExitInitializationMode", f.exitInitializationMode)
        self._state = "stepping"

    def do_step(self, t: float, h: float) -> StepOutcome:
        """Advance from ``t`` by ``h`` seconds."""
        self.time = t
        if self.major == 3:
            st = self._do_step(self._c, c_double(t), c_double(h), self.no_set_prior, *self._step_refs)
            if st:
                self._check("fmi3DoStep", st)
            if self._term.value:
                return StepOutcome.TERMINATED
            return StepOutcome.COMPLETE
        st = self._do_step(self._c, c_double(t), c_double(h), self.no_set_prior)
        if st == 2 and self._terminated():
            return StepOutcome.TERMINATED
        if st:
            self._check(self._fname("DoStep"), st)
        return StepOutcome.COMPLETE

    def _terminated(self) -> bool:
        try:
            return bool(self._fmu.getBooleanStatus(3 if self.major == 2 else 0))
        except Exception:
            return False

    def terminate(self) -> None:
        """End the simulation of this instance."""
        if self._state in ("initializing", "stepping"):
            self._state = "terminated"
            name = "fmiTerminateSlave" if self.major == 1 else f"fmi{self.major}Terminate"
            self._call(name, self._fmu.terminate)

    def free(self) -> None:
        """Free the instance and unload the library."""
        if self._state == "freed":
            return
        if self._state == "fatal":
            # after Fatal the FMI standard allows no further call, not even freeing (and
            # PythonFMU, which has already released its objects, would free them twice)
            self._state = "freed"
            logbridge.unregister(self.name)
            log.debug("%s: not freed after a Fatal status", self.name)
            return
        f = self._fmu
        if self._state != "loaded" and f.component:
            name = "fmiFreeSlaveInstance" if self.major == 1 else f"fmi{self.major}FreeInstance"
            self._state = "freed"
            # the library stays loaded: unloading a library that embeds Python code
            # (PythonFMU) while the interpreter runs corrupts the heap, and reloading
            # the same FMU later in the process reuses the loaded copy anyway
            try:
                self._call(name, lambda: self._free_raw(f.component))
            finally:
                logbridge.unregister(self.name)
        else:
            self._state = "freed"
            logbridge.unregister(self.name)

    def _free_raw(self, component: Any) -> None:
        fn = self._dll[self._fname("FreeInstance" if self.major > 1 else "FreeSlaveInstance")]
        fn.restype = None
        fn.argtypes = [c_void_p]
        fn(component)
        self._fmu.component = None

    def close(self) -> None:
        """Terminate and free, whatever state was reached; log errors, never raise."""
        try:
            self.terminate()
        except Exception:
            log.warning("%s: terminate failed", self.name, exc_info=True)
        try:
            self.free()
        except Exception:
            log.warning("%s: free failed", self.name, exc_info=True)

    def __enter__(self) -> Slave:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def set_input_derivative(self, vr: int, order: int, value: float) -> None:
        """Give a Real input's ``order``-th time derivative for the next step (FMI 2.0)."""
        fn = self._raw("fmi2SetRealInputDerivatives")
        st = fn(self._c, byref(c_uint(vr)), c_size_t(1), byref(c_int(order)), byref(c_double(value)))
        if st:
            self._check("fmi2SetRealInputDerivatives", st)

    # -- state ---------------------------------------------------------------------------

    def state_support(self) -> str | None:
        """Return why this FMU's state cannot be saved to bytes and restored, or None if it can."""
        return state_support(self.model)

    def get_state(self) -> Any:
        """Return a copy of the FMU's state, in memory (free it with :meth:`free_state`)."""
        return self._call(f"fmi{self.major}GetFMUState", self._fmu.getFMUState)

    def set_state(self, state: Any) -> None:
        """Make a copy from :meth:`get_state` the FMU's state (the copy stays valid)."""
        self._call(f"fmi{self.major}SetFMUState", lambda: self._fmu.setFMUState(state))

    def free_state(self, state: Any) -> None:
        """Free a copy from :meth:`get_state`."""
        self._call(f"fmi{self.major}FreeFMUState", lambda: self._fmu.freeFMUState(state))

    def save_state(self) -> bytes:
        """Return the FMU's state serialized: bytes that :meth:`load_state` restores, in any process."""
        state = self.get_state()
        try:
            name = "fmi2SerializeFMUstate" if self.major == 2 else "fmi3SerializeFMUState"
            data: bytes = self._call(name, lambda: self._fmu.serializeFMUState(state))
        finally:
            self.free_state(state)
        return data

    def load_state(self, data: bytes) -> None:
        """Restore a state from :meth:`save_state` (of this FMU; the instance must be initialized)."""
        if self.major == 2:
            state = self._call("fmi2DeSerializeFMUstate", lambda: self._fmu.deSerializeFMUstate(data))
        else:
            state = self._call("fmi3DeserializeFMUState", lambda: self._fmu.deserializeFMUState(data))
        try:
            self.set_state(state)
        finally:
            self.free_state(state)

    # -- values ----------------------------------------------------------------------------

    def io(self, fmi_type: str, vrs: Sequence[int], n_values: int | None = None) -> IoGroup:
        """Return a preallocated vectorized accessor for ``vrs`` of type ``fmi_type``.

        ``n_values`` is the total number of values when some of ``vrs`` are FMI 3.0 arrays.
        """
        return IoGroup(self, fmi_type, vrs, n_values)

    def _fmi_type(self, signal_type: str) -> str:
        if self.major == 3:
            return {"Real": "Float64", "Integer": "Int32"}.get(signal_type, signal_type)
        return signal_type

    def get_values(self, fmi_type: str, vrs: Sequence[int], n_values: int | None = None) -> list[Any]:
        """Read variables of one FMI type (allocating; not for the hot loop)."""
        if not vrs:
            return []
        g = self.io(fmi_type, vrs, n_values)
        if fmi_type == "String":
            st = g._get(*g._args)
            if st:
                self._check(g._gname, st)
            return [(b or b"").decode("utf-8") for b in g.buffer]
        return g.get().tolist()

    def set_values(
        self, fmi_type: str, vrs: Sequence[int], values: Sequence[Any], n_values: int | None = None
    ) -> None:
        """Write variables of one FMI type (allocating; not for the hot loop)."""
        if not vrs:
            return
        g = self.io(fmi_type, vrs, n_values if n_values is not None else len(values))
        if fmi_type == "String":
            for i, v in enumerate(values):
                g.buffer[i] = str(v).encode("utf-8")
        else:
            g.values[:] = values
        g.set()

    def get_reals(self, vrs: Sequence[int]) -> list[float]:
        """Read Real (Float64) variables."""
        return self.get_values(self._fmi_type("Real"), vrs)

    def set_reals(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Write Real (Float64) variables."""
        self.set_values(self._fmi_type("Real"), vrs, values)

    def get_integers(self, vrs: Sequence[int]) -> list[int]:
        """Read Integer (Int32) variables."""
        return self.get_values(self._fmi_type("Integer"), vrs)

    def set_integers(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Write Integer (Int32) variables."""
        self.set_values(self._fmi_type("Integer"), vrs, values)

    def get_booleans(self, vrs: Sequence[int]) -> list[bool]:
        """Read Boolean variables."""
        return [bool(v) for v in self.get_values("Boolean", vrs)]

    def set_booleans(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """Write Boolean variables."""
        self.set_values("Boolean", vrs, [bool(v) for v in values])
