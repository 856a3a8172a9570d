"""A model-exchange FMU (FMI 2.0 or 3.0) in a co-simulation slot.

:class:`ModelExchangeSlave` is a :class:`~cosim.fmi.slave.Slave`: the master sets its
inputs, calls ``do_step(t, h)`` and reads its outputs, as for any co-simulation FMU.
Between the communication points cosim integrates the FMU's continuous states with
SUNDIALS CVODE (BDF, dense Newton, through FMPy's binding) and handles its events as
the FMI standard prescribes (FMI 2.0 section 3.1, FMI 3.0 section 3.1):

- **state events**: CVODE's root finding on the event indicators locates the domain
  change; the step stops there;
- **time events**: the integration stops exactly at ``nextEventTime`` (CVODE's stop
  time, so the model is never evaluated beyond it);
- **step events**: ``completedIntegratorStep`` after every integrator step when the FMU
  asks for it (``needsCompletedIntegratorStep`` / not ``completedIntegratorStepNotNeeded``);
- **input events**: a discrete (Integer, Boolean or discrete Real) input that changes at a
  communication point is set in Event Mode, followed by an event iteration;
- after each event: the event iteration (``newDiscreteStates`` / ``updateDiscreteStates``
  until no more updates are needed), back to Continuous-Time Mode, the states (and
  nominals) re-read and CVODE re-initialized; ``terminateSimulation`` ends the run cleanly.

After ``exitInitializationMode`` the FMU is in Event Mode, so the first event
iteration runs before the first step. The relative tolerance comes from the SSD
annotation, ``--tolerance``, the FMU's DefaultExperiment or 1e-6; the absolute
tolerance of each state is the relative tolerance times the state's nominal value.
"""

from __future__ import annotations

import ctypes
import json
import logging
import math
from ctypes import byref, c_double, c_int, c_void_p
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import FmiError, FmuLoadError
from .model import FmuModel
from .slave import IoGroup, Slave, StepOutcome

__all__ = ["ModelExchangeSlave", "DEFAULT_TOLERANCE"]

log = logging.getLogger(__name__)

DEFAULT_TOLERANCE = 1e-6

_CV_ROOT_RETURN = 2


class _Cvode:
    """CVODE (BDF, dense linear solver) over raw FMU state functions, with a stop time."""

    def __init__(self, owner: ModelExchangeSlave, t0: float, rtol: float) -> None:
        from fmpy.sundials import cvode, libraries
        from fmpy.sundials.cvode import CVRhsFn, CVRootFn
        from fmpy.sundials.cvode_ls import CVodeSetLinearSolver
        from fmpy.sundials.nvector_serial import NV_DATA_S, N_VDestroy_Serial, N_VNew_Serial
        from fmpy.sundials.sundials_context import SUNContext_Create
        from fmpy.sundials.sundials_types import SUN_COMM_NULL, SUNContext, sunrealtype
        from fmpy.sundials.sunlinsol_dense import SUNLinSol_Dense
        from fmpy.sundials.sunmatrix_dense import SUNDenseMatrix

        self._cv = cvode
        self._destroy = N_VDestroy_Serial
        self._ctx_free = libraries.sundials_core.SUNContext_Free
        self._ctx_free.argtypes = [ctypes.POINTER(SUNContext)]
        self._ctx_free.restype = c_int
        self.owner = owner
        self.rtol = rtol
        self.nx = max(owner.nx, 1)  # no states: one dummy state with zero derivative
        self.nz = owner.nz
        self.ctx = SUNContext()
        self._ok(SUNContext_Create(SUN_COMM_NULL, byref(self.ctx)), "SUNContext_Create")
        self.x = N_VNew_Serial(self.nx, self.ctx)
        self.abstol = N_VNew_Serial(self.nx, self.ctx)
        self.px = NV_DATA_S(self.x)
        self.xa = np.ctypeslib.as_array(self.px, (self.nx,))
        self.atol = np.ctypeslib.as_array(NV_DATA_S(self.abstol), (self.nx,))
        self._nv_data = NV_DATA_S
        self.mem = cvode.CVodeCreate(cvode.CV_BDF, self.ctx)
        self.f_ = CVRhsFn(self._rhs)
        self.g_ = CVRootFn(self._roots)
        self._load_states()
        self._ok(cvode.CVodeInit(self.mem, self.f_, t0, self.x), "CVodeInit")
        self._ok(cvode.CVodeSVtolerances(self.mem, rtol, self.abstol), "CVodeSVtolerances")
        if self.nz:
            self._ok(cvode.CVodeRootInit(self.mem, self.nz, self.g_), "CVodeRootInit")
            cvode.CVodeSetNoInactiveRootWarn(self.mem)
        self.A = SUNDenseMatrix(self.nx, self.nx, self.ctx)
        self.LS = SUNLinSol_Dense(self.x, self.A, self.ctx)
        self._ok(CVodeSetLinearSolver(self.mem, self.LS, self.A), "CVodeSetLinearSolver")
        self._ok(cvode.CVodeSetMaxNumSteps(self.mem, 100_000), "CVodeSetMaxNumSteps")
        self._set_stop = libraries.sundials_cvode.CVodeSetStopTime
        self._set_stop.argtypes = [c_void_p, sunrealtype]
        self._set_stop.restype = c_int
        self._get_roots = cvode.CVodeGetRootInfo
        self.roots = np.zeros(max(self.nz, 1), dtype=np.int32)
        self.tret = sunrealtype(0.0)
        self.error: str | None = None

    def _ok(self, flag: int, what: str) -> None:
        if flag < 0:
            raise FmiError(self.owner.name, f"CVODE {what}", f"failed (flag {flag})", [], self.owner.time)

    def _load_states(self) -> None:
        o = self.owner
        if o.nx:
            o._call_raw(o._f_get_x, self.px, o.nx, "GetContinuousStates")
            nominal = np.ones(self.nx)
            o._call_raw(
                o._f_get_nominal, nominal.ctypes.data_as(ctypes.POINTER(c_double)), o.nx, "GetNominals"
            )
            nominal = np.where(np.isfinite(nominal) & (np.abs(nominal) > 0), np.abs(nominal), 1.0)
            self.atol[:] = self.rtol * nominal
        else:
            self.xa[:] = 0.0
            self.atol[:] = self.rtol

    def _rhs(self, t: float, y: Any, ydot: Any, user: Any) -> int:
        o = self.owner
        try:
            o._set_time(t)
            if o.nx:
                o._call_raw(o._f_set_x, self._nv_data(y), o.nx, "SetContinuousStates")
                o._call_raw(o._f_get_dx, self._nv_data(ydot), o.nx, "GetDerivatives")
            else:
                np.ctypeslib.as_array(self._nv_data(ydot), (1,))[0] = 0.0
        except FmiError as e:
            self.error = str(e)
            return -1
        return 0

    def _roots(self, t: float, y: Any, gout: Any, user: Any) -> int:
        o = self.owner
        try:
            o._set_time(t)
            if o.nx:
                o._call_raw(o._f_set_x, self._nv_data(y), o.nx, "SetContinuousStates")
            o._call_raw(o._f_get_z, gout, o.nz, "GetEventIndicators")
        except FmiError as e:
            self.error = str(e)
            return -1
        return 0

    def advance(self, t_next: float) -> tuple[bool, float]:
        """Integrate to ``t_next`` (never beyond); return (state event found, time reached)."""
        o = self.owner
        self._set_stop(self.mem, t_next)
        flag = self._cv.CVode(self.mem, t_next, self.x, byref(self.tret), self._cv.CV_NORMAL)
        if flag < 0:
            why = self.error or f"CVODE returned flag {flag} (the model may be too stiff or discontinuous)"
            t = self.tret.value
            raise FmiError(
                o.name, "model-exchange integration", f"failed at t = {t:g} s: {why}", list(o._messages), t
            )
        t = self.tret.value
        o._set_time(t)
        if o.nx:
            o._call_raw(o._f_set_x, self.px, o.nx, "SetContinuousStates")
        return flag == _CV_ROOT_RETURN, t

    def reset(self, t: float) -> None:
        """Re-read the states and nominals after an event and restart the integrator."""
        self._load_states()
        self._ok(self._cv.CVodeReInit(self.mem, t, self.x), "CVodeReInit")

    def free(self) -> None:
        if self.mem:
            self._cv.CVodeFree(byref(c_void_p(self.mem)))
            self.mem = None
            self._destroy(self.x)
            self._destroy(self.abstol)
            self._ctx_free(byref(self.ctx))


class _MeIo(IoGroup):
    """Inputs of a model-exchange FMU: discrete ones are set in Event Mode (an input event)."""

    __slots__ = ("discrete",)

    def __init__(
        self, slave: ModelExchangeSlave, fmi_type: str, vrs: Any, n_values: int | None = None
    ) -> None:
        super().__init__(slave, fmi_type, vrs, n_values)
        by_vr = slave._variability
        self.discrete = fmi_type not in ("Real", "Float64", "Float32") or any(
            by_vr.get(int(v)) in ("discrete", "fixed", "tunable") for v in vrs
        )
        self._set = self._deferred_set if self.discrete else self._continuous_set

    def _continuous_set(self, *args: Any) -> int:
        """Set continuous inputs now; a changed value restarts the integrator at the next step."""
        slave: ModelExchangeSlave = self.slave  # type: ignore[assignment]
        vals = np.ctypeslib.as_array(self.buffer)
        prev = slave._continuous_last.get(id(self))
        if prev is None or not np.array_equal(prev, vals):
            slave._continuous_last[id(self)] = vals.copy()
            slave._inputs_changed = True
        return int(slave._raw(self._sname)(*self._args))

    def _deferred_set(self, *args: Any) -> int:
        slave: ModelExchangeSlave = self.slave  # type: ignore[assignment]
        if slave._mode == "continuous":
            vals = np.ctypeslib.as_array(self.buffer).copy() if self.fmi_type != "String" else None
            prev = slave._discrete_last.get(id(self))
            if prev is not None and vals is not None and np.array_equal(prev, vals):
                return 0
            slave._pending[id(self)] = self
            return 0
        st = int(slave._raw(self._sname)(*self._args))
        if self.fmi_type != "String":
            slave._discrete_last[id(self)] = np.ctypeslib.as_array(self.buffer).copy()
        return st


class ModelExchangeSlave(Slave):
    """An FMI 2.0/3.0 model-exchange FMU behind the co-simulation :class:`Slave` API.

    Parameters
    ----------
    model
        The loaded FMU; it must have a model-exchange interface.
    instance_name
        The component name.
    logging_on
        FMU debug logging.
    tolerance
        CVODE's relative tolerance (default: the FMU's DefaultExperiment, else 1e-6).
    """

    native_capable = False

    def __init__(
        self, model: FmuModel, instance_name: str, *, logging_on: bool = False, tolerance: float | None = None
    ) -> None:
        if model.me_identifier is None:
            raise FmuLoadError(f"FMU '{model.path}' has no model-exchange interface.")
        if model.major not in (2, 3):
            raise FmuLoadError(
                f"Component '{instance_name}': FMU '{model.path.name}' is an FMI {model.fmi_version} "
                "model-exchange FMU; cosim integrates FMI 2.0 and 3.0 model-exchange FMUs."
            )
        self.tolerance = tolerance or model.default_tolerance or DEFAULT_TOLERANCE
        self.nx = model.n_states
        self.nz = model.n_event_indicators
        self._variability = {
            v.value_reference: v.variability for v in model.variables if v.causality == "input"
        }
        self._pending: dict[int, _MeIo] = {}
        #: every accessor made, by (type, value references): a restored state finds its inputs
        self._ios: dict[tuple[str, tuple[int, ...]], _MeIo] = {}
        self._discrete_last: dict[int, NDArray[Any]] = {}
        self._continuous_last: dict[int, NDArray[Any]] = {}
        self._inputs_changed = False
        self._mode = "loaded"
        self._solver: _Cvode | None = None
        self._next_event: float | None = None
        self._t = 0.0
        self.terminated_early = False
        super().__init__(model, instance_name, logging_on=logging_on)
        pre = f"fmi{self.major}"
        self._f_set_time = self._raw(pre + "SetTime")
        self._f_get_x = self._raw(pre + "GetContinuousStates")
        self._f_set_x = self._raw(pre + "SetContinuousStates")
        self._f_get_dx = self._raw(
            pre + ("GetDerivatives" if self.major == 2 else "GetContinuousStateDerivatives")
        )
        self._f_get_z = self._raw(pre + "GetEventIndicators")
        self._f_get_nominal = self._raw(pre + "GetNominalsOfContinuousStates")

    def _load(self) -> Any:
        from fmpy.fmi2 import FMU2Model
        from fmpy.fmi3 import FMU3Model

        ident = self.model.me_identifier
        assert ident is not None
        lib = self.model.binary_path(ident)
        cls = FMU2Model if self.major == 2 else FMU3Model
        try:
            return cls(
                guid=self.model.guid,
                unzipDirectory=str(self.model.directory),
                modelIdentifier=ident,
                instanceName=self.name,
                libraryPath=str(lib),
            )
        except Exception as e:
            raise FmuLoadError(
                f"Component '{self.name}': the model-exchange binary of FMU '{self.model.path.name}' cannot "
                f"be loaded ({e})."
            ) from e

    # -- raw calls ---------------------------------------------------------------------------

    def _call_raw(self, fn: Any, ptr: Any, n: int, what: str) -> None:
        st = fn(self._c, ptr, ctypes.c_size_t(n))
        if st > 1:
            self._check(f"fmi{self.major}{what}", st)

    def _set_time(self, t: float) -> None:
        st = self._f_set_time(self._c, c_double(t))
        if st > 1:
            self._check(f"fmi{self.major}SetTime", st)

    def io(self, fmi_type: str, vrs: Any, n_values: int | None = None) -> IoGroup:
        """Accessors whose discrete inputs are set in Event Mode."""
        g = _MeIo(self, fmi_type, vrs, n_values)
        self._ios[(fmi_type, tuple(int(v) for v in vrs))] = g
        return g

    # -- state: the FMU's, and the integration's own --------------------------------------------

    _MAGIC = b"CMES"

    def save_state(self) -> bytes:
        """Return the FMU's state and this slave's (time, next event, the inputs last set).

        The integrator's history is not part of it: a restored run restarts CVODE at the
        checkpoint, so it goes on to the integrator's tolerance, not bit for bit.
        """
        last = {}
        for key, g in self._ios.items():
            for kind, table in (("c", self._continuous_last), ("d", self._discrete_last)):
                if id(g) in table:
                    last[f"{kind}|{key[0]}|{','.join(map(str, key[1]))}"] = table[id(g)].tolist()
        extra = {
            "t": self._t,
            "next_event": self._next_event,
            "terminated_early": self.terminated_early,
            "mode": self._mode,
            "last": last,
        }
        head = json.dumps(extra).encode()
        return self._MAGIC + len(head).to_bytes(4, "little") + head + super().save_state()

    def load_state(self, data: bytes) -> None:
        """Restore a state of :meth:`save_state`, then restart the integrator at its time."""
        if data[:4] != self._MAGIC:
            raise FmiError(self.name, "restoring a model-exchange state", "not a state of this slave", [])
        n = int.from_bytes(data[4:8], "little")
        extra = json.loads(data[8 : 8 + n])
        super().load_state(data[8 + n :])
        self._t = float(extra["t"])
        self._next_event = extra["next_event"]
        self.terminated_early = bool(extra["terminated_early"])
        self._mode = str(extra["mode"])
        self._pending.clear()
        for name, values in extra["last"].items():
            kind, fmi_type, refs = name.split("|")
            g = self._ios.get((fmi_type, tuple(int(v) for v in refs.split(",") if v)))
            if g is not None:
                table = self._continuous_last if kind == "c" else self._discrete_last
                table[id(g)] = np.asarray(values)
        self._inputs_changed = False
        if self._solver is not None and self._mode == "continuous":
            self._solver.reset(self._t)

    # -- lifecycle ---------------------------------------------------------------------------

    def setup(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """Set up the experiment with the integration tolerance."""
        self._t = start_time
        super().setup(start_time, stop_time, tolerance if tolerance is not None else self.tolerance)

    def enter_initialization(self) -> None:
        """Enter Initialization Mode."""
        super().enter_initialization()
        self._mode = "initialization"

    def exit_initialization(self) -> None:
        """Leave Initialization Mode, run the first event iteration, start the integrator."""
        f = self._fmu
        self._call(f"fmi{self.major}ExitInitializationMode", f.exitInitializationMode)
        self._mode = "event"
        self._state = "stepping"
        self._event_iteration()
        if self.terminated_early:
            return
        self._enter_continuous()
        self._solver = _Cvode(self, self._t, self.tolerance) if (self.nx or self.nz) else None

    def _enter_continuous(self) -> None:
        f = self._fmu
        self._call(f"fmi{self.major}EnterContinuousTimeMode", f.enterContinuousTimeMode)
        self._mode = "continuous"

    def _enter_event(self) -> None:
        f = self._fmu
        self._call(f"fmi{self.major}EnterEventMode", f.enterEventMode)
        self._mode = "event"

    def _event_iteration(self) -> bool:
        """Update discrete states until stable; return whether the states' values changed."""
        f = self._fmu
        name = "fmi2NewDiscreteStates" if self.major == 2 else "fmi3UpdateDiscreteStates"
        update = f.newDiscreteStates if self.major == 2 else f.updateDiscreteStates
        changed = False
        for _ in range(10_000):
            need, terminate, nominals, values, defined, t_next = self._call(name, update)
            changed = changed or values or nominals
            if terminate:
                self.terminated_early = True
                log.info("%s: the FMU asked to terminate at t = %g s", self.name, self._t)
                return changed
            if not need:
                self._next_event = float(t_next) if defined else None
                return changed
        raise FmiError(
            self.name, name, "did not settle in 10000 event iterations", list(self._messages), self._t
        )

    def _handle_event(self, t: float) -> None:
        self._enter_event()
        self._event_iteration()
        if self.terminated_early:
            return
        self._enter_continuous()
        if self._solver is not None:
            self._solver.reset(t)

    def _input_event(self) -> None:
        """Set the discrete inputs that changed at this communication point, in Event Mode."""
        self._enter_event()
        for g in self._pending.values():
            st = int(self._raw(g._sname)(*g._args))
            if st > 1:
                self._check(g._sname, st)
            if g.fmi_type != "String":
                self._discrete_last[id(g)] = np.ctypeslib.as_array(g.buffer).copy()
        self._pending.clear()
        self._event_iteration()
        if self.terminated_early:
            return
        self._enter_continuous()

    def do_step(self, t: float, h: float) -> StepOutcome:
        """Integrate from ``t`` to ``t + h``, handling every event on the way."""
        if self.terminated_early:
            return StepOutcome.TERMINATED
        self.time = t
        t_end = t + h
        eps = 1e-12 * max(1.0, abs(t_end))
        if self._pending:
            self._input_event()
            if self.terminated_early:
                return StepOutcome.TERMINATED
        if self._solver is not None and self._inputs_changed:
            self._solver.reset(self._t)  # an input jumped at the communication point
        self._inputs_changed = False
        cur = self._t
        guard = 0
        while cur < t_end - eps:
            guard += 1
            if guard > 1_000_000:
                raise FmiError(self.name, "model-exchange integration", "made no progress (event chattering)",
                               list(self._messages), cur)  # fmt: skip
            t_next = t_end
            te = self._next_event
            if te is not None and cur - eps < te < t_next:
                t_next = te
            if self._solver is not None:
                state_event, cur = self._solver.advance(t_next)
            else:
                state_event, cur = False, t_next
                self._set_time(cur)
            self._t = cur
            step_event = False
            if self.model.needs_completed_integrator_step:
                step_event, terminate = self._call(
                    f"fmi{self.major}CompletedIntegratorStep", lambda: self._fmu.completedIntegratorStep(True)
                )
                if terminate:
                    self.terminated_early = True
                    return StepOutcome.TERMINATED
            te = self._next_event
            time_event = te is not None and cur >= te - eps
            if state_event or time_event or step_event:
                self._handle_event(cur)
                if self.terminated_early:
                    return StepOutcome.TERMINATED
        self._t = t_end if abs(cur - t_end) <= eps else cur
        return StepOutcome.COMPLETE

    def terminate(self) -> None:
        """End the simulation of this instance."""
        if self._state in ("initializing", "stepping"):
            self._state = "terminated"
            self._call(f"fmi{self.major}Terminate", self._fmu.terminate)

    def free(self) -> None:
        """Free the integrator, then the instance."""
        if self._solver is not None:
            self._solver.free()
            self._solver = None
        super().free()


_ = math
