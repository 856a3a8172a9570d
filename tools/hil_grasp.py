"""`make hil`: the grasp scenario with the thrusters slot on the (emulated) hardware, in real time.

Starts the emulated thruster controller board (``python tools/hil_board.py``) on a free
UDP port, runs ``cosim run scenarios/grasp.ssp --realtime 1 --replace
thrusters=build/fmus/hil_thrusters.fmu --allow-net thrusters=127.0.0.1:PORT`` against it
(the bridge sandboxed, as a replaced FMU is, its board the one endpoint it may reach; about
three minutes of wall time),
stops the board and prints the pacing: steps, overruns, worst lateness.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    board = subprocess.Popen(
        [sys.executable, str(REPO / "tools/hil_board.py"), "--port", str(port)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert board.stdout is not None
    print(board.stdout.readline().strip())
    out = REPO / "runs" / "grasp_hil" / "grasp_hil.mcap"
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        args = [
            sys.executable,
            "-m",
            "cosim.cli.main",
            "--quiet",
            "run",
            str(REPO / "scenarios" / "grasp.ssp"),
        ]
        args += ["--seed", "1", "--realtime", "1", "-o", str(out)]
        args += ["--replace", f"thrusters={REPO / 'build' / 'fmus' / 'hil_thrusters.fmu'}"]
        args += ["--param", f"thrusters.port={port}"]
        # the bridge is a replaced FMU, so sandboxed: it may reach its board, nothing else
        args += ["--allow-net", f"thrusters=127.0.0.1:{port}"]
        code = subprocess.call(args, cwd=REPO)
    finally:
        board.kill()
        board.wait()
    s = json.loads(out.with_name(out.stem + ".summary.json").read_text())
    rt = s.get("realtime", {})
    print(
        f"real time x{rt.get('factor')}: {rt.get('steps')} steps, {rt.get('overruns')} overruns "
        f"({100 * rt.get('overrun_fraction', 0):.2f} %), "
        f"worst lateness {1e3 * rt.get('worst_lateness_s', 0):.1f} ms; "
        f"mission success: {s['success']}"
    )
    return code


if __name__ == "__main__":
    sys.exit(main())
