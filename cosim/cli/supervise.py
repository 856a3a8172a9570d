"""``cosim run`` under supervision: a crashed run is never a success and never costs the recording.

FMUs run inside the simulating process unless isolated, so an FMU that segfaults,
aborts or calls ``exit()`` takes that process down with it, and one that hangs stops it.
The command therefore forks: the child simulates (exactly as an unsupervised run would),
the parent watches it. The child reports its exit code before it ends; when it ends
without one (a signal, an unexpected ``exit()``), or makes no progress for longer than
``--step-timeout`` inside an FMU that is not isolated, the parent

- kills what is left of it,
- names the component, the FMI call and the simulated time, read from a small block of
  memory the child keeps up to date (:class:`cosim.execution.Beacon`),
- rewrites the truncated MCAP into a valid file holding every chunk the child flushed (the
  recorder flushes every few simulated seconds: that is what a crash can cost),
- writes ``RUN.summary.json`` with ``success: false`` and the failure, and exits with 1.

The child leaves with ``os._exit`` after everything is written, so nothing at interpreter
teardown (a library that corrupts the heap while unloading) can change a run's result.
``COSIM_NO_SUPERVISE=1`` (or ``--no-supervise``) runs in one process.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import json
import mmap
import os
import select
import signal
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ["supervised", "Reporter"]

_WHAT = ("setting the inputs of", "the step of", "reading the outputs of")
_CALL = ("fmiSet", "fmiDoStep", "fmiGet")


class Reporter:
    """The child's side: tells the supervisor what it runs, and how it ended."""

    def __init__(self, fd: int, beacon: Any) -> None:
        self.fd = fd
        self.beacon = beacon

    def send(self, **msg: Any) -> None:
        """Write one JSON line to the supervisor."""
        with contextlib.suppress(OSError):
            os.write(self.fd, (json.dumps(msg) + "\n").encode())


def supervised(args: argparse.Namespace, run: Any) -> int:
    """Run ``run(args, reporter)`` in a child process and watch it; return the exit code."""
    from ..execution import Beacon

    block = mmap.mmap(-1, 4096)
    beacon = Beacon.from_buffer(block)
    r, w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    import gc

    gc.freeze()  # the child's collector leaves what it inherits alone (no copy-on-write of it)
    pid = os.fork()
    if pid == 0:  # a stand-in parent: the run is its child, so an FMU that signals its parent
        os.close(r)  # (getppid) reaches this, never the user's process
        _die_with_parent()
        _stand_in(args, run, w, beacon)
    os.close(w)
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the child; it ends the run
    try:
        return _watch(args, pid, r, beacon)
    finally:
        signal.signal(signal.SIGINT, old)
        os.close(r)


def _stand_in(args: argparse.Namespace, run: Any, w: int, beacon: Any) -> None:
    """Fork the run and wait for it, ending as it ended (never returns)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the run handles Ctrl-C
    pid = os.fork()
    if pid == 0:  # the run: simulate
        _die_with_parent()
        signal.signal(signal.SIGINT, signal.default_int_handler)
        code = 1
        rep = Reporter(w, beacon)
        try:
            code = run(args, rep)
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
        except BaseException:  # the CLI's own handling has already printed the error
            import traceback

            traceback.print_exc()
            code = 1
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            rep.send(event="end", code=code)
            os._exit(code)
    os.close(w)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):  # end as the run did, so the supervisor reports its signal
        sig = os.WTERMSIG(status)
        if sig not in (signal.SIGKILL, signal.SIGSTOP):  # these two cannot be handled anyway
            signal.signal(sig, signal.SIG_DFL)
        os.kill(os.getpid(), sig)
    os._exit(os.WEXITSTATUS(status) if os.WIFEXITED(status) else 1)


def _die_with_parent() -> None:
    """Linux: end when the supervisor is killed (and so do the isolated FMUs' workers)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(1, 9)  # PR_SET_PDEATHSIG, SIGKILL


def _watch(args: argparse.Namespace, pid: int, r: int, beacon: Any) -> int:
    info: dict[str, Any] = {}
    end: int | None = None
    buf = b""
    timeout = getattr(args, "step_timeout", None)
    last_seen = (-1, -1, -1)
    last_change = time.monotonic()
    killed_for_hang = False
    status = None
    while True:
        ready, _, _ = select.select([r], [], [], 0.1)
        if ready:
            chunk = os.read(r, 65536)
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                try:
                    msg = json.loads(line)
                except ValueError:
                    continue
                if msg.get("event") == "end":
                    end = int(msg.get("code", 1))
                else:
                    info.update(msg)
            if not chunk:  # the child closed the pipe: it is ending
                _, status = os.waitpid(pid, 0)
                break
        done, st = os.waitpid(pid, os.WNOHANG)
        if done:
            status = st
            while True:  # what it wrote before ending
                rest = os.read(r, 65536)
                if not rest:
                    break
                buf += rest
            for line in buf.split(b"\n"):
                try:
                    msg = json.loads(line)
                except ValueError:
                    continue
                if msg.get("event") == "end":
                    end = int(msg.get("code", 1))
            break
        if timeout:
            seen = (int(beacon.tick), int(beacon.where[2]), int(beacon.phase))
            now = time.monotonic()
            if seen != last_seen:
                last_seen, last_change = seen, now
            elif now - last_change > _limit(timeout, beacon, info):
                killed_for_hang = True
                os.kill(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
                break
    if end is not None and not killed_for_hang:
        return end
    return _report_crash(info, beacon, status, timeout if killed_for_hang else None)


def _limit(timeout: float, beacon: Any, info: dict[str, Any]) -> float:
    """Return how long the child may show no progress.

    The timeout, longer while an isolated FMU is at work (its own proxy enforces the
    timeout and reports it).
    """
    isolated = set(info.get("isolated", []))
    comp = _component(beacon, info)
    return 2 * timeout + 5 if comp in isolated else timeout


def _component(beacon: Any, info: dict[str, Any]) -> str | None:
    phase = beacon.PHASES[beacon.phase] if 0 <= beacon.phase < len(beacon.PHASES) else "?"
    if phase == "stepping":
        order = info.get("order") or []
        i = int(beacon.where[0])
        return order[i] if 0 <= i < len(order) else None
    comps = info.get("components") or []
    i = int(beacon.component)
    return comps[i] if 0 <= i < len(comps) else None


def _report_crash(info: dict[str, Any], beacon: Any, status: int | None, hung: float | None) -> int:
    from ..fmi.remote import describe_exit

    phase = beacon.PHASES[beacon.phase] if 0 <= beacon.phase < len(beacon.PHASES) else "loading"
    comp = _component(beacon, info)
    if phase == "stepping" and int(beacon.where[0]) >= 0:
        what = int(beacon.where[1])
        call = f"fmi{info.get('fmi', {}).get(comp, 2)}{_CALL[what][3:]}" if 0 <= what < 3 else "an FMI call"
    else:
        call = {
            "instantiating": "instantiation",
            "initializing": "initialization",
            "terminating": "termination",
        }.get(phase, phase)
    t = float(beacon.time) if phase == "stepping" else float(info.get("start_time", 0.0))
    code = os.waitstatus_to_exitcode(status) if status is not None else None
    if hung is not None:
        how = f"made no progress for {hung:g} s (--step-timeout) and was killed"
    else:
        how = describe_exit(code)
    who = f"component '{comp}'" if comp else "the simulation"
    during = f" during {call}" if comp else f" while {phase}"
    failure = (
        f"The run process {how}{during} of {who} at t = {t:g} s: an FMU running inside the process "
        f"{'hung' if hung is not None else 'crashed it'}."
    )
    rec = info.get("recording")
    kept = None
    if rec and str(rec).lower().endswith(".mcap") and Path(rec).exists():
        from ..observers.recover import recover_mcap

        try:
            kept = recover_mcap(rec, {"failure": failure, "stop_reason": "crash"})
        except Exception as e:  # the recording is beyond repair; say so, keep going
            failure += f" The recording could not be recovered ({type(e).__name__}: {e})."
    if kept is not None and kept["chunks"] >= 0:
        failure += (
            f" The recording {rec} was recovered up to t = {kept['end_time']:g} s ({kept['messages']} "
            "messages; what had not been flushed to the file is lost)."
        )
    elif rec:
        failure += f" The recording is {rec}."
    if comp is not None and comp in set(info.get("isolated", [])):
        # its FMU ran in a worker of its own: the run process was ended from outside (a signal,
        # e.g. from that worker, or the kernel's OOM killer); isolating it again changes nothing
        failure += (
            f" Component '{comp}' is isolated (its FMU runs in a worker process of its own), so the "
            "run process was ended from outside it: by a signal (its worker can send one to its "
            "parent; --sandbox forbids that) or by the kernel (out of memory)."
        )
    elif comp is not None:
        failure += f" Isolate the component (--isolate {comp}) to keep the run and its recording whole."
    else:
        failure += (" Isolate the FMUs you suspect (--isolate COMP, or --sandbox COMP to confine them "
                    "too) to keep the run and its recording whole.")  # fmt: skip
    summary = info.get("summary")
    if summary:
        data = {
            "success": False,
            "stop_reason": "hang" if hung is not None else "crash",
            "sim_time_s": t - float(info.get("start_time", 0.0)),
            "steps": int(beacon.tick),
            "recording": rec,
            "failure": failure,
            "component": comp,
            "exit_status": code,
        }
        if kept is not None and kept["chunks"] >= 0:
            data["recovered"] = kept
        with contextlib.suppress(OSError):
            Path(summary).write_text(json.dumps(data, indent=2) + "\n")
    print(f"cosim: error: {failure}", file=sys.stderr)
    return 1
