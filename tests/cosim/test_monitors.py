"""Run-time monitors: a signal leaving its declared range warns (once, counted) or stops the
run naming it, with the recording kept; ``--realtime`` paces the steps to the wall clock
and counts overruns."""

import json
import time

from cosim.cli.main import main
from cosim.observers.mcap import read_mcap


def test_out_of_range_warns_once_and_is_counted_in_the_summary(fmus, tmp_path, caplog):
    out = tmp_path / "r.mcap"
    assert (
        main(
            ["--quiet", "run", str(fmus["ranged"]), "--stop-time", "2", "--step-size", "0.1", "-o", str(out)]
        )
        == 0
    )
    s = json.loads((tmp_path / "r.summary.json").read_text())
    v = s["range_violations"]["ranged.y"]
    assert abs(v["first_time_s"] - 1.1) < 1e-9 and abs(v["first_value"] - 1.1) < 1e-9
    assert v["steps"] == 10  # 1.1 .. 2.0 s
    assert sum("outside its declared range" in r.getMessage() for r in caplog.records) == 1


def test_out_of_range_stops_the_run_when_asked_and_keeps_the_recording(fmus, tmp_path, capsys):
    out = tmp_path / "r.mcap"
    args = ["run", str(fmus["ranged"]), "--stop-time", "5", "--step-size", "0.1", "--range-policy", "stop"]
    code = main([*args, "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert "'ranged'" in err and "'y'" in err and "[0, 1]" in err and "t = 1.1 s" in err
    rec = read_mcap(out)
    assert abs(rec.channels["ranged"].time[-1] - 1.0) < 1e-9  # recorded up to the last good sample
    s = json.loads((tmp_path / "r.summary.json").read_text())
    assert s["success"] is False


def test_realtime_paces_to_the_wall_clock(fmus, tmp_path):
    out = tmp_path / "rt.mcap"
    t0 = time.perf_counter()
    args = ["--quiet", "run", str(fmus["integrator"]), "--stop-time", "1.5", "--step-size", "0.05"]
    assert main([*args, "--realtime", "-o", str(out)]) == 0
    wall = time.perf_counter() - t0
    s = json.loads((tmp_path / "rt.summary.json").read_text())
    assert wall >= 1.5 and s["wall_time_s"] >= 1.5
    rt = s["realtime"]
    assert rt["factor"] == 1.0 and rt["steps"] == 30
    # pacing is a lower bound on the wall time; how late a busy machine finishes a step is
    # not bounded here (the overrun count says it), so the bounds below are generous
    assert rt["overrun_fraction"] < 0.5
    fast = tmp_path / "f.mcap"
    assert main([*args, "--realtime", "10", "-o", str(fast)]) == 0
    # ten times faster: at least 0.15 s, and (far) below the 1.5 s that pacing at 1x takes
    assert 0.149 < json.loads((tmp_path / "f.summary.json").read_text())["wall_time_s"] < 1.5


def test_the_kernels_look_after_a_step_flags_exactly_what_the_python_checks_find():
    """cosim_scan (cosim/native/kernel.c) against numpy: a NaN or an infinity anywhere (when
    checked), or a monitored value outside its range (a NaN is in none), and nothing else."""
    import numpy as np
    import pytest

    from cosim.native import load_kernel

    k = load_kernel()
    if k is None:
        pytest.skip("no native kernel")
    rng = np.random.default_rng(5)
    flagged = 0
    for trial in range(2000):
        r = rng.normal(0.0, 1.0, int(rng.integers(1, 60)))
        if trial % 5 == 0:
            r[rng.integers(len(r))] = rng.choice([np.nan, np.inf, -np.inf])
        m = int(rng.integers(0, len(r) + 1))
        idx = rng.choice(len(r), m, replace=False).astype(np.int64)
        lo, hi = rng.uniform(-3.5, -1.0, m), rng.uniform(1.0, 3.5, m)
        check = bool(trial % 3)
        x = r[idx]
        expected = (check and not np.isfinite(r).all()) or bool(((x < lo) | (x > hi)).any())
        got = k.cosim_scan(
            r.ctypes.data, len(r) if check else 0, idx.ctypes.data, lo.ctypes.data, hi.ctypes.data, m
        )
        assert bool(got) == expected, trial
        flagged += expected
    assert 300 < flagged < 1700  # both answers were put to the test
