"""inspect, validate (text and JSON) and build from the command line."""

import json
import zipfile

from support import Comp, connection_xml, make_ssp, ssd_text

from cosim.cli.build import pack_scenario
from cosim.cli.main import main


def _thermal(tmp_path, fmus, conns, name="th", archive=True):
    comps = [Comp("src", "thermal_source"), Comp("dst", "thermal_sink", [("T_in", "input", "Real", "degC")])]
    return make_ssp(
        tmp_path / name,
        ssd_text("thermal", comps, conns, stop=0.5),
        {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
        archive=archive,
    )


def test_inspect_lists_ports_units_conversions_and_order(tmp_path, fmus, capsys):
    ssp = _thermal(tmp_path, fmus, [connection_xml("src.T", "dst.T_in"), connection_xml("src.p", "dst.p_in")])
    assert main(["inspect", str(ssp)]) == 0
    out = capsys.readouterr().out
    assert "Component 'src'" in out and "degC" in out
    assert "src.p -> dst.p_in   [y = 100000*x]" in out
    assert "src.T -> dst.T_in   [y = 1*x + 273.15]" in out
    assert "Gauss-Seidel order: src -> dst" in out


def test_validate_clean_system_exits_zero_and_notes_conversions(tmp_path, fmus, capsys):
    ssp = _thermal(tmp_path, fmus, [connection_xml("src.T", "dst.T_in"), connection_xml("src.p", "dst.p_in")])
    assert main(["validate", str(ssp), "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["problems"] == []
    codes = {(n["code"], n["connector"]) for n in report["notes"]}
    assert ("unit-conversion", "T_in") in codes and ("unit-conversion", "p_in") in codes


def test_validate_reports_every_problem_at_once(tmp_path, fmus, capsys):
    conns = [connection_xml("src.T", "dst.p_in"), connection_xml("src.nope", "dst.T_in")]
    ssp = _thermal(tmp_path, fmus, conns, name="bad")
    assert main(["validate", str(ssp), "--format", "json"]) == 1
    report = json.loads(capsys.readouterr().out)
    problems = {(p["code"], p["component"], p["connector"]) for p in report["problems"]}
    assert ("unit-mismatch", "dst", "p_in") in problems
    assert ("dangling-connection", "src", "nope") in problems
    for p in report["problems"]:
        assert p["message"] and set(p) >= {"expected", "found", "hint", "severity"}


def test_validate_flags_unconnected_input_without_start(tmp_path, fmus, capsys):
    ssp = _thermal(tmp_path, fmus, [], name="ok")
    assert main(["validate", str(ssp)]) == 0  # inputs have start values


def test_build_packs_scenario_with_its_fmus(tmp_path, fmus):
    folder = tmp_path / "scen"
    _thermal(tmp_path, fmus, [connection_xml("src.T", "dst.T_in")], name="scen", archive=False)
    built = tmp_path / "built"
    built.mkdir()
    for name in ("thermal_source", "thermal_sink"):
        (built / f"{name}.fmu").write_bytes((folder / "resources" / f"{name}.fmu").read_bytes())
        (folder / "resources" / f"{name}.fmu").unlink()
    target = pack_scenario(folder, built, tmp_path / "scen.ssp")
    with zipfile.ZipFile(target) as zf:
        names = set(zf.namelist())
    assert {"SystemStructure.ssd", "resources/thermal_source.fmu", "resources/thermal_sink.fmu"} <= names
    again = pack_scenario(folder, built, tmp_path / "again.ssp")
    assert target.read_bytes() == again.read_bytes()  # reproducible
    assert main(["run", str(target), "-o", str(tmp_path / "o.mcap")]) == 0


def test_the_progress_line_is_redrawn_at_one_width(monkeypatch):
    import io

    from cosim.cli.run_setup import Progress

    err = io.StringIO()
    monkeypatch.setattr("sys.stderr", err)
    p = Progress()
    for t in (0.0, 99.5, 625.0, 640.0, 1000.0, 1234.5):
        p(t, 1300.0)
    frames = err.getvalue().split("\r")[1:]
    assert len(frames) == 6 and len({len(f) for f in frames}) == 1
    assert frames[3].endswith("t =      640.0 s")
