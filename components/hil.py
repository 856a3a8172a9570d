"""Hardware in the loop for the thrusters slot: the UDP protocol and the bridge's client side.

The co-simulation's ``hil_thrusters`` FMU sends each step's setpoints to a board over UDP
and takes the board's measured thrust back. Without the board, its emulator
(``python tools/hil_board.py --port N``, running the same rotor model as the ``thrusters``
FMU) stands in, so a run with one slot on the "hardware" behaves as the all-software one.

Protocol (little endian, one datagram each way per step):

- request  ``CSM1`` u32 seq, f64 t, f64 dt, 8 x f64 thrust setpoint (N), f64 rho (kg/m3),
  6 x f64 body velocity (m/s, rad/s)
- reply    ``CSR1`` u32 seq, f64 t, 8 x f64 thrust (N), 8 x f64 rotor speed (rev/s), f64 power (W)
- stop     ``CSS1`` u32 seq: the run is over (or stopped by a fault): the board brings every
  thruster to zero and answers ``CSA1`` u32 seq

The board is fail-safe on its own side too: with no request for ``watchdog`` seconds (the
master died, the link broke) it stops the thrusters, as a real controller board must.

A reply carries the request's sequence number; late replies to older requests are
dropped. No reply within ``timeout`` leaves the last values in place and raises the stale
flag; none for ``fail_after`` seconds of wall time is a failure naming the board.
"""

from __future__ import annotations

import socket
import struct
import time
from dataclasses import dataclass, field

__all__ = ["REQUEST", "REPLY", "STOP", "BoardClient", "BoardTimeout"]

REQUEST = struct.Struct("<4sIdd8dd6d")
REPLY = struct.Struct("<4sId8d8dd")
STOP = struct.Struct("<4sI")
N = 8


class BoardTimeout(RuntimeError):
    """The board has not answered for longer than ``fail_after``."""


@dataclass
class BoardClient:
    """The bridge's side: one request and (at most) one reply per co-simulation step."""

    host: str = "127.0.0.1"
    port: int = 47110
    timeout: float = 0.05
    fail_after: float = 1.0
    thrust: list[float] = field(default_factory=lambda: [0.0] * N)
    speed: list[float] = field(default_factory=lambda: [0.0] * N)
    power: float = 0.0
    stale: bool = True
    misses: int = 0
    rtt: float = 0.0

    def __post_init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(True)
        self.seq = 0
        self.last_ok = time.monotonic()

    def close(self) -> None:
        """Tell the board to stop the thrusters (a few tries, answered or not), then close."""
        try:
            for _ in range(3):
                self.seq = (self.seq + 1) & 0xFFFFFFFF
                self.sock.sendto(STOP.pack(b"CSS1", self.seq), (self.host, self.port))
                self.sock.settimeout(0.05)
                try:
                    data = self.sock.recv(REPLY.size + 16)
                except (TimeoutError, ConnectionRefusedError):
                    continue
                if len(data) == STOP.size and STOP.unpack(data) == (b"CSA1", self.seq):
                    break
        except OSError:
            pass
        finally:
            self.sock.close()

    def exchange(self, t: float, dt: float, setpoints: list[float], rho: float, nu: list[float]) -> None:
        """Send this step's request and wait up to ``timeout`` for its reply."""
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        t0 = time.monotonic()
        self.sock.sendto(REQUEST.pack(b"CSM1", self.seq, t, dt, *setpoints, rho, *nu), (self.host, self.port))
        deadline = t0 + self.timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            self.sock.settimeout(left)
            try:
                data = self.sock.recv(REPLY.size + 16)
            except TimeoutError:
                break
            except ConnectionRefusedError:  # loopback: nobody listens (the board is gone)
                break
            if len(data) != REPLY.size:
                continue
            magic, seq, _t, *rest = REPLY.unpack(data)
            if magic != b"CSR1" or seq != self.seq:
                continue  # a late answer to an older request
            self.thrust, self.speed, self.power = list(rest[:N]), list(rest[N : 2 * N]), rest[2 * N]
            self.stale = False
            self.rtt = time.monotonic() - t0
            self.last_ok = time.monotonic()
            return
        self.stale = True
        self.misses += 1
        silent = time.monotonic() - self.last_ok
        if silent > self.fail_after:
            raise BoardTimeout(
                f"the thruster board at {self.host}:{self.port} stopped answering: no reply for "
                f"{silent:.2f} s (fail_after = {self.fail_after:g} s) at t = {t + dt:g} s, after "
                f"{self.misses} missed steps. Check that the board (or its emulator, "
                "`python tools/hil_board.py`) is running and reachable."
            )
