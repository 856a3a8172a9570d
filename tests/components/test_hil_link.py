"""The hardware-in-the-loop link for the thrusters: the emulated board answers with the
rotor model's numbers; silence gives stale steps, then a failure naming the board."""

import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO
from support import free_port

from components.hil import BoardClient, BoardTimeout
from components.thrusters import Thrusters


@pytest.fixture
def board():
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, str(REPO / "tools/hil_board.py"), "--port", str(port)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert "listening" in proc.stdout.readline()
    yield port, proc
    proc.kill()
    proc.wait()


def test_the_board_answers_with_the_rotor_model(board):
    port, _ = board
    c = BoardClient(port=port, timeout=1.0)
    ref = Thrusters()
    sp = [40.0, -30.0, 10.0, 0.0, 5.0, -5.0, 60.0, -60.0]
    nu = [0.2, 0.0, 0.1, 0.0, 0.0, 0.01]
    try:
        for k in range(20):
            c.exchange(0.1 * k, 0.1, sp, 1040.0, nu)
            out = ref.step(np.array(sp), 1040.0, np.array(nu), 0.1)
            assert not c.stale
            np.testing.assert_array_equal(c.thrust, out["thrust"])  # bit for bit, through UDP
            np.testing.assert_array_equal(c.speed, out["n"])
        assert 0 < c.rtt < 0.1 and c.misses == 0
    finally:
        c.close()


def test_silence_is_stale_then_a_failure_naming_the_board():
    port = free_port()  # nobody listens
    c = BoardClient(port=port, timeout=0.02, fail_after=0.2)
    try:
        c.exchange(0.0, 0.1, [1.0] * 8, 1025.0, [0.0] * 6)
        assert c.stale and c.misses == 1 and c.thrust == [0.0] * 8  # last values kept
        tries = 0
        with pytest.raises(BoardTimeout, match=f"127.0.0.1:{port} stopped answering"):
            for k in range(100):
                tries += 1
                c.exchange(0.1 * k, 0.1, [1.0] * 8, 1025.0, [0.0] * 6)
        # 0.2 s of silence is at most 10 waits of 0.02 s (fewer when the machine is slow)
        assert tries <= 11
    finally:
        c.close()


def test_close_stops_the_board_and_the_board_fails_safe_on_silence(board):
    port, proc = board
    c = BoardClient(port=port, timeout=1.0)
    sp = [80.0] * 8
    for k in range(10):
        c.exchange(0.1 * k, 0.1, sp, 1040.0, [0.0] * 6)
    spinning = max(abs(x) for x in c.speed)
    assert spinning > 0
    c.close()  # the run ends: the board is told to stop
    assert "stop requested: thrusters stopped" in proc.stdout.readline()
    # a new client that then falls silent: the board's own watchdog stops the rotors
    c2 = BoardClient(port=port, timeout=1.0)
    c2.exchange(0.0, 0.1, sp, 1040.0, [0.0] * 6)
    assert max(abs(x) for x in c2.speed) < spinning  # fresh rotors after the stop
    c2.sock.close()  # gone without a stop: the master died
    assert "thrusters stopped (watchdog)" in proc.stdout.readline()
