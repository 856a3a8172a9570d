"""Hardware in the loop for the thrusters slot: the UDP protocol, bridge and board emulator.

The bridge's client side and the emulated thruster controller board live here.

The co-simulation's ``hil_thrusters`` FMU sends each step's setpoints to a board over UDP
and takes the board's measured thrust back; the board here is an emulator process
(``python -m components.hil --port N``) running the same rotor model as the ``thrusters``
FMU, so a run with one slot on the "hardware" behaves as the all-software one.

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

import argparse
import socket
import struct
import sys
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["REQUEST", "REPLY", "BoardClient", "BoardTimeout", "serve"]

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
                "`python -m components.hil`) is running and reachable."
            )


def serve(
    port: int, host: str = "127.0.0.1", delay: float = 0.0, ready: bool = True, watchdog: float = 0.5
) -> None:
    """Run the emulated thruster controller board until killed.

    Each request advances the rotor model of :class:`components.thrusters.Thrusters` by
    the request's ``dt`` with its setpoints, density and velocity, and answers with the
    thrust, rotor speeds and power (after ``delay`` seconds, to emulate processing time).
    A stop request, or no request for ``watchdog`` seconds, stops every thruster.
    """
    from components.thrusters import Thrusters

    model = Thrusters()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((host, port))
    sock.settimeout(watchdog)
    if ready:
        print(f"thruster board emulator listening on {host}:{sock.getsockname()[1]}", flush=True)
    last_t = None
    running = False
    while True:
        try:
            data, addr = sock.recvfrom(REQUEST.size + 16)
        except TimeoutError:
            if running:  # the master went silent: fail safe
                model = Thrusters()
                running = False
                print(f"no setpoints for {watchdog:g} s: thrusters stopped (watchdog)", flush=True)
            continue
        if len(data) == STOP.size:
            magic, seq = STOP.unpack(data)
            if magic == b"CSS1":
                model = Thrusters()
                running = False
                last_t = None
                sock.sendto(STOP.pack(b"CSA1", seq), addr)
                print("stop requested: thrusters stopped", flush=True)
            continue
        if len(data) != REQUEST.size:
            continue
        running = True
        magic, seq, t, dt, *rest = REQUEST.unpack(data)
        if magic != b"CSM1":
            continue
        sp, rho, nu = np.array(rest[:N]), rest[N], np.array(rest[N + 1 :])
        if last_t is not None and t < last_t:  # a new run from its start: fresh rotors
            model = Thrusters()
        last_t = t
        out = model.step(sp, rho, nu, dt)
        if delay > 0:
            time.sleep(delay)
        reply = REPLY.pack(
            b"CSR1", seq, t, *out["thrust"].tolist(), *out["n"].tolist(), float(out["power"].sum())
        )
        sock.sendto(reply, addr)


def main(argv: list[str] | None = None) -> None:
    """``python -m components.hil --port N``: the emulated board."""
    ap = argparse.ArgumentParser(description="Emulated thruster controller board (UDP).")
    ap.add_argument("--port", type=int, default=47110)
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--delay", type=float, default=0.0, help="processing time per request (s)")
    a = ap.parse_args(argv)
    try:
        serve(a.port, a.host, a.delay)
    except KeyboardInterrupt:
        sys.exit(0)


if __name__ == "__main__":
    main()
