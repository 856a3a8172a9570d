"""Campaigns: the statistics against known answers, the executors against each other, the
results file against kills and resumes, and bad campaign files against clear errors."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim.campaign import (
    Campaign,
    Factor,
    cases,
    load_campaign,
    read_results,
    report,
    run,
    sobol_from_design,
    wilson,
    write_parquet,
)
from cosim.errors import InputError

pytest.importorskip("pyarrow")


# -- statistics ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [  # Newcombe (1998), Stat. Med. 17:857, table I, method 3 (the Wilson score interval)
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_wilson_interval_matches_newcombes_table(k, n, lo, hi):
    a, b = wilson(k, n)
    assert a == pytest.approx(lo, abs=6e-5)
    assert b == pytest.approx(hi, abs=6e-5)


def test_wilson_interval_is_symmetric_and_contains_the_rate():
    for k in range(11):
        a, b = wilson(k, 10)
        c, d = wilson(10 - k, 10)
        assert a <= k / 10 <= b
        assert a == pytest.approx(1 - d) and b == pytest.approx(1 - c)


def _ishigami(x1, x2, x3, a=7.0, b=0.1):
    return np.sin(x1) + a * np.sin(x2) ** 2 + b * x3**4 * np.sin(x1)


def _ishigami_campaign(tmp_path, n=2048):
    pi = math.pi
    factors = [Factor(f"f.x{i}", distribution="uniform", args=(-pi, pi)) for i in (1, 2, 3)]
    return Campaign(tmp_path / "ishigami.toml", tmp_path, [1], factors, method="sobol", samples=n)


def test_sobol_indices_of_the_ishigami_function(tmp_path):
    """The Saltelli design of cases() and the estimator give Ishigami's analytic indices."""
    c = _ishigami_campaign(tmp_path)
    values = {}
    for case in cases(c):
        v = case["values"]
        values[(case["design"], case["row"])] = _ishigami(v["f.x1"], v["f.x2"], v["f.x3"])
    n = c.samples
    assert len(values) == n * (3 + 2)
    fa = np.array([values[("A", i)] for i in range(n)])
    fb = np.array([values[("B", i)] for i in range(n)])
    fab = np.array([[values[(f"AB{j}", i)] for i in range(n)] for j in range(3)])
    s1, st = sobol_from_design(fa, fb, fab)
    # analytic: V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2, with a = 7, b = 0.1
    np.testing.assert_allclose(s1, [0.3139, 0.4424, 0.0], atol=0.03)
    np.testing.assert_allclose(st, [0.5576, 0.4424, 0.2437], atol=0.03)


def test_the_report_gives_sobol_indices_and_per_level_intervals(tmp_path):
    """A results log made by hand (the Ishigami function's sign as 'success') through the
    Parquet writer and the report: the tables hold the known numbers."""
    c = _ishigami_campaign(tmp_path, n=1024)
    log = tmp_path / "results.jsonl"
    with open(log, "w") as f:
        for case in cases(c):
            v = case["values"]
            y = float(_ishigami(v["f.x1"], v["f.x2"], v["f.x3"]))
            row = {"case": case["case"], "seed": 1, "fault": None, "design": case["design"]}
            row |= {"row": case["row"], **v, "success": bool(y > 3.5), "failure": None if y > 3.5 else "low"}
            row |= {"ins_error_end_m": y, "phase_reached": "done" if y > 3.5 else "survey"}
            f.write(json.dumps(row) + "\n")
    write_parquet(log, tmp_path / "results.parquet")
    text = report(tmp_path, c).read_text()
    table = text.split("**ins_error_end_m**")[1]
    for name, s1 in (("f.x1", 0.31), ("f.x2", 0.44)):
        line = next(x for x in table.splitlines() if x.startswith(f"| {name} |"))
        assert float(line.split("|")[2]) == pytest.approx(s1, abs=0.05)
    rows = read_results(tmp_path).to_pylist()
    k = sum(r["success"] for r in rows)
    lo, hi = wilson(k, len(rows))
    assert f"Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %" in text
    assert "| survey | low |" in text
    assert (tmp_path / "success_f.x1.png").stat().st_size > 1000


def test_grid_and_levels_make_a_full_factorial_with_stable_case_ids(tmp_path):
    factors = [Factor("m.a", levels=(0, 1, 2)), Factor("m.b", distribution="uniform", args=(0.0, 1.0))]
    c = Campaign(tmp_path / "c.toml", tmp_path, [1, 2], factors, method="grid", samples=4)
    first = list(cases(c))
    assert len(first) == 3 * 4 * 2
    assert len({x["case"] for x in first}) == len(first)
    assert [x["case"] for x in cases(c)] == [x["case"] for x in first]  # stable
    assert sorted({x["values"]["m.b"] for x in first}) == [0.125, 0.375, 0.625, 0.875]


# -- running ---------------------------------------------------------------------------------


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def faulty(cfmu):
    return cfmu("faulty", 2, me=False)


def test_a_campaign_records_success_failure_and_a_crashing_worker(tmp_path, faulty):
    """mode 0 runs, mode 1 (fmi2Error at 1 s) fails, mode 3 (a segfault in the FMU) kills its
    worker twice: a crash row; the other cases are not disturbed."""
    f = _write(
        tmp_path / "c.toml",
        f'system = "{faulty.as_posix()}"\nseeds = [1, 2]\nstop_time = 1.5\n'
        '[parameters]\n"mode" = [0, 1, 3]\n',
    )
    out = run(load_campaign(f), tmp_path / "out", workers=2, progress=False)
    rows = {(r["faulty.mode"], r["seed"]): r for r in read_results(out).to_pylist()}
    assert len(rows) == 6
    for seed in (1, 2):
        ok, err, crash = rows[(0, seed)], rows[(1, seed)], rows[(3, seed)]
        assert ok["success"] and ok["failure"] is None and ok["sim_time_s"] == pytest.approx(1.5)
        assert not err["success"] and "faulty" in err["failure"]
        assert err["sim_time_s"] == pytest.approx(1.0)
        assert not crash["success"] and "died twice" in crash["failure"] and "SIGSEGV" in crash["failure"]
    t = read_results(out)
    assert str(t.schema.field("success").type) == "bool"
    assert str(t.schema.field("faulty.mode").type) == "int64"
    assert str(t.schema.field("failure_code").type) == "int64"  # null in every row, still typed
    assert str(t.schema.field("fault").type) == "string"
    # recordings: kept for the failed cases only (keep = failed), a crashed one up to its crash
    kept = {p.stem for p in (out / "runs").glob("*.mcap")}
    assert kept == {r["case"] for r in rows.values() if r["faulty.mode"] != 0}


def test_a_stopped_campaign_resumes_without_rerunning_a_finished_case(tmp_path, cfmu):
    model = cfmu("dahlquist", 2)
    f = _write(
        tmp_path / "c.toml",
        f'system = "{model.as_posix()}"\nseeds = 3\nstop_time = 1.0\n'
        '[parameters]\n"k" = { distribution = "uniform", low = 0.5, high = 2.0 }\n'
        '[sampling]\nmethod = "lhs"\nsamples = 4\n',
    )
    c = load_campaign(f)
    first: list[str] = []
    run(c, tmp_path / "out", workers=2, progress=False, limit=5, on_row=lambda r: first.append(r["case"]))
    assert len(first) == 5 and len(read_results(tmp_path / "out")) == 5
    with pytest.raises(InputError, match="--resume"):
        run(c, tmp_path / "out", workers=1, progress=False)
    second: list[str] = []
    run(
        c, tmp_path / "out", workers=2, resume=True, progress=False, on_row=lambda r: second.append(r["case"])
    )
    assert not set(first) & set(second)
    t = read_results(tmp_path / "out")
    assert sorted(t["case"].to_pylist()) == sorted(x["case"] for x in cases(c))  # once each
    assert len(t) == 12 and all(t["success"].to_pylist())


def test_the_cli_campaign_killed_and_resumed(tmp_path, cfmu):
    """`cosim campaign` stopped by SIGTERM part-way keeps its finished cases in the Parquet
    file; --resume completes it with one row per case."""
    model = cfmu("dahlquist", 2)
    f = _write(
        tmp_path / "c.toml",
        f'system = "{model.as_posix()}"\nseeds = 40\nstop_time = 20.0\nstep = 0.001\n'
        '[parameters]\n"k" = [0.5, 1.0]\n',
    )
    cmd = [sys.executable, "-m", "cosim", "campaign", str(f), "--workers", "2", "--out", str(tmp_path / "o")]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = tmp_path / "o" / "results.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log.exists() or len(log.read_text().splitlines()) < 4):
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130, err
    assert "--resume" in err
    partial = read_results(tmp_path / "o")
    assert 4 <= len(partial) < 80
    q = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert q.returncode == 0, q.stderr
    assert "80/80 cases succeeded" in q.stdout
    t = read_results(tmp_path / "o")
    assert len(t) == 80 and len(set(t["case"].to_pylist())) == 80
    lines = [json.loads(x)["case"] for x in log.read_text().splitlines()]
    assert len(lines) == len(set(lines)) == 80  # nothing that had finished ran again


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    """A Dask scheduler and a worker with two processes, started apart from cosim on loopback."""
    pytest.importorskip("distributed")
    bindir = Path(sys.executable).parent
    dask = shutil.which("dask", path=str(bindir)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command is not installed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    sched = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    worker = subprocess.Popen(
        [dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=tmp_path,
    )  # fmt: skip
    try:
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in (worker, sched):
            proc.terminate()
        for proc in (worker, sched):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()


def test_dask_runs_the_same_cases_to_the_same_bits(tmp_path, cfmu, dask_cluster):
    model = cfmu("dahlquist", 2)
    f = _write(
        tmp_path / "c.toml",
        f'system = "{model.as_posix()}"\nseeds = [1, 2]\nstop_time = 2.0\n'
        '[parameters]\n"k" = { distribution = "uniform", low = 0.1, high = 3.0 }\n'
        '[sampling]\nmethod = "random"\nsamples = 5\n',
    )
    c = load_campaign(f)
    a = {r["case"]: r for r in read_results(run(c, tmp_path / "pool", workers=2, progress=False)).to_pylist()}
    b = run(c, tmp_path / "dask", scheduler=dask_cluster, progress=False)
    rows = read_results(b).to_pylist()
    assert len(rows) == 10
    for r in rows:
        ref = a[r["case"]]
        assert {k: v for k, v in r.items() if k != "wall_time_s"} == {
            k: v for k, v in ref.items() if k != "wall_time_s"
        }


# -- bad campaign files ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("body", "key", "what"),
    [
        ('seeds = 2\ncolour = "red"\n', "colour", "unknown key"),
        ('[parameters]\n"nosuch" = [1, 2]\n', "parameters.nosuch", "no such variable"),
        ('[parameters]\n"x" = [1, 2]\n', "parameters.x", "causality output"),
        ('[parameters]\n"k" = { distribution = "weibull", a = 1 }\n', "parameters.k", "unknown distribution"),
        ('[parameters]\n"k" = { distribution = "uniform", low = 2 }\n', "parameters.k", "needs low, high"),
        ('[parameters]\n"k" = []\n', "parameters.k", "empty"),
        ('seeds = "many"\n', "seeds", "list of integers"),
        ('[sampling]\nmethod = "halton"\n', "sampling.method", "is not one of"),
        ('[faults]\nfiles = ["nowhere.json"]\n', "faults.files", "does not exist"),
    ],
)
def test_a_bad_campaign_file_is_refused_naming_the_key(tmp_path, cfmu, body, key, what):
    model = cfmu("dahlquist", 2)
    f = _write(tmp_path / "bad.toml", f'system = "{model.as_posix()}"\n{body}')
    with pytest.raises(InputError) as e:
        load_campaign(f)
    msg = str(e.value)
    assert str(f) in msg and f"'{key}'" in msg and what in msg and "Nothing was run" in msg


@pytest.mark.parametrize(
    ("spec", "what"),
    [
        ("[0.5, 7.0]", "the level 7.0 is outside"),
        ('{ distribution = "uniform", low = -1.0, high = 2.0 }', "low -1.0 is outside"),
        ('{ distribution = "loguniform", low = 0.1, high = 9.0 }', "high 9.0 is outside"),
    ],
)
def test_a_value_outside_the_declared_range_is_refused(tmp_path, cfmu, spec, what):
    """k declared within [0, 5]: a level or a distribution's bound beyond it is refused."""
    model = cfmu("dahlquist", 2, edit=('<Real start="1"/>', '<Real start="1" min="0" max="5"/>'))
    f = _write(tmp_path / "bad.toml", f'system = "{model.as_posix()}"\n[parameters]\n"k" = {spec}\n')
    with pytest.raises(InputError, match=r"'parameters\.k'.*" + what + r".*\[0\.0, 5\.0\]"):
        load_campaign(f)


def test_the_missing_system_is_named(tmp_path):
    f = _write(tmp_path / "c.toml", 'system = "nowhere.ssp"\n')
    with pytest.raises(InputError, match=r"key 'system'.*nowhere\.ssp"):
        load_campaign(f)
