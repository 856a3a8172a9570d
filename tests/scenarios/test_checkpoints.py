"""Checkpoints of the mission: the grasp saved before, during and after its reach, gone on from
in new processes bit for bit; a supervised run killed with SIGKILL goes on from its rolling
checkpoint into one recording that is the uninterrupted run's.

One state is not bit for bit: the starfish lying in the basket. Bullet's snapshot holds no
contacts between multibodies (its tray, walls and lid and the starfish), so a restored world
finds them afresh and its solver starts from rest instead of warm: the starfish settles
within a millimetre of where it settles in the uninterrupted run (bounded below).
"""

import json
import os
import signal
import subprocess
import sys
import time
import zipfile

import pytest
from conftest import REPO

from cosim.cli.build import pack_scenario
from cosim.observers.compare import compare_recordings

#: hover, mid-reach, holding the starfish (lift)
TIMES = (55.0, 73.0, 80.0)
#: the arm stowing, the starfish in the basket under the closed lid
IN_BASKET = 95.0


@pytest.fixture(scope="module")
def grasp(tmp_path_factory, product_fmus):
    d = tmp_path_factory.mktemp("grasp_cp")
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, d / "grasp.ssp")
    out = d / "a.mcap"
    at = ",".join(f"{t:g}" for t in (*TIMES, IN_BASKET))
    _cosim("--quiet", "run", ssp, "--seed", "1", "-o", out, "--checkpoint-at", at)
    return ssp, out


def _cosim(*args, env=None, check=True):
    cmd = [sys.executable, "-m", "cosim", *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if check:
        assert proc.returncode == 0, proc.stderr[-2000:]
    return proc


@pytest.mark.parametrize("t", TIMES)
def test_the_grasp_goes_on_bit_for_bit_from_any_checkpoint(grasp, t, tmp_path):
    ssp, a = grasp
    cp = a.with_name(f"a.t{t:g}.checkpoint")
    out = tmp_path / "b.mcap"
    _cosim("--quiet", "run", ssp, "--from", cp, "-o", out)
    diffs = compare_recordings(a, out, since=t)
    assert len(diffs) > 10 and all(d.same for d in diffs), [d for d in diffs if not d.same]
    s = json.loads(out.with_name("b.summary.json").read_text())
    assert s["success"] and s["resumed_from"]["time_s"] == t


def test_from_the_basket_only_the_starfish_settles_a_little_differently(grasp, tmp_path):
    import numpy as np

    from cosim.observers.mcap import read_mcap

    ssp, a = grasp
    out = tmp_path / "b.mcap"
    _cosim("--quiet", "run", ssp, "--from", a.with_name(f"a.t{IN_BASKET:g}.checkpoint"), "-o", out)
    diffs = {d.topic: d for d in compare_recordings(a, out, since=IN_BASKET)}
    assert {t for t, d in diffs.items() if not d.same} <= {"/arm", "/camera", "/tf"}
    ra, rb = read_mcap(a).channels["arm"], read_mcap(out).channels["arm"]
    k = int(np.searchsorted(ra.time, IN_BASKET - 1e-9))
    for name in ("q[1]", "q[2]", "q[3]", "in_basket", "grasped"):  # the arm and the outcome: the same
        np.testing.assert_array_equal(np.asarray(ra.values[name])[k:], rb.values[name])
    for axis in "xyz":  # the starfish: within a millimetre
        gap = np.abs(np.asarray(ra.values[f"object.{axis}"])[k:] - np.asarray(rb.values[f"object.{axis}"]))
        assert gap.max() < 1e-3
    assert json.loads(out.with_name("b.summary.json").read_text())["success"]


def test_a_killed_run_goes_on_from_its_rolling_checkpoint_into_one_recording(grasp, tmp_path):
    ssp, a = grasp
    env = dict(os.environ)
    env.pop("COSIM_NO_SUPERVISE", None)  # supervised, as a user runs it
    out = tmp_path / "k.mcap"
    cp = tmp_path / "k.checkpoint"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim", "--quiet", "run", str(ssp), "--seed", "1", "-o", str(out),
         "--checkpoint-every", "10"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.monotonic() + 300
    t = 0.0
    while time.monotonic() < deadline and proc.poll() is None:  # the event: a checkpoint past 60 s
        time.sleep(0.05)
        try:
            t = json.loads(zipfile.ZipFile(cp).read("checkpoint.json"))["time"]
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            continue
        if t >= 60.0:
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait()
    assert proc.returncode == -signal.SIGKILL and t >= 60.0, "the run should have been killed mid-way"
    _cosim("--quiet", "run", ssp, "--from", cp, "-o", out, env=env)
    diffs = compare_recordings(a, out)  # the whole run, from 0
    assert len(diffs) > 10 and all(d.same for d in diffs), [d for d in diffs if not d.same]
    s = json.loads(out.with_name("k.summary.json").read_text())
    assert s["success"] and s["resumed_from"]["time_s"] >= 60.0
