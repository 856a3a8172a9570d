"""The FMI cross-check behaviours: names as written, the stop time reached, early termination,
recoverable and dangerous modelDescription defects, input tables, and the small CLI rules."""

import csv
import json
import math

import numpy as np
import pytest

import cosim
from cosim.cli.main import main
from cosim.errors import ModelDescriptionError


def _rows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_record_exact_names_with_brackets(cfmu, tmp_path):
    fmu = cfmu("bracket", 2)
    out = tmp_path / "b.csv"
    code = main(["run", str(fmu), "--param", "u[1]=1.5", "--record", "u[1]", "-o", str(out)])
    assert code == 0
    header, data = _rows(out)
    assert "u[1]" in header and "u[2]" not in header  # exactly the name, not a character class
    assert data[-1, header.index("u[1]")] == 1.5
    assert data[-1, header.index("outputs[1]")] == 3.0
    # a glob still works, and its brackets match themselves too
    r = cosim.simulate(fmu, record=["bracket.u[*]"])
    assert "bracket.u[1]" in r.arrays and "bracket.u[2]" in r.arrays


def test_stop_time_not_a_multiple_of_the_step_is_reached(cfmu, tmp_path):
    out = tmp_path / "d.csv"
    assert main(["run", str(cfmu("dahlquist", 2, me=False)), "--stop-time", "12.5664", "--step-size", "0.1",
                 "-o", str(out)]) == 0  # fmt: skip
    _header, data = _rows(out)
    assert data[-1, 0] == pytest.approx(12.5664)  # a last, shorter step
    assert data[-2, 0] == pytest.approx(12.5)
    assert data[-1, 1] == pytest.approx(math.exp(-12.5664), rel=1e-6)


def test_fixed_step_fmu_ends_short_with_a_note(cfmu, tmp_path):
    fmu = cfmu("dahlquist", 3, me=False, variable_step=False)
    r = cosim.simulate(fmu, stop_time=1.25, step_size=0.1)
    assert r.result.end_time == pytest.approx(1.2)
    assert r.result.notes and "cannot take a shorter last step" in r.result.notes[0]


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_that_asks_to_terminate_ends_the_run_cleanly(cfmu, tmp_path, version):
    fmu = cfmu(
        "terminator", version, me=False
    )  # co-simulation: Discard + fmi2Terminated / terminateSimulation
    out = tmp_path / f"t{version}.mcap"
    assert main(["run", str(fmu), "--stop-time", "2", "--step-size", "0.1", "-o", str(out)]) == 0
    summary = json.loads(out.with_name(out.stem + ".summary.json").read_text())
    assert summary["success"] is True
    assert summary["stop_reason"] == "terminated by component 'terminator'"
    assert summary["sim_time_s"] == pytest.approx(0.5)


def test_recoverable_model_description_defect_runs_with_a_warning(cfmu, capsys):
    bad = ('name="k" valueReference="2" causality="parameter" variability="fixed"',
           'name="k" valueReference="2" causality="parameter" variability="continuous"')  # fmt: skip
    fmu = cfmu("dahlquist", 2, edit=bad)
    r = cosim.simulate(fmu, params={"dahlquist.k": 2.0})
    assert r["dahlquist.x"][-1] == pytest.approx(math.exp(-20.0), abs=1e-8)
    assert main(["validate", str(fmu), "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert any("illegal" in w["message"] for w in report["warnings"])
    assert main(["validate", str(fmu), "--strict"]) == 1


def test_dangerous_model_description_defects_are_refused(cfmu):
    no_vr = ('name="k" valueReference="2"', 'name="k"')
    with pytest.raises(ModelDescriptionError, match="no valid valueReference"):
        cosim.load(cfmu("dahlquist", 2, edit=no_vr))
    shared = ('name="k" valueReference="2"', 'name="k" valueReference="0"')  # FMI 3.0 has no aliases
    with pytest.raises(ModelDescriptionError, match="same valueReference 0"):
        cosim.load(cfmu("dahlquist", 3, edit=shared))


def test_input_table_with_a_step_applies_the_later_row(cfmu, tmp_path):
    table = tmp_path / "in.csv"
    table.write_text('"time","u","k"\n0,1,0\n0.5,1,0\n0.5,3,2\n1,3,2\n')
    out = tmp_path / "o.csv"
    assert main(["run", str(cfmu("feedthrough", 2, me=False)), "--input", str(table), "--stop-time", "1",
                 "--step-size", "0.1", "-o", str(out)]) == 0  # fmt: skip
    header, data = _rows(out)
    t, y, ky = data[:, 0], data[:, header.index("y")], data[:, header.index("ky")]
    # outputs at t_k+1 come from the inputs held over [t_k, t_k+1]
    assert y[np.isclose(t, 0.5)][0] == 1.0 and y[np.isclose(t, 0.6)][0] == 3.0
    assert ky[np.isclose(t, 0.6)][0] == 2 and ky[np.isclose(t, 0.5)][0] == 0


@pytest.mark.parametrize(
    "argv",
    [["--step-size", "0"], ["--step-size", "-0.1"], ["--interval", "-1"], ["--stop-time", "nan"]],
)
def test_bad_numbers_are_usage_errors(cfmu, argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", str(cfmu("dahlquist", 2)), *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "positive" in err or "finite" in err


def test_debug_after_the_subcommand(cfmu, tmp_path):
    out = tmp_path / "x.csv"
    assert main(["run", str(cfmu("dahlquist", 2)), "--debug", "-o", str(out), "--stop-time", "0.2"]) == 0
    assert (
        main(["--quiet", "run", str(cfmu("dahlquist", 2)), "-q", "-o", str(out), "--stop-time", "0.2"]) == 0
    )


def test_inspect_shows_shortest_values_and_the_file_given(fmus, tmp_path, capsys):
    from support import Comp, make_ssp, ssd_text

    bind = (
        '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
        'name="p"><ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="0.3"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>"
    )
    ssp = make_ssp(tmp_path / "ins", ssd_text("ins", [Comp("lin", "linear", bindings=bind)], []),
                   {"linear": fmus["linear"]})  # fmt: skip
    assert main(["inspect", str(ssp)]) == 0
    out = capsys.readouterr().out
    assert f"({ssp}, SSP 1.0)" in out
    assert "lin.k = 0.3 " in out and "0.29999" not in out
    assert "cosim_" not in out.splitlines()[0]  # not the temporary extraction folder
