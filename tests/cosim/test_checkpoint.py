"""Checkpoints of the engine: save a run, go on from it in this or another process, branch it.

The system: a bouncing ball (C, FMI 2.0, events), a Van der Pol oscillator (C, FMI 3.0), an
integrator of the oscillator (Python) and a linear gain of the ball's height (C), with
seeded noise injected on the gain's output; multi-rate (0.05 s and 0.1 s).
"""

import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.checkpoint import read_checkpoint
from cosim.errors import CosimError
from cosim.observers.compare import compare_recordings

T = 2.5  # the checkpoint's time
#: a slower gravity, so that the ball still bounces after T
PARAMS = {"lin.k": 2.0, "ball.g": -2.0}
FAULTS = {"events": [{"time": 1.0, "model": "lin", "variable": "y", "action": "noise", "value": 0.05}]}


def _system(d, fmus, cfmu, name="sys", osc=None, state=True):
    ssd = ssd_text(
        name,
        [
            Comp("ball", "ball", step=0.05),
            Comp("osc", "osc", step=0.1),
            Comp("int", "integrator", step=0.1),
            Comp("lin", "linear", step=0.05),
        ],
        [connection_xml("osc.x0", "int.u"), connection_xml("ball.h", "lin.u")],
        stop=6.0,
        master='baseStepSize="0.05"',
    )
    files = {
        "ball": cfmu("bouncing_ball", 2, me=False, state=state),
        "osc": osc or cfmu("vanderpol", 3, me=False),
        "integrator": fmus["integrator"],
        "linear": fmus["linear"],
    }
    return make_ssp(d / name, ssd, files)


@pytest.fixture(scope="module")
def system(tmp_path_factory, fmus, cfmu):
    d = tmp_path_factory.mktemp("cp")
    (d / "faults.json").write_text(json.dumps(FAULTS))
    return _system(d, fmus, cfmu), d / "faults.json"


@pytest.fixture(scope="module")
def trunk(system, tmp_path_factory):
    """The uninterrupted run, with a checkpoint at T."""
    ssp, faults = system
    d = tmp_path_factory.mktemp("trunk")
    res = cosim.simulate(
        ssp, seed=3, faults=[faults], params=PARAMS, output=d / "a.mcap", checkpoint_at=[T],
        checkpoint_dir=d,
    )  # fmt: skip
    return res, d / "a.mcap", d / f"sys.t{T:g}.checkpoint"


def _after(res, t):
    """Every recorded array from time t on, by name."""
    out = {}
    for name, arr in res.arrays.items():
        comp = name.split(".")[0]
        time = res.arrays[f"{comp}.time"]
        out[name] = np.asarray(arr)[time >= t - 1e-9]
    return out


def test_going_on_from_a_checkpoint_is_bit_for_bit_the_uninterrupted_run(system, trunk, tmp_path):
    ssp, _ = system
    res, mcap, cp = trunk
    assert cp.exists() and res.result.success
    branch = cosim.simulate(ssp, start_from=cp, output=tmp_path / "b.mcap")
    a, b = _after(res, T), _after(branch, T)
    assert set(a) == set(b)
    for name in a:
        assert a[name].tobytes() == b[name].tobytes(), name
    assert branch.result.end_time == pytest.approx(6.0)
    # the recordings too, channel by channel (faults included), from T on
    assert all(d.same for d in compare_recordings(mcap, tmp_path / "b.mcap", since=T))


def test_a_new_process_goes_on_from_the_file(system, trunk, tmp_path):
    ssp, _ = system
    _, mcap, cp = trunk
    out = tmp_path / "c.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "--quiet", "run", str(ssp), "--from", str(cp), "-o", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    diffs = compare_recordings(mcap, out, since=T)
    assert diffs and all(d.same for d in diffs), [d for d in diffs if not d.same]
    summary = json.loads(out.with_name("c.summary.json").read_text())
    assert summary["resumed_from"]["time_s"] == pytest.approx(T)


def test_the_file_is_versioned_and_names_the_system(trunk, tmp_path):
    _, _, cp = trunk
    c = read_checkpoint(cp)
    m = c.manifest
    assert m["format"] == "cosim-checkpoint" and m["version"] == 1 and m["tick"] == round(T / 0.05)
    assert set(m["system"]["components"]) == {"ball", "osc", "int", "lin"}
    assert all(len(x["sha256"]) == 64 for x in m["system"]["components"].values())
    assert m["run"]["seed"] == 3 and m["run"]["params"] == PARAMS
    assert set(c.fmu_states) == {"ball", "osc", "int", "lin"} and c.faults
    bad = tmp_path / "v99.checkpoint"
    with zipfile.ZipFile(cp) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == "checkpoint.json":
                data = json.dumps({**json.loads(data), "version": 99}).encode()
            zout.writestr(item, data)
    with pytest.raises(CosimError, match="version 99 of the format"):
        read_checkpoint(bad)


def test_a_branch_may_change_a_tunable_parameter_and_not_a_fixed_one(system, trunk, tmp_path):
    ssp, _ = system
    res, _, cp = trunk
    branch = cosim.simulate(ssp, start_from=cp, params={"ball.e": 0.3})  # tunable: the restitution
    h0, h1 = _after(res, T)["ball.h"], _after(branch, T)["ball.h"]
    assert h0[0] == h1[0]  # the same state at the checkpoint
    assert not np.array_equal(h0, h1)  # and another bounce after it
    with pytest.raises(CosimError, match=r"cannot change a fixed parameter: ball\.g"):
        cosim.simulate(ssp, start_from=cp, params={"ball.g": -3.0})
    # a fixed parameter given its checkpoint value is no change
    cosim.simulate(ssp, start_from=cp, params={"ball.g": -2.0, "lin.k": 2.0}, stop_time=T + 0.1)


def test_a_new_seed_gives_new_noise_from_the_checkpoint_on(system, trunk):
    ssp, _ = system
    res, _, cp = trunk
    other = cosim.simulate(ssp, start_from=cp, seed=4)
    y0, y1 = _after(res, T)["lin.y"], _after(other, T)["lin.y"]
    assert y0[0] == y1[0] and not np.array_equal(y0[2:], y1[2:])  # the fault's noise, drawn anew
    np.testing.assert_array_equal(_after(res, T)["osc.x0"], _after(other, T)["osc.x0"])  # no noise there


def test_a_checkpoint_of_another_system_is_refused_naming_what_differs(system, trunk, fmus, cfmu, tmp_path):
    _, _, cp = trunk
    other = _system(tmp_path, fmus, cfmu, osc=cfmu("vanderpol", 2, me=False))  # another osc FMU
    with pytest.raises(CosimError, match=r"component 'osc' is another FMU"):
        cosim.simulate(other, start_from=cp)


def test_an_fmu_without_state_support_is_named_before_anything_runs(fmus, cfmu, tmp_path):
    ssp = _system(tmp_path, fmus, cfmu, name="nostate", state=False)
    out = tmp_path / "x.mcap"
    with pytest.raises(CosimError, match=r"'ball' \(ball\.fmu\): its modelDescription does not declare"):
        cosim.simulate(ssp, checkpoint_at=[1.0], output=out)
    assert not out.exists()  # nothing ran


def test_isolated_fmus_checkpoint_through_their_worker(system, trunk, tmp_path):
    ssp, faults = system
    res, _, _ = trunk
    iso = cosim.simulate(
        ssp, seed=3, faults=[faults], params=PARAMS, isolate=["ball", "int"], checkpoint_at=[T],
        checkpoint_dir=tmp_path,
    )  # fmt: skip
    go_on = cosim.simulate(ssp, start_from=tmp_path / f"sys.t{T:g}.checkpoint", isolate="all")
    a, b = _after(res, T), _after(go_on, T)
    for name in a:
        assert a[name].tobytes() == b[name].tobytes(), name
    assert iso.result.success


def test_model_exchange_fmus_go_on_to_the_integrators_tolerance(fmus, cfmu, tmp_path):
    """cosim integrates a model-exchange FMU with CVODE, whose history restarts at a restore."""
    ssd = ssd_text("me", [Comp("osc", "osc", step=0.1)], [], stop=10.0, master='baseStepSize="0.1"')
    ssp = make_ssp(tmp_path / "me", ssd, {"osc": cfmu("vanderpol", 2, cs=False)})
    a = cosim.simulate(ssp, checkpoint_at=[4.0], checkpoint_dir=tmp_path)
    b = cosim.simulate(ssp, start_from=tmp_path / "me.t4.checkpoint")
    x_a, x_b = _after(a, 4.0)["osc.x0"], _after(b, 4.0)["osc.x0"]
    assert x_a[0] == x_b[0]
    np.testing.assert_allclose(x_b, x_a, rtol=0, atol=1e-4)
