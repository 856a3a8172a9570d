"""The emulated thruster controller board: ``python tools/hil_board.py --port N``.

Stands in for the real board on the other end of the ``hil_thrusters`` FMU's UDP link
(protocol: components/hil.py). It runs the rotor model of the ``thrusters`` FMU, so a run
with the thrusters slot on the emulated board behaves as the all-software one; it is
fail-safe like a real board (a stop request, or no setpoints for ``--watchdog`` seconds,
stops every thruster).
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from components.hil import REPLY, REQUEST, STOP
from components.hil import N as N_THRUSTERS

N = N_THRUSTERS


def serve(
    port: int,
    host: str = "127.0.0.1",
    delay: float = 0.0,
    ready: bool = True,
    watchdog: float = 0.5,
    answer: int | None = None,
) -> None:
    """Run the emulated thruster controller board until killed.

    Each request advances the rotor model of :class:`components.thrusters.Thrusters` by
    the request's ``dt`` with its setpoints, density and velocity, and answers with the
    thrust, rotor speeds and power (after ``delay`` seconds, to emulate processing time).
    A stop request, or no request for ``watchdog`` seconds, stops every thruster. With
    ``answer``, the board dies (the process ends without a word) once it has answered that
    many setpoint requests: a failure that happens at a known step, not at a wall-clock time.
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
    answered = 0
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
        answered += 1
        if answer is not None and answered >= answer:
            print(f"answered {answered} requests: the board dies (--answer)", flush=True)
            sock.close()
            return


def main(argv: list[str] | None = None) -> None:
    """``python tools/hil_board.py --port N``: the emulated board."""
    ap = argparse.ArgumentParser(description="Emulated thruster controller board (UDP).")
    ap.add_argument("--port", type=int, default=47110)
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--delay", type=float, default=0.0, help="processing time per request (s)")
    ap.add_argument("--watchdog", type=float, default=0.5, help="stop the thrusters after this silence (s)")
    ap.add_argument(
        "--answer", type=int, metavar="N", help="die after answering N setpoint requests (a board failure)"
    )
    a = ap.parse_args(argv)
    try:
        serve(a.port, a.host, a.delay, watchdog=a.watchdog, answer=a.answer)
    except KeyboardInterrupt:
        sys.exit(0)


if __name__ == "__main__":
    main()
