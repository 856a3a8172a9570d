"""Sandboxed FMUs (``--sandbox COMP,...|all``): a supplier's binary confined by the kernel.

A sandboxed component runs isolated (:mod:`cosim.fmi.remote`), and its worker, before it
loads the FMU, confines itself (``cosim/native/sandbox.c``): resource limits, no new
privileges, Landlock (the file system: it reads its FMU, the system's libraries and the
interpreter's installation, and writes only a private scratch folder removed after the run;
TCP only to the ports it is allowed) and seccomp-bpf (no exec, no fork beyond threads, no
new namespaces or mounts, no ptrace, signals only to itself, no sockets unless allowed, no
io_uring, bpf, perf, keyrings, SysV IPC, TIOCSTI). What the FMU tried and was denied comes
back to the master on a pipe and into the run's summary.

:func:`host` says what this machine's kernel offers; a sandbox that cannot hold is refused
with the reason, never run unprotected.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import struct
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import UsageError

__all__ = ["HostSupport", "host", "SandboxPolicy", "Denials", "parse_size", "require"]

#: the system's files every process reads (libraries, the loader's cache, time zones, CPUs)
SYSTEM_READS = (
    "/usr", "/lib", "/lib64", "/lib32", "/etc/ld.so.cache", "/etc/ld.so.conf", "/etc/ld.so.conf.d",
    "/etc/localtime", "/etc/nsswitch.conf", "/proc/cpuinfo", "/proc/meminfo", "/proc/stat",
    "/sys/devices/system/cpu", "/sys/fs/cgroup/cpu.max", "/dev/urandom", "/dev/random", "/dev/zero",
    "/opt/pybullet",
)  # fmt: skip
DEFAULT_MEMORY = 4 << 30
#: an untrusted FMU's call may take this long before its worker is killed, unless --step-timeout
#: says otherwise (a binary that spins forever must not hold the run)
SANDBOX_STEP_TIMEOUT_S = 60.0
_RECORD = struct.Struct("<iidq232s")
_KINDS = {1: "syscall", 2: "file", 3: "connect", 4: "memory"}
#: the system calls a report names, by x86-64 number
SYSCALLS = {
    59: "exec", 322: "exec", 57: "fork", 58: "fork", 56: "fork", 101: "ptrace", 310: "process_vm_readv",
    311: "process_vm_writev", 434: "pidfd_open", 438: "pidfd_getfd", 424: "signal", 62: "signal",
    234: "signal", 200: "signal", 297: "signal", 129: "signal", 41: "socket", 272: "namespace",
    308: "namespace", 165: "mount", 166: "mount", 155: "mount", 161: "chroot", 425: "io_uring",
    426: "io_uring", 427: "io_uring", 321: "bpf", 298: "perf_event_open", 323: "userfaultfd",
    250: "keyring", 248: "keyring", 249: "keyring", 29: "sysv_ipc", 64: "sysv_ipc", 68: "sysv_ipc",
    240: "mq_open", 302: "prlimit", 16: "ioctl", 141: "setpriority", 144: "sched_setscheduler",
}  # fmt: skip


@dataclass(frozen=True)
class HostSupport:
    """What the kernel offers a sandbox."""

    landlock_abi: int
    landlock_error: str | None
    seccomp: bool
    seccomp_actions: tuple[str, ...]
    user_namespaces: bool

    @property
    def usable(self) -> str | None:
        """None when a sandbox holds; else why not, and the fix."""
        import platform

        if sys.platform != "linux" or platform.machine() != "x86_64":
            return (f"the sandbox's system-call filter is written for x86-64 Linux, and this is "
                    f"{sys.platform} on {platform.machine()}")  # fmt: skip
        if self.landlock_abi < 1:
            return (f"the kernel offers no Landlock ({self.landlock_error}): boot it with `lsm=...,landlock` "
                    "(Linux 5.13 or newer), or allow the landlock_* system calls in the container's seccomp "
                    "profile")  # fmt: skip
        if not self.seccomp or "trap" not in self.seccomp_actions:
            return "the kernel offers no seccomp filters with SECCOMP_RET_TRAP (CONFIG_SECCOMP_FILTER)"
        return None

    def layers(self) -> list[str]:
        """Return the protections that hold on this host."""
        out = [
            "resource limits (data memory, open files, no core dumps)",
            "no_new_privs",
            f"Landlock ABI {self.landlock_abi}: file system (reads its FMU, the system libraries, the "
            "interpreter; writes a scratch folder only)",
        ]
        if self.landlock_abi >= 4:
            out.append("Landlock: TCP only to the allowed ports")
        if self.landlock_abi >= 6:
            out.append("Landlock: no abstract UNIX sockets or signals outside the sandbox")
        out.append("seccomp-bpf: no exec, fork, namespaces, mounts, ptrace, other processes' memory, "
                   "signals to others, sockets (unless allowed), io_uring, bpf, perf, keyrings, "
                   "SysV IPC")  # fmt: skip
        if self.landlock_abi < 10:
            out.append("(an FMU allowed the network may send UDP anywhere: Landlock limits UDP from ABI 10)")
        return out

    def report(self) -> dict[str, Any]:
        """Return the host's support, for `cosim inspect --host` and the summary."""
        return {
            "landlock_abi": self.landlock_abi,
            "landlock_error": self.landlock_error,
            "seccomp": self.seccomp,
            "seccomp_actions": list(self.seccomp_actions),
            "user_namespaces": self.user_namespaces,
            "sandbox": "available" if self.usable is None else f"unavailable: {self.usable}",
            "layers": self.layers() if self.usable is None else [],
        }


def _native() -> Any:
    from .native import load_kernel

    lib = load_kernel()
    if lib is None:
        raise UsageError("--sandbox needs cosim's native library (cosim/native), which could not be loaded.")
    return lib


def host() -> HostSupport:
    """Probe the kernel (no side effect on this process)."""
    abi, err = 0, None
    try:
        abi = int(_native().cosim_landlock_abi())
    except UsageError as e:
        err = str(e)
    if abi < 0:
        err, abi = os.strerror(-abi), 0
    try:
        actions = tuple(Path("/proc/sys/kernel/seccomp/actions_avail").read_text().split())
    except OSError:
        actions = ()
    status = ""
    with contextlib.suppress(OSError):
        status = Path("/proc/self/status").read_text()
    seccomp = "Seccomp:" in status and bool(actions)
    try:
        userns = int(Path("/proc/sys/user/max_user_namespaces").read_text()) > 0
    except (OSError, ValueError):
        userns = False
    return HostSupport(abi, err, seccomp, actions, userns)


def require() -> HostSupport:
    """Return the host's support, or refuse a sandbox that cannot hold (naming what is missing)."""
    h = host()
    if h.usable is not None:
        raise UsageError(f"--sandbox cannot be honoured on this machine: {h.usable}. Nothing was run; run "
                         "without --sandbox only if you trust the FMU (`cosim inspect --host` shows what the "
                         "kernel offers).")  # fmt: skip
    return h


def parse_size(text: str) -> int:
    """``4G``, ``512M``, ``100k`` or bytes."""
    t = text.strip().upper().removesuffix("B").removesuffix("I")
    scale = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}.get(t[-1:], 1)
    try:
        n = float(t[:-1] if t[-1:] in "KMGT" else t)
    except ValueError:
        raise UsageError(f"--memory-limit {text}: give a size such as 2G or 512M.") from None
    if not n > 0:
        raise UsageError(f"--memory-limit {text}: the limit must be positive.")
    return int(n * scale)


@dataclass
class SandboxPolicy:
    """What one sandboxed FMU may do."""

    component: str
    #: HOST:PORT endpoints it may reach (TCP ports limited by Landlock; UDP needs ABI 10)
    allow_net: list[str] = field(default_factory=list)
    memory_limit: int = DEFAULT_MEMORY
    scratch: Path | None = None

    def ports(self) -> list[int]:
        """Return the TCP ports of the allowed endpoints."""
        out = []
        for ep in self.allow_net:
            port = ep.rpartition(":")[2]
            try:
                out.append(int(port))
            except ValueError:
                raise UsageError(f"--allow-net {self.component}={ep}: give HOST:PORT.") from None
        return out

    def make_scratch(self) -> Path:
        """Create the FMU's private folder (its TMPDIR and HOME)."""
        self.scratch = Path(tempfile.mkdtemp(prefix=f"cosim-sandbox-{self.component}-"))
        return self.scratch

    def reads(self, fmu: Path) -> list[str]:
        """Return what the worker reads: its FMU, the interpreter, cosim, the system's libraries."""
        import cosim

        out = [str(Path(fmu).resolve())]
        for p in {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix, *sys.path}:
            if p and Path(p).is_absolute() and Path(p).exists():  # ('' is the cwd: the project, not granted)
                out.append(str(Path(p).resolve()))
        out.append(str(Path(cosim.__file__).resolve().parent))
        from .native import _cache_dir

        if _cache_dir().exists():
            out.append(str(_cache_dir()))
        out += [p for p in SYSTEM_READS if Path(p).exists()]
        return sorted(set(out))

    def environment(self, base: dict[str, str], fmu: Path, report_fd: int) -> dict[str, str]:
        """Return the worker's environment: scrubbed, its temporary and home folder the scratch."""
        assert self.scratch is not None
        keep = ("PATH", "LANG", "LC_ALL", "PYTHONPATH", "LD_LIBRARY_PATH", "COSIM_NATIVE", "XDG_CACHE_HOME",
                "OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")  # (cosim.numerics: the same bits)
        env = {k: v for k, v in base.items() if k in keep}
        from .native import native_library_path

        lib = native_library_path()
        s = str(self.scratch)
        env.update(
            TMPDIR=s, HOME=s, PYTHONNOUSERSITE="1", PYTHONDONTWRITEBYTECODE="1", OPENBLAS_NUM_THREADS="1",
            OMP_NUM_THREADS="1", MPLCONFIGDIR=s, PYTHONFAULTHANDLER="1",
            COSIM_SANDBOX=json.dumps({"reads": self.reads(fmu), "writes": [s, "/dev/null"],
                                      "ports": self.ports(),
                                      "allow_net": bool(self.allow_net), "memory": self.memory_limit,
                                      "fd": report_fd}),
        )  # fmt: skip
        if lib is not None:
            env["LD_PRELOAD"] = str(lib)
        if "XDG_CACHE_HOME" not in env:
            from .native import _cache_dir

            env["XDG_CACHE_HOME"] = str(_cache_dir().parent)
        return env


def apply_in_worker(time_address: int) -> int:
    """In the worker, before the FMU is loaded: confine this process; return the Landlock ABI."""
    spec = json.loads(os.environ["COSIM_SANDBOX"])
    lib = _native()
    fd = int(spec["fd"])
    reads = [*spec["reads"], f"/proc/{os.getpid()}"]
    writes = list(spec["writes"])
    ports = list(spec["ports"])
    r = (ctypes.c_char_p * max(1, len(reads)))(*[p.encode() for p in reads])
    w = (ctypes.c_char_p * max(1, len(writes)))(*[p.encode() for p in writes])
    pt = (ctypes.c_int * max(1, len(ports)))(*ports)
    err = ctypes.create_string_buffer(512)
    lib.cosim_sandbox_apply.restype = ctypes.c_int
    v, i = ctypes.c_void_p, ctypes.c_int
    lib.cosim_sandbox_apply.argtypes = [v, i, v, i, v, i, i, ctypes.c_long, i, v, ctypes.c_char_p, i]
    abi = lib.cosim_sandbox_apply(r, len(reads), w, len(writes), pt, len(ports), int(spec["allow_net"]),
                                  int(spec["memory"]), fd, time_address, err, len(err))  # fmt: skip
    if abi < 0:
        raise OSError(f"the sandbox could not be set up: {err.value.decode()}")
    return int(abi)


@dataclass
class Denials:
    """What a sandboxed FMU tried and was denied, by kind."""

    acts: dict[str, dict[str, Any]] = field(default_factory=dict)
    peak_memory_kb: int = 0

    def read(self, fd: int) -> None:
        """Take the records waiting on the report pipe (non-blocking)."""
        size = _RECORD.size
        while True:
            try:
                data = os.read(fd, size * 64)
            except BlockingIOError:
                return
            except OSError:
                return
            if not data:
                return
            for k in range(len(data) // size):
                kind, nr, t, value, detail = _RECORD.unpack_from(data, k * size)
                self._add(kind, nr, t, value, detail.split(b"\0", 1)[0].decode(errors="replace"))

    def _add(self, kind: int, nr: int, t: float, value: int, detail: str) -> None:
        if kind == 4:
            self.peak_memory_kb = max(self.peak_memory_kb, value)
            return
        act = SYSCALLS.get(nr, f"syscall {nr}") if kind == 1 else _KINDS.get(kind, "?")
        if kind == 2:
            act = f"{detail.split(' ', 1)[0]} file"
            detail = detail.split(" ", 1)[1] if " " in detail else detail
        entry = self.acts.setdefault(act, {"count": 0, "first_time_s": None, "examples": []})
        entry["count"] += 1
        if entry["first_time_s"] is None and t == t:
            entry["first_time_s"] = t
        if detail and len(entry["examples"]) < 5 and detail not in entry["examples"]:
            entry["examples"].append(detail)

    def report(self) -> dict[str, Any]:
        """Return the summary's entry."""
        return {"denied": self.acts, "peak_memory_MiB": round(self.peak_memory_kb / 1024, 1)}
