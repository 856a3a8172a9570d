"""An FMU in a worker process of its own, behind the same :class:`~cosim.fmi.slave.Slave` API.

A supplier's FMU is untrusted code: isolated, its segfault, ``abort()``, ``exit()`` or hang
ends that worker, not the run. The master's algorithm, observers and signal table do not
know the difference: the slave's "FMI functions" are the native library's proxy functions
(``cosim/native/isolate.c``), which the stepping kernel calls as it calls any FMU.

Two channels join master and worker:

- a **shared block** (a memfd, mapped by both) with the values of every registered
  accessor and a small request header; a step is one round trip (set the inputs, step,
  read the outputs), woken by eventfds after a short spin;
- a **control socket** for the rare calls (instantiate, initialize, terminate, strings,
  messages), pickled.

The master waits on the worker's pidfd too, so a dead worker is seen at once, and with
``--step-timeout`` a call that does not return in time kills it. Either way the slave
raises :class:`~cosim.errors.FmuCrashed` or :class:`~cosim.errors.FmuTimeout` naming the
component, the FMI call, how the process ended and the simulated time.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import mmap
import os
import pickle
import signal
import socket
import struct
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from ctypes import c_double, c_int, c_void_p
from pathlib import Path
from typing import Any

from ..errors import CosimError, FmiError, FmuCrashed, FmuLoadError, FmuTimeout
from .model import FmuModel
from .slave import IoGroup, Slave, StepOutcome

__all__ = ["RemoteSlave"]

log = logging.getLogger(__name__)

CMD_CONTROL, CMD_QUIT = 4, 5
DIED, TIMEOUT = 100, 101
_LEN = struct.Struct("<I")
#: how long a worker may take to start (import, extract and load the FMU)
START_TIMEOUT_S = 120.0


def send(sock: socket.socket, obj: Any) -> None:
    """Send one pickled message (length-prefixed)."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    sock.sendall(_LEN.pack(len(data)) + data)


def recv(sock: socket.socket) -> Any:
    """Receive one pickled message."""
    head = _recv_exact(sock, _LEN.size)
    return pickle.loads(_recv_exact(sock, _LEN.unpack(head)[0]))


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("the worker closed its control socket")
        buf += chunk
    return bytes(buf)


def _lib() -> Any:
    from ..native import load_kernel

    lib = load_kernel()
    if lib is None:
        raise FmuLoadError(
            "Isolating an FMU needs cosim's native library (cosim/native/_native*.so), which is not "
            "available: reinstall cosim with a C compiler present (pip install .)."
        )
    if not getattr(lib, "_isolate_declared", False):
        lib.cosim_isolate_shm_size.restype = c_int
        lib.cosim_proxy_new.restype = c_void_p
        lib.cosim_proxy_new.argtypes = [c_void_p, c_int, c_int, c_int, c_int, c_int]
        lib.cosim_proxy_request.argtypes = [c_void_p, c_int, c_int]
        lib.cosim_proxy_request.restype = c_int
        lib.cosim_proxy_flush.argtypes = [c_void_p]
        lib.cosim_proxy_flush.restype = c_int
        lib.cosim_proxy_register.argtypes = [c_void_p, c_void_p, c_int]
        lib.cosim_proxy_register.restype = None
        lib.cosim_proxy_dead.argtypes = [c_void_p]
        lib.cosim_proxy_terminated.argtypes = [c_void_p]
        lib.cosim_proxy_set_timeout.argtypes = [c_void_p, c_int]
        lib.cosim_proxy_set_timeout.restype = None
        lib.cosim_proxy_free.argtypes = [c_void_p]
        lib.cosim_proxy_free.restype = None
        for name in ("cosim_proxy2_get", "cosim_proxy2_set", "cosim_proxy3_get", "cosim_proxy3_set",
                     "cosim_proxy2_step", "cosim_proxy3_step"):  # fmt: skip
            fn = getattr(lib, name)
            fn.restype = c_int
            fn.argtypes = None
        lib._isolate_declared = True  # type: ignore[attr-defined]
    return lib


class _Dll:
    """What a :class:`Slave` takes for its FMU's library: the proxy functions."""

    def __init__(self, lib: Any, major: int) -> None:
        self.lib = lib
        self.v = 3 if major == 3 else 2

    def __getitem__(self, name: str) -> Any:
        if "Get" in name:
            return getattr(self.lib, f"cosim_proxy{self.v}_get")
        if "Set" in name:
            return getattr(self.lib, f"cosim_proxy{self.v}_set")
        if name.endswith("DoStep"):
            return getattr(self.lib, f"cosim_proxy{self.v}_step")
        raise AttributeError(name)


class RemoteSlave(Slave):
    """One FMU instance hosted in a worker process.

    Parameters
    ----------
    model
        The FMU (the worker loads it again from ``model.path``).
    instance_name
        The component name.
    interface
        ``CoSimulation`` or ``ModelExchange`` (integrated in the worker).
    tolerance
        Model exchange: the integrator's relative tolerance.
    timeout
        Seconds any FMI call may take (None: no limit).
    """

    native_capable = True

    def __init__(
        self,
        model: FmuModel,
        instance_name: str,
        *,
        logging_on: bool = False,
        interface: str = "CoSimulation",
        tolerance: float | None = None,
        timeout: float | None = None,
        sandbox: Any = None,
    ) -> None:
        if model.major == 1 and interface == "ModelExchange":
            raise FmuLoadError(f"Component '{instance_name}': FMI 1.0 model exchange cannot be isolated.")
        self.model = model
        self.name = instance_name
        self.major = model.major
        self.logging_on = logging_on
        self.interface = interface
        self.tolerance = tolerance
        self.timeout = timeout
        #: the :class:`~cosim.sandbox.SandboxPolicy` its worker confines itself by (None: isolated only)
        self.sandbox = sandbox
        self.denials: Any = None
        self._report: int | None = None
        self.time: float | None = None
        self._state = "loaded"
        self._start = 0.0
        self._stop: float | None = None
        self._tolerance: float | None = None
        self._keep: list[Any] = []
        self._messages: Any = []
        self._groups: list[IoGroup] = []
        self._call_name = "fmiInstantiate"
        self.lib = _lib()
        self._start_worker()
        self._dll = _Dll(self.lib, self.major)
        self._do_step = self._dll[self._fname("DoStep")]
        if self.major == 3:
            self._ev, self._term, self._early = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool()
            self._last = c_double()
            self._step_refs = (
                ctypes.byref(self._ev),
                ctypes.byref(self._term),
                ctypes.byref(self._early),
                ctypes.byref(self._last),
            )

    # -- the worker ----------------------------------------------------------------------

    def _start_worker(self) -> None:
        lib = self.lib
        header = lib.cosim_isolate_shm_size()
        values = sum(max(1, _size(v.shape)) for v in self.model.variables)
        self._capacity = header + 64 + 16 * 8 * values + (1 << 16)
        self._next = (header + 63) // 64 * 64
        fd = os.memfd_create(f"cosim-{self.name}", 0)
        os.ftruncate(fd, self._capacity)
        self._mm = mmap.mmap(fd, self._capacity)
        self._addr = ctypes.addressof(ctypes.c_char.from_buffer(self._mm))
        req, rep = os.eventfd(0, os.EFD_NONBLOCK), os.eventfd(0, os.EFD_NONBLOCK)
        self._sock, child = socket.socketpair()
        self._err = tempfile.TemporaryFile(prefix=f"cosim-{self.name}-", suffix=".log")  # noqa: SIM115
        cmd = [sys.executable, "-m", "cosim.fmi.worker", str(child.fileno()), str(fd), str(req), str(rep),
               str(self._capacity)]  # fmt: skip
        env = dict(os.environ, PYTHONFAULTHANDLER="1")
        fds = [child.fileno(), fd, req, rep]
        writer = None
        if self.sandbox is not None:  # the worker confines itself before it loads the FMU
            from ..sandbox import Denials

            self._report, writer = os.pipe2(os.O_NONBLOCK | os.O_CLOEXEC)
            os.set_blocking(writer, True)
            self.denials = Denials()
            self.sandbox.make_scratch()
            env = self.sandbox.environment(env, Path(self.model.path), writer)
            fds.append(writer)
        self._proc = subprocess.Popen(
            cmd, pass_fds=tuple(fds), stdin=subprocess.DEVNULL, stdout=self._err, stderr=self._err, env=env,
            close_fds=True, start_new_session=self.sandbox is not None,
            cwd=str(self.sandbox.scratch) if self.sandbox is not None else None,
        )  # fmt: skip
        child.close()
        os.close(fd)
        if writer is not None:
            os.close(writer)
        self._fds = [req, rep]
        self._pidfd = os.pidfd_open(self._proc.pid)
        timeout_ms = -1 if self.timeout is None else int(1000 * self.timeout)
        p = lib.cosim_proxy_new(c_void_p(self._addr), req, rep, self._pidfd, timeout_ms, 50)
        self._c = c_void_p(p)
        self._timeout_ms = timeout_ms
        lib.cosim_proxy_set_timeout(self._c, int(1000 * max(START_TIMEOUT_S, self.timeout or 0)))
        try:
            self._control(
                "open", str(Path(self.model.path).resolve()), self.name, self.interface, self.tolerance,
                self.logging_on,
                function="starting the worker (loading the FMU)",
            )  # fmt: skip
        finally:
            lib.cosim_proxy_set_timeout(self._c, timeout_ms)

    def _load(self) -> Any:  # pragma: no cover - the worker loads the FMU
        raise NotImplementedError

    def _raw(self, cname: str) -> Any:
        try:
            return self._dll[cname]
        except AttributeError:
            return self._missing(cname)

    def _control(self, *request: Any, function: str | None = None) -> Any:
        """Run one control request in the worker and return its result (raising its error)."""
        what = function or f"fmi{self.major}{request[0]}"
        self._call_name = what
        st = self.lib.cosim_proxy_flush(self._c)
        if st >= DIED:
            self._died(st, what)
        try:
            send(self._sock, request)
        except OSError:
            self._died(DIED, what)
        st = self.lib.cosim_proxy_request(self._c, CMD_CONTROL, -1)
        if st >= DIED:
            self._died(st, what)
        kind, payload = recv(self._sock)
        if kind == "ok":
            return payload
        cls, args, messages = payload
        self._messages = list(messages)
        if cls == "FmiError":
            raise FmiError(*args)
        raise FmuLoadError(args[0]) if cls == "FmuLoadError" else CosimError(args[0])

    def _died(self, status: int, function: str) -> None:
        """Raise the error for a worker that died or timed out (killing and reaping it)."""
        if status == TIMEOUT:
            self._kill()
            raise FmuTimeout(self.name, function, (self._timeout_ms or 0) / 1000.0, self.time)
        code = self._reap()
        how = describe_exit(code)
        self.read_denials()
        if self.sandbox is not None and self.denials is not None:
            limit = self.sandbox.memory_limit
            if self.denials.peak_memory_kb * 1024 >= 0.9 * limit:
                how += (f"; it had used {self.denials.peak_memory_kb / 1024:.0f} MiB of its memory limit of "
                        f"{limit / (1 << 20):.0f} MiB (--memory-limit): it ran out of memory")  # fmt: skip
        raise FmuCrashed(self.name, function, how, self.time, self._output())

    def _kill(self) -> None:
        if self._proc.poll() is None:
            self._proc.kill()
        self._reap()

    def _reap(self) -> int | None:
        if self.sandbox is not None and self.denials is not None:  # its peak memory, from the kernel
            code = self._wait4(10.0)
            if code is not None:
                return code
        try:
            return self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            try:
                return self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                return None

    def _wait4(self, timeout: float) -> int | None:
        """Reap the worker with wait4, keeping its peak resident memory; None if it lives on."""
        import time

        deadline = time.monotonic() + timeout
        while True:
            try:
                pid, status, ru = os.wait4(self._proc.pid, os.WNOHANG)
            except ChildProcessError:
                return None
            if pid:
                self._proc.returncode = os.waitstatus_to_exitcode(status)
                self.denials.peak_memory_kb = max(self.denials.peak_memory_kb, int(ru.ru_maxrss))
                return self._proc.returncode
            if time.monotonic() > deadline:
                return None
            time.sleep(0.005)

    def _output(self) -> list[str]:
        try:
            self._err.seek(0)
            text = self._err.read().decode("utf-8", "replace")
        except (OSError, ValueError):
            return []
        return _own_lines(text)[-8:]

    @property
    def dead(self) -> bool:
        """Whether the worker has died or was killed."""
        return bool(self.lib.cosim_proxy_dead(self._c)) or self._proc.poll() is not None

    # -- the choke point ------------------------------------------------------------------

    def _check(self, function: str, status: int) -> None:
        if status >= DIED:
            self._died(status, function)
        if status in (0, 1):
            return
        with contextlib.suppress(CosimError):
            self._messages = list(self._control("messages", function="reading the FMU's messages"))
        super()._check(function, status)

    # -- lifecycle -------------------------------------------------------------------------

    def instantiate(self) -> None:
        """Create the FMU instance in the worker."""
        self._control("instantiate", function=f"fmi{self.major}Instantiate")
        self._state = "instantiated"

    def setup(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """Set up the experiment."""
        self._start, self._stop, self._tolerance = start_time, stop_time, tolerance
        self.time = start_time
        self._control("setup", start_time, stop_time, tolerance, function=f"fmi{self.major}SetupExperiment")

    def enter_initialization(self) -> None:
        """Enter initialization mode."""
        self._control("enter_initialization", function=f"fmi{self.major}EnterInitializationMode")
        self._state = "initializing"

    def exit_initialization(self) -> None:
        """Leave initialization mode."""
        self._control("exit_initialization", function=f"fmi{self.major}ExitInitializationMode")
        self._state = "stepping"

    def do_step(self, t: float, h: float) -> StepOutcome:
        """Advance from ``t`` by ``h`` (one round trip)."""
        self.time = t
        if self.major == 3:
            st = self._do_step(self._c, c_double(t), c_double(h), self.no_set_prior, *self._step_refs)
            if st:
                self._check("fmi3DoStep", st)
            return StepOutcome.TERMINATED if self._term.value else StepOutcome.COMPLETE
        st = self._do_step(self._c, c_double(t), c_double(h), self.no_set_prior)
        if st == 2 and self._terminated():
            return StepOutcome.TERMINATED
        if st:
            self._check(self._fname("DoStep"), st)
        return StepOutcome.COMPLETE

    def _terminated(self) -> bool:
        return bool(self.lib.cosim_proxy_terminated(self._c))

    def terminate(self) -> None:
        """End the simulation of this instance."""
        if self._state in ("initializing", "stepping") and not self.dead:
            self._state = "terminated"
            self._control("terminate", function=f"fmi{self.major}Terminate")

    def free(self) -> None:
        """Free the instance and end the worker."""
        if self._state == "freed":
            return
        self._state = "freed"
        try:
            if not self.dead:
                self._control("free", function=f"fmi{self.major}FreeInstance")
                send(self._sock, ("quit",))
                self.lib.cosim_proxy_set_timeout(self._c, 5000)
                self.lib.cosim_proxy_request(self._c, CMD_QUIT, -1)
        except (CosimError, OSError):
            pass
        finally:
            self._shutdown()

    def read_denials(self) -> None:
        """Take what the sandboxed worker reported it was denied (non-blocking)."""
        if self._report is not None and self.denials is not None:
            self.denials.read(self._report)

    def _shutdown(self) -> None:
        try:
            self._proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        if self._report is not None:
            self.read_denials()
            with contextlib.suppress(OSError):
                os.close(self._report)
            self._report = None
        if self.sandbox is not None and self.sandbox.scratch is not None:
            import shutil

            shutil.rmtree(self.sandbox.scratch, ignore_errors=True)
        for fd in (*self._fds, self._pidfd):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._sock.close()
        self._err.close()
        self.lib.cosim_proxy_free(self._c)

    def close(self) -> None:
        """Terminate and free, also after the worker died; never raises."""
        try:
            self.terminate()
        except Exception:
            log.warning("%s: terminate failed", self.name, exc_info=True)
        try:
            self.free()
        except Exception:
            log.warning("%s: free failed", self.name, exc_info=True)

    # -- state ---------------------------------------------------------------------------

    def save_state(self) -> bytes:
        """Return the FMU's serialized state (saved in the worker)."""
        data: bytes = self._control("save_state", function=f"fmi{self.major}SerializeFMUstate")
        return data

    def load_state(self, data: bytes) -> None:
        """Restore a serialized state in the worker."""
        self._control("load_state", data, function=f"fmi{self.major}DeSerializeFMUstate")

    def get_state(self) -> Any:
        """Return a handle on a copy of the FMU's state, kept in the worker."""
        return self._control("get_state", function=f"fmi{self.major}GetFMUstate")

    def set_state(self, state: Any) -> None:
        """Make the worker's copy ``state`` the FMU's state."""
        self._control("set_state", state, function=f"fmi{self.major}SetFMUstate")

    def free_state(self, state: Any) -> None:
        """Free the worker's copy ``state``."""
        self._control("free_state", state, function=f"fmi{self.major}FreeFMUstate")

    def set_input_derivative(self, vr: int, order: int, value: float) -> None:
        """Give a Real input's time derivative for the next step (in the worker)."""
        self._control("input_derivative", vr, order, value, function="fmi2SetRealInputDerivatives")

    # -- values ----------------------------------------------------------------------------

    def io(self, fmi_type: str, vrs: Sequence[int], n_values: int | None = None) -> IoGroup:
        """Return an accessor whose values travel through the shared block."""
        g = IoGroup(self, fmi_type, vrs, n_values)
        k = len(self._groups)
        elem = ctypes.sizeof(type(g.buffer)._type_)
        nbytes = elem * g.n_values
        offset = self._next
        if offset + nbytes > self._capacity or k >= 256 or fmi_type == "String":
            raise FmiError(self.name, f"isolated access to {fmi_type} variables", "not supported", [])
        self._next = (offset + nbytes + 63) // 64 * 64
        self._control(
            "group", k, fmi_type, list(vrs), g.n_values, offset, elem, function="registering values"
        )
        self.lib.cosim_proxy_register(self._c, c_void_p(ctypes.addressof(g.vrs)), k)
        self._groups.append(g)
        return g

    def get_values(self, fmi_type: str, vrs: Sequence[int], n_values: int | None = None) -> list[Any]:
        """Read variables of one FMI type (a control call)."""
        if not vrs:
            return []
        out: list[Any] = self._control(
            "get_values", fmi_type, list(vrs), n_values, function=f"fmi{self.major}Get"
        )
        return out

    def set_values(
        self, fmi_type: str, vrs: Sequence[int], values: Sequence[Any], n_values: int | None = None
    ) -> None:
        """Write variables of one FMI type (a control call)."""
        if not vrs:
            return
        self._control(
            "set_values", fmi_type, list(vrs), list(values), n_values, function=f"fmi{self.major}Set"
        )


_TRACEBACK = ("Current thread", "Thread 0x", "File ", "Extension modules", "<no Python frame>")


def _own_lines(text: str) -> list[str]:
    """Return the worker's output without Python's fatal-error traceback.

    What is kept: the FMU's own lines and the first line of a fatal error.
    """
    out = []
    for line in text.splitlines():
        s = line.strip()
        if s and not s.startswith(_TRACEBACK) and "(most recent call first)" not in s:
            out.append(s)
    return out


def describe_exit(code: int | None) -> str:
    """How a process ended, as a phrase: ``was killed by signal 11 (SIGSEGV)``, ``exited with code 0``."""
    if code is None:
        return "was lost (no exit status)"
    if code < 0:
        try:
            sig = signal.Signals(-code).name
        except ValueError:
            sig = "an unknown signal"
        return f"was killed by signal {-code} ({sig})"
    return f"exited with code {code}" + (" (the FMU called exit())" if code in (0, 1) else "")


def _size(shape: tuple[int, ...]) -> int:
    n = 1
    for d in shape:
        n *= max(d, 1)
    return n
