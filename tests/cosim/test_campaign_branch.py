"""Studies that branch: the cases that agree on what acts before T share a trunk, run once;
every case goes on from its trunk's checkpoint, on local workers and on Dask."""

import json

import pytest
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.campaign import load_campaign, read_results, run
from cosim.errors import InputError
from cosim.observers.compare import compare_recordings

pytest.importorskip("pyarrow")
AT = 2.0


@pytest.fixture(scope="module")
def system(tmp_path_factory, fmus, cfmu):
    d = tmp_path_factory.mktemp("branch")
    ssd = ssd_text(
        "sys",
        [Comp("ball", "ball", step=0.05), Comp("lin", "linear", step=0.05)],
        [connection_xml("ball.h", "lin.u")],
        stop=4.0,
        master='baseStepSize="0.05"',
    )
    ssp = make_ssp(d / "sys", ssd, {"ball": cfmu("bouncing_ball", 2, me=False), "linear": fmus["linear"]})
    for name, t in (("noise.json", 1.0), ("late.json", 3.0)):  # before and after the branch
        (d / name).write_text(json.dumps(
            {"events": [{"time": t, "model": "lin", "variable": "y", "action": "noise", "value": 0.01}]}
        ))  # fmt: skip
    return d, ssp


def _study(d, text, name="study.toml"):
    f = d / name
    f.write_text(f'system = "sys.ssp"\nkeep = "all"\n{text}')
    return f


def test_cases_share_a_trunk_per_seed_and_per_fixed_setting(system, tmp_path):
    d, _ = system
    f = _study(d, f"""seeds = [1, 2]
[branch]
at = {AT}
[parameters]
"ball.e" = [0.5, 0.7, 0.9]   # tunable: set at the branch
"ball.g" = [-9.81, -3.0]     # fixed: it acts before the branch, so each level is a trunk
[faults]
files = ["none", "late.json"]   # after the branch: applied there
""")
    c = load_campaign(f)
    assert [x.name for x in c.before_branch] == ["ball.g"] and not c.trunk_faults
    out = run(c, tmp_path / "out", workers=2, progress=False)
    rows = read_results(out).to_pylist()
    assert len(rows) == 3 * 2 * 2 * 2 and all(r["success"] for r in rows)
    trunks = [json.loads(x) for x in (out / "trunks" / "trunks.jsonl").read_text().splitlines()]
    assert len(trunks) == 4 and {r["trunk"] for r in rows} == {t["trunk"] for t in trunks}  # 2 seeds x 2 g
    for r in rows:  # a row's trunk is its seed and its g
        t = next(t for t in trunks if t["trunk"] == r["trunk"])
        assert t["seed"] == r["seed"] and t["values"] == {"ball.g": r["ball.g"]}
    text = (out / "report.md").read_text()
    assert "4 trunk(s), one per seed and setting of ball.g, which act(s) before the branch" in text


def test_a_branch_is_the_run_from_the_start_from_the_branch_on(system, tmp_path):
    """A case whose branch-time values are those the trunk ran with records, from T on, what
    the same run from the start records; its fault, timed before the branch, is its trunk's."""
    d, ssp = system
    f = _study(d, f"""seeds = [3]
[branch]
at = {AT}
[parameters]
"ball.e" = [0.7]   # the ball's own start value: no change at the branch
[faults]
files = ["noise.json"]
""", "same.toml")
    c = load_campaign(f)
    assert c.trunk_faults == {str(d / "noise.json")}
    out = run(c, tmp_path / "out", workers=1, progress=False)
    row = read_results(out).to_pylist()[0]
    straight = tmp_path / "straight.mcap"
    cosim.simulate(ssp, seed=3, faults=[d / "noise.json"], params={"ball.e": 0.7}, output=straight)
    diffs = compare_recordings(straight, out / "runs" / f"{row['case']}.mcap", since=AT)
    assert diffs and all(x.same for x in diffs)


def test_resume_keeps_the_finished_trunks(system, tmp_path):
    d, _ = system
    f = _study(d, f"""seeds = [1, 2]
[branch]
at = {AT}
[parameters]
"ball.e" = [0.5, 0.8]
""", "resume.toml")
    c = load_campaign(f)
    out = tmp_path / "out"
    run(c, out, workers=1, progress=False, limit=1)  # one case: its trunk only
    assert len((out / "trunks" / "trunks.jsonl").read_text().splitlines()) == 1
    run(c, out, workers=2, progress=False, resume=True)
    trunks = (out / "trunks" / "trunks.jsonl").read_text().splitlines()
    assert len(trunks) == 2  # the first trunk was not run again
    assert len(read_results(out)) == 4


def test_dask_branches_to_the_same_rows(system, tmp_path):
    pytest.importorskip("distributed")
    d, _ = system
    f = _study(d, f"""seeds = [1, 2]
[branch]
at = {AT}
[parameters]
"ball.e" = [0.6, 0.8]
""", "dask.toml")
    c = load_campaign(f)
    a = read_results(run(c, tmp_path / "pool", workers=2, progress=False)).to_pylist()
    b = read_results(run(c, tmp_path / "dask", workers=2, dask_local=True, progress=False)).to_pylist()
    strip = lambda rows: sorted((r["case"], r["trunk"], r["success"], r["sim_time_s"]) for r in rows)  # noqa: E731
    assert strip(a) == strip(b)


def test_a_study_from_a_checkpoint_cannot_vary_a_fixed_parameter(system, tmp_path):
    d, ssp = system
    cosim.simulate(ssp, seed=1, checkpoint_at=[AT], checkpoint_dir=d)
    bad = _study(d, """[branch]
from = "sys.t2.checkpoint"
[parameters]
"ball.g" = [-9.81, -3.0]
""", "from_bad.toml")
    with pytest.raises(InputError, match=r"branch\.from.*cannot vary ball\.g"):
        load_campaign(bad)
    good = _study(d, """seeds = [1, 5]
[branch]
from = "sys.t2.checkpoint"
[parameters]
"ball.e" = [0.6]
""", "from.toml")
    rows = read_results(run(load_campaign(good), tmp_path / "from", workers=1, progress=False)).to_pylist()
    assert len(rows) == 2 and all(r["success"] for r in rows)


def test_a_trunk_that_ends_before_the_branch_says_why_in_each_of_its_cases(system, tmp_path):
    """A trunk is flown without a recording; one that stops before the branch (here a NaN
    injected at 1 s into a spliced input stops the run) has no checkpoint, and its cases say why."""
    d, _ = system
    (d / "nan.json").write_text(json.dumps(
        {"events": [{"time": 1.0, "model": "lin", "variable": "u", "action": "override", "value": "nan"}]}
    ))  # fmt: skip
    f = _study(d, f"""seeds = [1]
[branch]
at = {AT}
[parameters]
"ball.e" = [0.5, 0.7]
[faults]
files = ["nan.json"]
""", name="nan.toml")
    out = run(load_campaign(f), tmp_path / "out", workers=1, progress=False)
    rows = read_results(out).to_pylist()
    trunks = [json.loads(x) for x in (out / "trunks" / "trunks.jsonl").read_text().splitlines()]
    assert len(trunks) == 1 and trunks[0]["checkpoint"] is None and not trunks[0]["success"]
    assert "Component 'lin', variable 'u' became nan at t = 1 s" in trunks[0]["failure"]
    assert len(rows) == 2 and not any(r["success"] for r in rows)
    assert all(r["failure"] == trunks[0]["failure"] for r in rows)
    assert not list((out / "trunks").glob("*.mcap"))  # the trunk's recording is not kept
