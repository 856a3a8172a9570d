"""Route FMU log messages to :mod:`logging`, and keep the last few per instance.

FMI 1.0 and 2.0 loggers are variadic C functions, which ctypes cannot receive; fmpy
ships a small native proxy that formats the message first. FMI 3.0 passes a formatted
message directly.
"""

from __future__ import annotations

import logging
from collections import deque
from ctypes import c_char_p, c_int, c_void_p

__all__ = ["LOG_STATUS", "register", "unregister", "recent", "record"]

#: FMI status code -> name (the same codes in FMI 1.0, 2.0 and 3.0).
LOG_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_LEVEL = (logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL, logging.INFO)
_KEEP = 50

_recent: dict[str, deque[str]] = {}


def register(instance: str) -> deque[str]:
    """Start keeping the messages of ``instance``; return its message buffer."""
    buf: deque[str] = deque(maxlen=_KEEP)
    _recent[instance] = buf
    return buf


def unregister(instance: str) -> None:
    """Stop keeping messages of ``instance``."""
    _recent.pop(instance, None)


def recent(instance: str) -> list[str]:
    """Return the messages kept for ``instance``, oldest first."""
    return list(_recent.get(instance, ()))


def record(instance: str, status: int, category: str, message: str) -> None:
    """Log one FMU message and keep it for error reports."""
    name = LOG_STATUS[status] if 0 <= status < len(LOG_STATUS) else str(status)
    buf = _recent.get(instance)
    if buf is not None:
        buf.append(f"[{name}] {message}")
    level = _LEVEL[status] if 0 <= status < len(_LEVEL) else logging.ERROR
    logging.getLogger(f"cosim.fmu.{instance}").log(level, "[%s] %s", category or name, message)


def _dec(b: bytes | None) -> str:
    return b.decode("utf-8", "replace") if b else ""


def fmi12_logger(
    env: c_void_p, instance: bytes | None, status: int, category: bytes | None, message: bytes | None
) -> None:
    """Receive a message from fmpy's native logger proxy (FMI 1.0 and 2.0)."""
    try:
        record(_dec(instance), int(status), _dec(category), _dec(message))
    except Exception:  # a callback must never raise into C
        logging.getLogger(__name__).exception("failed to record an FMU log message")


def fmi3_logger_for(instance: str):  # type: ignore[no-untyped-def]
    """Return an FMI 3.0 log callback bound to ``instance``."""

    def cb(env: c_void_p, status: int, category: bytes | None, message: bytes | None) -> None:
        try:
            record(instance, int(status), _dec(category), _dec(message))
        except Exception:
            logging.getLogger(__name__).exception("failed to record an FMU log message")

    return cb


_ = (c_char_p, c_int)
