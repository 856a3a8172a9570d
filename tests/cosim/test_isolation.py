"""Fault containment: an FMU that fails, outputs NaN, segfaults, aborts, exits or hangs.

A three-FMU chain (linear -> faulty -> linear) whose middle FMU misbehaves inside its step
from t = 1 s, run by the `cosim` command as a user would (a subprocess, supervised), with
the faulty FMU isolated in a worker process and without isolation.
"""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.execution import Execution, RunOptions
from cosim.observers import MemoryRecorder, read_mcap

MODES = {1: "error", 2: "nan", 3: "segfault", 4: "abort", 5: "exit", 6: "hang"}


@pytest.fixture(scope="module")
def chain(tmp_path_factory, fmus, cfmu):
    d = tmp_path_factory.mktemp("chain")
    ssd = ssd_text(
        "chain",
        [Comp("src", "linear"), Comp("bad", "faulty"), Comp("dst", "linear")],
        [connection_xml("src.y", "bad.u"), connection_xml("bad.y", "dst.u")],
        stop=2.0,
        master='baseStepSize="0.1"',
    )
    return make_ssp(d / "chain", ssd, {"linear": fmus["linear"], "faulty": cfmu("faulty", 2)})


def cosim_cli(*argv, timeout=120):
    env = dict(os.environ)
    env.pop("COSIM_NO_SUPERVISE", None)  # as a user runs it: supervised
    return subprocess.run(
        [sys.executable, "-m", "cosim.cli.main", *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


@pytest.mark.parametrize("isolated", [True, False], ids=["isolated", "in-process"])
@pytest.mark.parametrize("mode", sorted(MODES), ids=list(MODES.values()))
def test_a_faulty_fmu_never_takes_the_run_or_its_recording(chain, tmp_path, mode, isolated):
    out = tmp_path / "run.mcap"
    argv = ["run", chain, "--param", f"bad.mode={mode}", "--step-timeout", "2", "-o", out]
    if isolated:
        argv += ["--isolate", "bad"]
    p = cosim_cli(*argv)
    assert p.returncode == 1, p.stderr
    assert "bad" in p.stderr and "error" in p.stderr
    summary = json.loads(out.with_name("run.summary.json").read_text())
    assert summary["success"] is False and summary["failure"]
    assert summary["component"] == "bad"
    with open(out, "rb") as f:  # valid MCAP: summary and footer present
        reader = make_reader(f)
        assert reader.get_summary() is not None
        n = sum(1 for _ in reader.iter_messages())
    assert n > 0
    rec = read_mcap(out)
    t = rec.channels["src"].time
    if isolated or mode in (1, 2):
        # every finished step is in the recording: the failing step began at t = 1 s
        expected_end = 0.9 if mode == 2 else 1.0  # NaN: the step to 1.0 produced it; 0.9 is the last good one
        assert t[-1] == pytest.approx(expected_end)
        assert np.allclose(np.diff(t), 0.1)
    if mode in (3, 4, 5, 6):
        words = {3: "SIGSEGV", 4: "SIGABRT", 5: "exit", 6: "timeout" if isolated else "no progress"}
        assert words[mode] in p.stderr


def test_an_isolated_fmu_gives_the_same_bits(chain):
    s = cosim.load(chain)
    runs = []
    for iso in ((), ("bad",)):
        mem = MemoryRecorder()
        with Execution(s, RunOptions(isolate=iso, params={"src.b": 0.25}), [mem]) as ex:
            ex.run()
        runs.append(mem.arrays())
    for k in runs[0]:
        assert np.array_equal(runs[0][k], runs[1][k]), k


def test_isolated_model_exchange_fmu(cfmu):
    s = cosim.load(cfmu("bouncing_ball", 3, cs=False))
    mem = MemoryRecorder()
    with Execution(s, RunOptions(isolate="all", params={"tolerance": 1e-9}), [mem]) as ex:
        res = ex.run()
    a = mem.arrays()
    ref = cosim.simulate(s, params={"tolerance": 1e-9})
    assert res.success and np.array_equal(a["bouncing_ball.h"], ref["bouncing_ball.h"])


def test_validate_replace_survives_a_binary_that_crashes(chain, cfmu, capsys, tmp_path):
    from cosim.cli.main import main

    broken = cfmu("faulty", 2, define={"CRASH_ON_INSTANTIATE": "1"})
    code = main(["validate", str(chain), "--replace", f"bad={broken}", "--format", "json"])
    assert code == 1
    report = json.loads(capsys.readouterr().out)
    probs = [p for p in report["problems"] if p["code"] == "instantiation"]
    assert probs and "SIGSEGV" in probs[0]["message"]
    ok = cfmu("faulty", 2)
    assert main(["validate", str(chain), "--replace", f"bad={ok}"]) == 0


def test_replaced_fmus_are_isolated_by_default(chain, cfmu, tmp_path):
    out = tmp_path / "r.mcap"
    bad = cfmu("faulty", 2)
    p = cosim_cli("run", chain, "--replace", f"bad={bad}", "--param", "bad.mode=3", "-o", out)
    assert p.returncode == 1
    assert "its FMU died during fmi2DoStep" in p.stderr  # the worker's crash, reported by the master
    assert read_mcap(out).channels["src"].time[-1] == pytest.approx(1.0)


def test_no_orphans_when_cosim_is_killed(chain, tmp_path):
    env = dict(os.environ)
    env.pop("COSIM_NO_SUPERVISE", None)
    argv = ["run", str(chain), "--param", "bad.mode=6", "--isolate", "bad", "-o", str(tmp_path / "o.mcap")]
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim.cli.main", *argv],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    # wait for the event, not for a time: the worker process exists (started, then hanging in
    # its step); a slow machine takes longer to get there
    deadline = time.monotonic() + 120
    workers = []
    while time.monotonic() < deadline and not any(_is_worker(p) for p in workers):
        time.sleep(0.1)
        workers = _children(proc.pid)
    assert any(_is_worker(p) for p in workers), "the run should have a simulating child and a worker"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.2)
    assert not any(_alive(p) for p in workers)


def _children(pid):
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    stat = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == pid:
                out.append(int(d))
                out += _children(int(d))
    return out


def _is_worker(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return b"cosim.fmi.worker" in f.read()
    except OSError:
        return False


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return stat[0] != "Z"
