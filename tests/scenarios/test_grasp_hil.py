"""The grasp scenario with the thrusters slot on the "hardware": the HIL bridge FMU talks
UDP to the emulated thruster board, paced to the wall clock (issue 8). Killing the board
mid-run stops the run with a message naming it, and the recording stays readable."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO
from support import free_port

from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.observers.mcap import read_mcap


@pytest.fixture(scope="module")
def grasp_ssp(tmp_path_factory, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    return pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path_factory.mktemp("hil") / "grasp.ssp")


def start_board(port, *extra):
    proc = subprocess.Popen(
        [sys.executable, str(REPO / "tools/hil_board.py"), "--port", str(port), *extra],
        cwd=REPO,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert "listening" in proc.stdout.readline()
    return proc


def hil_args(ssp, product_fmus, port, out, stop):
    return [
        "--quiet", "run", str(ssp), "--seed", "1", "-o", str(out), "--stop-time", str(stop),
        "--replace", f"thrusters={product_fmus['hil_thrusters']}", "--param", f"thrusters.port={port}",
        "--allow-net", f"thrusters=127.0.0.1:{port}",  # the bridge is sandboxed (replaced); its board allowed
    ]  # fmt: skip


def test_the_grasp_runs_in_real_time_with_the_thrusters_on_the_board(grasp_ssp, product_fmus, tmp_path):
    port = free_port()
    board = start_board(port)
    try:
        out = tmp_path / "hil.mcap"
        assert main([*hil_args(grasp_ssp, product_fmus, port, out, 30.0), "--realtime", "1"]) == 0
    finally:
        board.kill()
        board.wait()
    s = json.loads((tmp_path / "hil.summary.json").read_text())
    rt = s["realtime"]
    # pacing, not speed: the run cannot end before the wall clock reaches 30 s; the upper
    # bounds are generous because a busy machine may finish a step past its deadline
    # (an overrun) and the whole run late (this machine takes about 0.2 s for the 30 s)
    assert rt["steps"] == 300 and rt["overrun_fraction"] < 0.25, rt
    assert 29.9 < s["wall_time_s"] < 60.0
    th = read_mcap(out).channels["thrusters"]
    # a reply later than the bridge's timeout (50 ms) is a miss: on an idle machine none, on a
    # loaded one the odd step (the board is a process competing for the cores); a tenth of
    # the steps missed would mean the link, not the load
    stale = np.asarray(th.values["stale"][1:], dtype=bool)
    assert stale.mean() < 0.1 and th.values["misses"][-1] < 30, (stale.sum(), th.values["misses"][-1])
    assert max(abs(x) for x in th.values["thrust[3]"]) > 0.1  # the board delivered thrust
    box = s["sandbox"]["thrusters"]
    assert box["allow_net"] == [f"127.0.0.1:{port}"] and box["denied"] == {}, box


def test_a_board_that_dies_mid_run_stops_it_with_a_clear_message(grasp_ssp, product_fmus, tmp_path, capsys):
    port = free_port()
    # the board answers the first 40 setpoints (4 s of the run at 10 Hz), then dies: an event
    # at a known step, whatever the machine's speed
    board = start_board(port, "--answer", "40")
    out = tmp_path / "dead.mcap"
    code = main(hil_args(grasp_ssp, product_fmus, port, out, 60.0))
    board.wait()
    err = capsys.readouterr().err
    assert code == 1
    assert f"127.0.0.1:{port} stopped answering" in err and "'thrusters'" in err
    rec = read_mcap(out)  # the recording is complete up to the failure
    t_end = rec.channels["thrusters"].time[-1]
    # 4 s answered; then the bridge gives up after fail_after = 1 s of silence, which its
    # 50 ms waits for a reply fill in at most 20 steps (fewer on a slow machine)
    assert 4.0 <= t_end <= 6.2
    assert bool(rec.channels["thrusters"].values["stale"][-1])
    s = json.loads((tmp_path / "dead.summary.json").read_text())
    assert s["success"] is False and "stopped answering" in s["failure"]["reason"]
