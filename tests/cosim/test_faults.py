"""Fault injection: OSP scenario files read unchanged, cosim's extensions, where faults act."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from support import Comp, connection_xml, make_ssp, ssd_text

import cosim
from cosim.cli.main import main
from cosim.errors import InputError


@pytest.fixture(scope="module")
def chain(tmp_path_factory, fmus):
    """src -> mid -> dst, three linear FMUs (y = k u + b) at 0.1 s; src.y = 1 + t/10 with a table."""
    d = tmp_path_factory.mktemp("fchain")
    ssd = ssd_text(
        "chain",
        [Comp("src", "linear"), Comp("mid", "linear"), Comp("dst", "linear")],
        [connection_xml("src.y", "mid.u"), connection_xml("mid.y", "dst.u")],
        stop=3.0,
        master='baseStepSize="0.1"',
    )
    return make_ssp(d / "chain", ssd, {"linear": fmus["linear"]})


def run(chain, tmp_path, text, suffix=".json", **kw):
    f = tmp_path / f"faults{suffix}"
    f.write_text(text if isinstance(text, str) else json.dumps(text))
    params = {"src.u": 1.0, "mid.k": 2.0, **kw.pop("params", {})}
    return cosim.simulate(chain, faults=[f], params=params, **kw)


def at(r, name, t):
    i = int(np.argmin(np.abs(r[name.split(".")[0] + ".time"] - t)))
    return r[name][i]


def test_osp_yaml_override_then_reset(chain, tmp_path):
    yml = (
        "---\ndefaults:\n  model: mid\n  variable: y\n  action: override\n"
        "events:\n  - time: 1.0\n    value: 42\n  - time: 2.0\n    action: reset\nend: 3\n"
    )
    r = run(chain, tmp_path, yml, ".yml")
    t, y = r["mid.time"], r["mid.y"]
    on = (t >= 1.0 - 1e-9) & (t < 2.0 - 1e-9)
    assert np.all(y[on] == 42.0)  # from the sample at 1 s up to the one before 2 s
    assert np.all(y[~on] == 2.0)
    # every consumer got the faulty value: dst.y = mid.y over each step
    assert at(r, "dst.y", 1.1) == 42.0 and at(r, "dst.y", 2.1) == 2.0


def test_bias_scale_and_a_fault_on_an_input(chain, tmp_path):
    events = {
        "events": [
            {"time": 0.5, "model": "mid", "variable": "y", "action": "bias", "value": 0.5},
            {"time": 1.0, "model": "mid", "variable": "y", "action": "scale", "value": 3.0},
            # dst's input only: mid.y itself is not changed by it
            {"time": 2.0, "model": "dst", "variable": "u", "action": "override", "value": -7},
        ]
    }
    r = run(chain, tmp_path, events)
    assert at(r, "mid.y", 0.7) == 2.5
    assert at(r, "mid.y", 1.5) == 6.0  # the scale replaced the bias
    assert at(r, "mid.y", 2.5) == 6.0 and at(r, "dst.y", 2.5) == -7.0


def test_stuck_dropout_delay_drift(chain, tmp_path, fmus):
    table = (np.array([0.0, 3.0]), np.array([0.0, 3.0]))  # src.u = t: mid.y = 2 t (held over steps)
    events = {
        "events": [
            {"time": 0.5, "model": "src", "variable": "y", "action": "stuck"},
            {"time": 1.0, "model": "src", "variable": "y", "action": "reset"},
            {"time": 1.5, "model": "mid", "variable": "y", "action": "dropout", "duration": 0.5},
            {"time": 2.2, "model": "dst", "variable": "y", "action": "drift", "value": 10.0},
        ]
    }
    f = tmp_path / "f.json"
    f.write_text(json.dumps(events))
    r = cosim.simulate(chain, faults=[f], inputs={"src.u": table}, params={"mid.k": 2.0})
    src = r["src.y"]
    t = r["src.time"]
    held = src[(t >= 0.5 - 1e-9) & (t < 1.0 - 1e-9)]
    assert np.all(held == held[0]) and held[0] == pytest.approx(0.4)  # the value at activation
    mid = r["mid.y"][(t >= 1.5 - 1e-9) & (t < 2.0 - 1e-9)]
    assert np.all(mid == mid[0])  # dropout: the last value, held for 0.5 s
    assert at(r, "mid.y", 2.0) != mid[0]  # then the signal again
    d = at(r, "dst.y", 2.8) - at(r, "mid.y", 2.8)  # Gauss-Seidel: dst.y = mid.y + 10 (t - 2.2)
    assert d == pytest.approx(10.0 * (2.8 - 2.2))
    events2 = {"events": [{"time": 1.0, "model": "mid", "variable": "y", "action": "delay", "steps": 3}]}
    f.write_text(json.dumps(events2))
    r2 = cosim.simulate(chain, faults=[f], inputs={"src.u": table}, params={"mid.k": 2.0})
    r0 = cosim.simulate(chain, inputs={"src.u": table}, params={"mid.k": 2.0})
    assert at(r2, "mid.y", 2.0) == pytest.approx(at(r0, "mid.y", 1.7))


def test_noise_is_seeded_and_its_spread_is_sigma(chain, tmp_path):
    events = {"events": [{"time": 0.0, "model": "mid", "variable": "y", "action": "noise", "value": 0.5}]}
    f = tmp_path / "n.json"
    f.write_text(json.dumps(events))
    kw = {"params": {"src.u": 1.0, "mid.k": 2.0}, "stop_time": 300.0}
    a = cosim.simulate(chain, faults=[f], seed=3, **kw)["mid.y"]
    b = cosim.simulate(chain, faults=[f], seed=3, **kw)["mid.y"]
    c = cosim.simulate(chain, faults=[f], seed=4, **kw)["mid.y"]
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.mean(a) == pytest.approx(2.0, abs=0.05) and np.std(a) == pytest.approx(0.5, rel=0.05)


def test_condition_trigger_and_duration(chain, tmp_path):
    table = (np.array([0.0, 3.0]), np.array([0.0, 3.0]))
    events = {
        "events": [
            {"when": "src.y > 1.0", "model": "mid", "variable": "y", "action": "override", "value": -1,
             "duration": 0.4},
        ]
    }  # fmt: skip
    f = tmp_path / "c.json"
    f.write_text(json.dumps(events))
    r = cosim.simulate(
        chain, faults=[f], inputs={"src.u": table}, params={"mid.k": 2.0}, output=tmp_path / "c.mcap"
    )
    t, y = r["mid.time"], r["mid.y"]
    first = t[np.argmax(r["src.y"] > 1.0)]
    on = (t >= first - 1e-9) & (t < first + 0.4 - 1e-9)
    assert np.all(y[on] == -1.0) and np.all(y[~on] != -1.0)
    log = r.result  # the recording lists the events
    with open(tmp_path / "c.mcap", "rb") as fh:
        reader = make_reader(fh)
        msgs = [json.loads(m.data) for _, c, m in reader.iter_messages(topics=["/faults"])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert [m["what"] for m in msgs] == ["applied", "expired"]
    assert msgs[0]["time"] == pytest.approx(first)
    assert json.loads(meta["faults"]["events"])[0]["action"] == "override"
    assert log.success


def test_cli_summary_lists_the_events_and_faults_compose_with_isolation(chain, tmp_path, capsys):
    f = tmp_path / "s.json"
    f.write_text(
        json.dumps({"events": [{"time": 1.0, "model": "mid", "variable": "y", "value": 9}], "end": 2.0})
    )
    out = tmp_path / "s.mcap"
    argv = ["run", str(chain), "--faults", str(f), "--isolate", "mid", "-o", str(out), "--param", "src.u=1"]
    assert main(argv) == 0
    summary = json.loads(out.with_name("s.summary.json").read_text())
    assert [(e["what"], e["time"]) for e in summary["faults"]] == [("applied", 1.0), ("ended", 2.0)]
    rec = cosim.observers.read_mcap(out)
    t, y = rec.channels["mid"].time, rec["mid.y"]
    assert np.all(y[(t >= 1.0 - 1e-9) & (t < 2.0 - 1e-9)] == 9.0)


@pytest.mark.parametrize(
    ("event", "message"),
    [
        ({"time": 1, "model": "nope", "variable": "y", "value": 1}, "model 'nope' is no component"),
        ({"time": 1, "model": "mid", "variable": "nope", "value": 1}, "has no variable 'nope'"),
        ({"time": 1, "model": "mid", "variable": "y", "action": "ramp"}, "unknown action 'ramp'"),
        ({"time": 1, "model": "mid", "variable": "y", "action": "bias"}, "needs a 'value'"),
        ({"model": "mid", "variable": "y", "value": 1}, "exactly one of 'time'"),
        ({"time": 1, "model": "mid", "variable": "y", "action": "delay"}, "needs 'steps'"),
        ({"when": "mid.y ~ 3", "model": "mid", "variable": "y", "value": 1}, "must read"),
    ],
)
def test_bad_scenario_files_name_the_event(chain, tmp_path, event, message):
    with pytest.raises(InputError, match=message) as e:
        run(chain, tmp_path, {"events": [event]})
    assert "event 0" in str(e.value)
