"""The native loop over runs of base steps (cosim/native_loop.py, cosim_run in kernel.c).

Each run here goes through ``cosim run`` twice: as it comes (the runs of steps in C, which
must happen: counted), and with the native kernel off (Python's loop, step by step, which
the kernel's steps are tested equal to in test_master). The recordings must hold the same
messages, and the runs end the same way: at the stop time, at a stop condition, where an
FMU terminates, at a failed step, with the range monitor counting its violations, and with
checkpoints taken on the way (bit for bit the same files).
"""

import json
import zipfile

import pytest

import cosim.native
import cosim.native_loop
from cosim.cli.main import main
from cosim.observers.compare import compare_recordings


def _run(tmp_path, name, native, monkeypatch, args):
    runs = []
    real = cosim.native_loop.NativeLoop.run

    def counted(self, tick, n):
        done, why = real(self, tick, n)
        runs.append((tick, done, why))
        return done, why

    monkeypatch.setattr(cosim.native, "_KERNEL", None if native else False)
    monkeypatch.setattr(cosim.native_loop.NativeLoop, "run", counted)
    out = tmp_path / f"{name}_{'c' if native else 'py'}" / "r.mcap"
    code = main(["--quiet", "run", *args, "-o", str(out)])
    summary = json.loads(out.with_name("r.summary.json").read_text())
    return code, out, summary, runs


STOP = ["--stop-time", "30"]
CASES = {
    # (the FMU, its arguments, how the run ends)
    "to_the_stop_time": ("counter", [*STOP, "--step-size", "0.1"], "stop time"),
    "stop_when": (
        "counter",
        [*STOP, "--param", "counter.n_done=173", "--stop-when", "counter.done"],
        "stop-when",
    ),
    "terminated": ("linear3", [*STOP, "--param", "linear3.terminate_at=17.35"], "terminated by"),
    "ranges": ("ranged", ["--stop-time", "20", "--step-size", "0.1"], "stop time"),
    "checkpoints": ("counter", [*STOP, "--checkpoint-at", "7.4,0.1,19.95,7.3"], "stop time"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_runs_of_steps_in_c_record_what_the_python_loop_records(case, fmus, tmp_path, monkeypatch):
    fmu, args, ending = CASES[case]
    args = [str(fmus[fmu]), *args]
    if case == "checkpoints":
        args += ["--checkpoint-dir", str(tmp_path / "ck_{}")]
    c_args = [a.replace("{}", "c") for a in args]
    py_args = [a.replace("{}", "py") for a in args]
    code_c, out_c, s_c, runs = _run(tmp_path, case, True, monkeypatch, c_args)
    code_py, out_py, s_py, none = _run(tmp_path, case, False, monkeypatch, py_args)
    assert none == [] and len(runs) > 3  # the kernel's loop ran (in several runs), Python's did not
    assert sum(done for _, done, _ in runs) > 0.8 * s_c["steps"]
    assert code_c == code_py
    assert s_c["stop_reason"].startswith(ending) and s_c["stop_reason"] == s_py["stop_reason"]
    for k in ("steps", "sim_time_s", "range_violations"):
        assert s_c[k] == s_py[k], k
    diffs = compare_recordings(out_c, out_py)
    assert diffs and all(d.same for d in diffs), [d for d in diffs if not d.same]
    if case == "ranges":
        v = s_c["range_violations"]["ranged.y"]
        assert v["steps"] == 190  # 1.1 .. 20 s: every step out of range, each counted in Python
    if case == "checkpoints":
        made = sorted(p.name for p in (tmp_path / "ck_c").iterdir())
        assert len(made) == 4 and made == sorted(p.name for p in (tmp_path / "ck_py").iterdir())
        for name in made:  # the same state in every member (the recording's path aside)
            with (
                zipfile.ZipFile(tmp_path / "ck_c" / name) as a,
                zipfile.ZipFile(tmp_path / "ck_py" / name) as b,
            ):
                assert a.namelist() == b.namelist()
                for member in a.namelist():
                    x, y = a.read(member), b.read(member)
                    if member == "checkpoint.json":
                        x, y = json.loads(x), json.loads(y)
                        assert x.pop("recording")["path"] != y.pop("recording")["path"]
                    assert x == y, (name, member)


def test_a_step_that_fails_in_a_run_of_steps_is_reported_as_in_python(fmus, tmp_path, monkeypatch):
    args = [str(fmus["raiser"]), "--stop-time", "30", "--param", "raiser.fail_at=12.35"]
    code_c, out_c, s_c, runs = _run(tmp_path, "fails", True, monkeypatch, args)
    code_py, out_py, s_py, _ = _run(tmp_path, "fails", False, monkeypatch, args)
    assert runs and runs[-1][2] == cosim.native_loop.RUN_FAILED
    assert code_c == code_py != 0
    assert s_c["failure"] == s_py["failure"] and "12.3" in json.dumps(s_c["failure"])
    assert all(d.same for d in compare_recordings(out_c, out_py))


def test_a_run_without_observers_goes_in_bounded_runs_of_steps(fmus, monkeypatch):
    """With nothing to record, Python still regains control every MAX_RUN steps (a Ctrl-C is seen)."""
    import cosim
    from cosim.execution import Execution

    runs = []
    real = cosim.native_loop.NativeLoop.run

    def counted(self, tick, n):
        done, why = real(self, tick, n)
        runs.append(done)
        return done, why

    monkeypatch.setattr(cosim.native_loop.NativeLoop, "run", counted)
    with Execution(cosim.load(fmus["counter"]), cosim.RunOptions(stop_time=300.0)) as ex:
        ex.run()
        n = ex.reader([ex.structure.port("counter.n")])()
    assert max(runs) == cosim.native_loop.NativeLoop.MAX_RUN and sum(runs) >= 2990
    assert list(n) == [3000]  # every step taken, one by one in C
