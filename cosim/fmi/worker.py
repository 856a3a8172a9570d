"""The worker process of an isolated FMU: ``python -m cosim.fmi.worker CTL SHM REQ REP SIZE``.

Started by :class:`cosim.fmi.remote.RemoteSlave` with the control socket, the shared
block and the two doorbells as inherited file descriptors. It hosts one
:class:`~cosim.fmi.slave.Slave` (or model-exchange slave), registers its accessors and
its step function with the native serve loop, which answers steps, gets and sets in C,
and handles the control requests in Python. It dies with the master (``PR_SET_PDEATHSIG``)
and prints a Python traceback on a fatal signal (``faulthandler``).
"""

from __future__ import annotations

import ctypes
import faulthandler
import mmap
import os
import socket
import sys
from ctypes import c_double, c_int, c_size_t, c_void_p
from typing import Any

CMD_CONTROL, CMD_QUIT = 4, 5
_IO2 = ctypes.CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)
_IO3 = ctypes.CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p, c_size_t)
_STEP = ctypes.CFUNCTYPE(c_int, c_double, c_double)
_CFUNC: Any = type(ctypes.CDLL(None).malloc).__mro__[1]  # ctypes' base class of C function pointers


def _die_with_parent() -> None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, 9)  # PR_SET_PDEATHSIG, SIGKILL
        if os.getppid() == 1:
            os._exit(1)
    except (OSError, AttributeError):
        pass


class Worker:
    """Serves one FMU instance."""

    def __init__(self, ctl: int, shm: int, req: int, rep: int, size: int) -> None:
        from ..native import load_kernel
        from .remote import _lib

        self.sock = socket.socket(fileno=ctl)
        self.mm = mmap.mmap(shm, size)
        self.addr = ctypes.addressof(ctypes.c_char.from_buffer(self.mm))
        load_kernel()
        lib = _lib()
        lib.cosim_serve_new.restype = c_void_p
        lib.cosim_serve_new.argtypes = [c_void_p, c_int, c_int, c_int]
        lib.cosim_serve.argtypes = [c_void_p]
        lib.cosim_serve.restype = c_int
        lib.cosim_serve_reply.argtypes = [c_void_p, c_int]
        lib.cosim_serve_reply.restype = None
        lib.cosim_serve_slave.argtypes = [c_void_p, c_void_p, c_void_p, c_int, c_void_p]
        lib.cosim_serve_slave.restype = None
        lib.cosim_serve_group.argtypes = [c_void_p, c_int, c_void_p, c_void_p, c_void_p, c_void_p] + [
            c_int
        ] * 5
        lib.cosim_serve_group.restype = None
        self.lib = lib
        self.serve = c_void_p(lib.cosim_serve_new(c_void_p(self.addr), req, rep, 50))
        self.slave: Any = None
        self.keep: list[Any] = []
        self.error: str | None = None
        #: the FMU states the master holds in memory, by a handle it was given
        self.states: dict[int, Any] = {}

    def run(self) -> None:
        """Serve requests until the master quits."""
        from .remote import recv, send

        while True:
            cmd = self.lib.cosim_serve(self.serve)
            if cmd != CMD_CONTROL:  # quit, or a broken doorbell
                self.lib.cosim_serve_reply(self.serve, 0)
                return
            request = recv(self.sock)
            if request[0] == "quit":
                send(self.sock, ("ok", None))
                continue
            try:
                result = self.handle(*request)
                send(self.sock, ("ok", result))
            except Exception as e:
                from ..errors import FmiError

                payload: tuple[str, tuple[Any, ...], list[str]]
                if isinstance(e, FmiError):
                    payload = ("FmiError", (e.instance, e.function, e.status, e.messages, e.time), e.messages)
                else:
                    payload = (type(e).__name__, (str(e),), list(getattr(self.slave, "_messages", []) or []))
                send(self.sock, ("err", payload))
            self.lib.cosim_serve_reply(self.serve, 0)

    def handle(self, what: str, *args: Any) -> Any:
        """Answer one control request."""
        s = self.slave
        if what == "open":
            return self.open(*args)
        if what == "instantiate":
            s.instantiate()
            self.register_step()
        elif what == "setup":
            s.setup(*args)
        elif what == "enter_initialization":
            s.enter_initialization()
        elif what == "exit_initialization":
            s.exit_initialization()
        elif what == "terminate":
            s.terminate()
        elif what == "free":
            s.free()
        elif what == "group":
            self.group(*args)
        elif what == "get_values":
            return s.get_values(*args)
        elif what == "set_values":
            s.set_values(*args)
        elif what == "save_state":
            return s.save_state()
        elif what == "load_state":
            s.load_state(*args)
        elif what == "get_state":
            state = s.get_state()
            self.states[id(state)] = state
            return id(state)
        elif what == "set_state":
            s.set_state(self.states[args[0]])
        elif what == "free_state":
            s.free_state(self.states.pop(args[0]))
        elif what == "input_derivative":
            s.set_input_derivative(*args)
        elif what == "messages":
            msgs = list(s._messages) if s is not None else []
            if self.error:
                msgs.append(self.error)
                self.error = None
            return msgs
        else:
            raise ValueError(f"unknown request {what}")
        return None

    def open(self, path: str, name: str, interface: str, tolerance: float | None, logging_on: bool) -> None:
        """Load the FMU and make its slave (a sandboxed worker confines itself first)."""
        if "COSIM_SANDBOX" in os.environ:
            from ..sandbox import apply_in_worker

            self.lib.cosim_isolate_time_offset.restype = c_int
            apply_in_worker(self.addr + self.lib.cosim_isolate_time_offset())
        from .model import load_model

        model = load_model(path)
        if interface == "ModelExchange":
            from .me import ModelExchangeSlave

            self.slave = ModelExchangeSlave(model, name, logging_on=logging_on, tolerance=tolerance)
        else:
            from .slave import Slave

            self.slave = Slave(model, name, logging_on=logging_on)

    def register_step(self) -> None:
        """Give the serve loop the step function (the FMU's, or a callback for model exchange)."""
        s = self.slave
        if s.native_capable:
            abi = 3 if s.major == 3 else 2
            status = None
            if s.major == 2:
                fn = s._raw("fmi2GetBooleanStatus")
                status = ctypes.cast(fn, c_void_p)
            self.lib.cosim_serve_slave(self.serve, s._c, ctypes.cast(s._do_step, c_void_p), abi, status)
            return
        from ..errors import CosimError
        from .slave import StepOutcome

        def python_step(t: float, h: float) -> int:
            try:
                return 1000 if s.do_step(t, h) is StepOutcome.TERMINATED else 0
            except CosimError as e:
                self.error = str(e)
                return 3

        cb = _STEP(python_step)
        self.keep.append(cb)
        self.lib.cosim_serve_slave(self.serve, s._c, ctypes.cast(cb, c_void_p), 0, None)

    def group(self, k: int, fmi_type: str, vrs: list[int], n_values: int, offset: int, elem: int) -> None:
        """Register accessor ``k`` of the master with a real one of the slave."""
        g = self.slave.io(fmi_type, vrs, n_values)
        fns = []
        for raw in (g._get, g._set):
            if isinstance(raw, _CFUNC):
                fns.append(ctypes.cast(raw, c_void_p))
            else:  # a Python accessor (model exchange): called back from the serve loop

                def call(*_a: Any, _raw: Any = raw, _g: Any = g) -> int:
                    return int(_raw(*_g._args))

                cb = (_IO3 if self.slave.major == 3 else _IO2)(call)
                self.keep.append(cb)
                fns.append(ctypes.cast(cb, c_void_p))
        abi = 3 if self.slave.major == 3 else 2
        self.keep.append(g)
        h = self.lib
        vr, buf = c_void_p(ctypes.addressof(g.vrs)), c_void_p(ctypes.addressof(g.buffer))
        h.cosim_serve_group(self.serve, k, fns[0], fns[1], vr, buf, abi, len(vrs), n_values, elem, offset)


def main(argv: list[str]) -> int:
    """Serve until the master quits (or dies)."""
    _die_with_parent()
    faulthandler.enable()
    ctl, shm, req, rep, size = (int(a) for a in argv)
    w = Worker(ctl, shm, req, rep, size)
    w.run()
    if "COSIM_SANDBOX" in os.environ:
        w.lib.cosim_sandbox_memory_final()  # the summary's peak memory
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
