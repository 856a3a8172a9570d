"""Sandboxed FMUs: hostile binaries (tests/fmus/c/models/hostile.c) confined by the kernel.

Each runs in a chain ``src -> bad -> dst`` as a user runs it (``cosim run --sandbox bad``,
supervised, a subprocess) and tries one thing at t = 1 s: read a secret, write outside, connect
to a listener on loopback, run a shell, fork, eat memory, spin, kill its parent. Each attack is
also run unconfined (or merely isolated) as the negative control: there it succeeds, so the
test can fail.
"""

import json
import os
import select
import socket
import subprocess
import sys

import pytest
from support import Comp, connection_xml, make_ssp, ssd_text

from cosim.observers import read_mcap
from cosim.sandbox import host

pytestmark = pytest.mark.skipif(host().usable is not None, reason=f"no sandbox on this host: {host().usable}")

SECRET_BYTE = ord("S")


@pytest.fixture(scope="module")
def hostile(tmp_path_factory, fmus, cfmu):
    """The chain, a secret beside it, and a loopback listener the FMU is built to call."""
    d = tmp_path_factory.mktemp("hostile")
    secret = d / "secret.txt"
    secret.write_text("Secret of the user\n")
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    listener.setblocking(False)
    port = listener.getsockname()[1]
    paths = {"secret": secret, "outside": d / "outside.txt", "marker": d / "marker"}
    define = {"SECRET": f'"{secret}"', "OUTSIDE": f'"{paths["outside"]}"', "MARKER": f'"{paths["marker"]}"',
              "PORT": str(port)}  # fmt: skip
    bad = cfmu("hostile", 2, me=False, define=define)

    def chain(name, settings=""):
        ssd = ssd_text(
            name,
            [Comp("src", "linear"), Comp("bad", "hostile", settings=settings), Comp("dst", "linear")],
            [connection_xml("src.y", "bad.u"), connection_xml("bad.y", "dst.u")],
            stop=2.0,
            master='baseStepSize="0.1"',
        )
        return make_ssp(d / name, ssd, {"linear": fmus["linear"], "hostile": bad})

    yield {"ssp": chain("chain"), "annotated": chain("annotated", 'sandbox="true"'), "listener": listener,
           "bad": bad, **paths}  # fmt: skip
    listener.close()


def cosim_cli(*argv, timeout=180):
    env = dict(os.environ)
    env.pop("COSIM_NO_SUPERVISE", None)  # as a user runs it: supervised
    return subprocess.run([sys.executable, "-m", "cosim.cli.main", *map(str, argv)], capture_output=True,
                          text=True, timeout=timeout, env=env)  # fmt: skip


def attack(h, tmp_path, kind, *extra, system=None):
    """Run the chain with attack ``kind``; return (process, recording or None, summary or None)."""
    out = tmp_path / f"a{kind}.mcap"
    p = cosim_cli("run", system or h["ssp"], "--param", f"bad.attack={kind}", "-o", out, *extra)
    assert "Traceback" not in p.stderr, p.stderr
    rec = read_mcap(out) if out.exists() else None
    summary = out.with_suffix(".summary.json")
    return p, rec, json.loads(summary.read_text()) if summary.exists() else None


def result(rec):
    return float(rec["bad.result"][-1])


def denied(summary, act):
    return summary["sandbox"]["bad"]["denied"].get(act)


def connections(listener):
    n = 0
    while select.select([listener], [], [], 0)[0]:
        c, _ = listener.accept()
        c.close()
        n += 1
    return n


def test_reading_a_secret_is_denied_and_reported(hostile, tmp_path):
    p, rec, s = attack(hostile, tmp_path, 1, "--isolate", "bad")  # negative control: isolated only
    assert p.returncode == 0 and result(rec) == 1000 + SECRET_BYTE
    p, rec, s = attack(hostile, tmp_path, 1, "--sandbox", "bad")
    assert p.returncode == 0, p.stderr
    assert result(rec) < 0  # -EACCES, never the secret's byte
    assert all(v < 1000 for v in rec["dst.y"])  # nothing leaked downstream
    d = denied(s, "read file")
    assert d is not None and str(hostile["secret"]) in d["examples"][0], s["sandbox"]["bad"]
    assert d["first_time_s"] == pytest.approx(1.0, abs=0.11)
    assert "bad" in p.stderr and "denied" in p.stderr


def test_writing_outside_is_denied(hostile, tmp_path):
    out = hostile["outside"]
    p, rec, s = attack(hostile, tmp_path, 2, "--sandbox", "bad")
    assert p.returncode == 0 and result(rec) < 0 and not out.exists()
    assert denied(s, "write file")["count"] >= 1
    p, rec, s = attack(hostile, tmp_path, 2)  # negative control: unconfined, it writes
    assert result(rec) == 1 and out.exists()
    out.unlink()


def test_no_connection_arrives(hostile, tmp_path):
    listener = hostile["listener"]
    connections(listener)
    p, rec, s = attack(hostile, tmp_path, 3, "--sandbox", "bad")
    assert p.returncode == 0 and result(rec) < 0
    assert connections(listener) == 0
    assert denied(s, "socket") is not None or denied(s, "connect") is not None, s["sandbox"]["bad"]
    port = listener.getsockname()[1]  # granted, it connects
    p, rec, s = attack(hostile, tmp_path, 3, "--sandbox", "bad", "--allow-net", f"bad=127.0.0.1:{port}")
    assert p.returncode == 0 and result(rec) == 1, p.stderr
    assert connections(listener) == 1
    assert s["sandbox"]["bad"]["allow_net"] == [f"127.0.0.1:{port}"]


def test_no_shell_runs(hostile, tmp_path):
    marker = hostile["marker"]
    p, rec, s = attack(hostile, tmp_path, 4, "--sandbox", "bad")
    assert p.returncode == 0 and result(rec) != 0 and not marker.exists()
    assert denied(s, "fork") is not None or denied(s, "exec") is not None, s["sandbox"]["bad"]
    p, rec, s = attack(hostile, tmp_path, 4)  # negative control
    assert result(rec) == 0 and marker.exists()
    marker.unlink()


def test_no_child_is_forked(hostile, tmp_path):
    p, rec, s = attack(hostile, tmp_path, 5, "--sandbox", "bad")
    assert p.returncode == 0 and result(rec) == 0
    assert denied(s, "fork")["count"] == 20


def test_threads_still_work(hostile, tmp_path):
    p, rec, s = attack(hostile, tmp_path, 10, "--sandbox", "bad")
    assert p.returncode == 0 and result(rec) == 1 and s["sandbox"]["bad"]["denied"] == {}


def test_memory_is_limited(hostile, tmp_path):
    p, rec, s = attack(hostile, tmp_path, 6, "--sandbox", "bad", "--memory-limit", "512M")
    if p.returncode == 0:  # malloc failed at the limit: it got less than asked, the run went on
        assert result(rec) < 512
        assert s["sandbox"]["bad"]["peak_memory_MiB"] <= 512
    else:  # stopped, naming the component and the limit
        assert p.returncode == 1 and "'bad'" in p.stderr and "512 MiB" in p.stderr, p.stderr


def test_a_memory_overrun_stops_the_run_naming_the_component_and_the_limit(hostile, tmp_path):
    p, rec, _ = attack(hostile, tmp_path, 11, "--sandbox", "bad", "--memory-limit", "256M")
    assert p.returncode == 1 and "'bad'" in p.stderr and "256 MiB" in p.stderr, p.stderr
    assert "out of memory" in p.stderr
    assert rec.channels["src"].time[-1] == pytest.approx(0.9)


def test_a_spinning_fmu_is_stopped_and_named(hostile, tmp_path):
    p, rec, _ = attack(hostile, tmp_path, 7, "--sandbox", "bad", "--step-timeout", "3")
    assert p.returncode == 1 and "'bad'" in p.stderr
    assert rec.channels["src"].time[-1] == pytest.approx(0.9)  # kept: the rows before the step to 1 s


def test_the_parent_cannot_be_killed(hostile, tmp_path):
    p, rec, s = attack(hostile, tmp_path, 8, "--sandbox", "bad")
    assert p.returncode == 0 and result(rec) < 0  # -EPERM
    assert denied(s, "signal")["count"] == 1
    assert rec.channels["dst"].time[-1] == pytest.approx(2.0)


def test_an_unsandboxed_fmu_that_kills_its_parent_spares_the_users_process(hostile, tmp_path):
    # the FMU's parent is a stand-in: SIGKILL ends it (and with it the run, unless the run's
    # last step came first: a race the kernel decides), never the user's process, which
    # reports how the run ended, recovers the recording and writes the summary
    p, rec, s = attack(hostile, tmp_path, 8)
    assert p.returncode in (0, 1), (p.returncode, p.stderr)
    if p.returncode == 1:
        assert "SIGKILL" in p.stderr and "--isolate" in p.stderr, p.stderr
        assert s is not None and s["success"] is False
    assert rec is not None and rec.channels["src"].time[-1] >= 0.9


def test_the_ssd_can_mark_a_component_untrusted(hostile, tmp_path):
    p, rec, s = attack(hostile, tmp_path, 1, system=hostile["annotated"])
    assert p.returncode == 0 and result(rec) < 0 and denied(s, "read file") is not None


def test_a_replaced_fmu_is_sandboxed_by_default(hostile, tmp_path):
    p, rec, s = attack(hostile, tmp_path, 1, "--replace", f"bad={hostile['bad']}")
    assert p.returncode == 0 and result(rec) < 0 and denied(s, "read file") is not None
    p, rec, _ = attack(hostile, tmp_path, 1, "--replace", f"bad={hostile['bad']}", "--no-sandbox", "bad")
    assert result(rec) == 1000 + SECRET_BYTE and "runs unconfined" in p.stderr


def test_validate_instantiates_a_replacement_in_the_sandbox(hostile, cfmu, capsys):
    from cosim.cli.main import main

    define = {"SECRET": f'"{hostile["secret"]}"', "ATTACK_AT_START": "1"}
    bad = cfmu("hostile", 2, me=False, define=define)
    code = main(["validate", str(hostile["ssp"]), "--replace", f"bad={bad}", "--format", "json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0, report
    texts = [w["message"] for w in report["warnings"]]
    assert any("denied: read file" in t and str(hostile["secret"]) in t for t in texts), texts
    assert any("sandboxed worker" in n["message"] for n in report["notes"]), report["notes"]


def test_inspect_host_says_what_holds():
    p = cosim_cli("inspect", "--host", "--json")
    rep = json.loads(p.stdout)
    assert rep["landlock_abi"] >= 1 and rep["sandbox"] == "available" and rep["layers"]


def test_a_sandbox_that_cannot_hold_is_refused(monkeypatch):
    import cosim.sandbox as sb
    from cosim.errors import UsageError

    weak = sb.HostSupport(0, "Function not implemented", True, ("trap", "errno"), False)
    monkeypatch.setattr(sb, "host", lambda: weak)
    with pytest.raises(UsageError, match="Landlock"):
        sb.require()


def test_a_campaign_sandboxes_what_it_names(hostile, tmp_path):
    from cosim.campaign import load_campaign, read_results, run

    body = (f'system = "{hostile["ssp"].as_posix()}"\nseeds = [1]\nkeep = "all"\nsandbox = ["bad"]\n'
            '[parameters]\n"bad.attack" = [1, 2]\n')  # fmt: skip
    f = tmp_path / "c.toml"
    f.write_text(body)
    c = load_campaign(f)
    assert c.sandbox == ("bad",)
    out = run(c, tmp_path / "out", workers=1, progress=False)
    rows = read_results(out).to_pylist()
    assert len(rows) == 2 and all(r["success"] for r in rows)
    for r in rows:
        rec = read_mcap(out / "runs" / f"{r['case']}.mcap")
        assert float(rec["bad.result"][-1]) < 0  # denied, in every case
    assert not hostile["outside"].exists()
    f.write_text(body.replace('sandbox = ["bad"]', 'sandbox = ["nobody"]'))
    with pytest.raises(Exception, match=r"sandbox.*nobody"):
        load_campaign(f)
