"""A campaign on the grasp scenario (the shape of a user's first campaign): one varied
parameter x seeds x a fault file, on two workers; the mission's metrics become columns."""

import pytest
from conftest import REPO

from cosim.campaign import load_campaign, read_results, run
from cosim.cli.build import pack_scenario
from cosim.errors import InputError

pytest.importorskip("pyarrow")


@pytest.fixture(scope="module")
def grasp(product_fmus, tmp_path_factory):
    fmu_dir = next(iter(product_fmus.values())).parent
    return pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path_factory.mktemp("cg") / "grasp.ssp")


def test_grasp_campaign_with_a_fault_file(tmp_path, grasp):
    f = tmp_path / "c.toml"
    f.write_text(
        f'system = "{grasp.as_posix()}"\nseeds = [1, 2]\n'
        '[parameters]\n"ocean.current_deep" = [0.05]\n'
        f'[faults]\nfiles = ["{(REPO / "scenarios/faults/stuck_thruster.json").as_posix()}"]\n'
    )
    c = load_campaign(f)
    base = tmp_path / "nominal.toml"
    base.write_text(
        f'system = "{grasp.as_posix()}"\nseeds = [1, 2]\n[parameters]\n"ocean.current_deep" = [0.05]\n'
    )
    rows = read_results(run(c, tmp_path / "out", workers=2, progress=False)).to_pylist()
    nominal = read_results(run(load_campaign(base), tmp_path / "nom", workers=2, progress=False)).to_pylist()
    assert len(rows) == len(nominal) == 2
    for r in nominal:
        assert r["success"], r["failure"]
        assert r["phase_reached"] == "done" and r["failure_code"] is None
        assert r["ocean.current_deep"] == 0.05
        assert 0 < r["station_keeping_rms_m"] < 0.1  # the grasp test's bound on station keeping
        assert r["ee_error_pregrasp_m"] < 0.01
        assert 5990 < r["max_depth_m"] < 6000
    for r in rows:
        assert r["fault"] == "stuck_thruster.json"
    # the fault changes the run (same seeds): the metrics differ from the nominal ones
    by_seed = {r["seed"]: r for r in nominal}
    assert any(r["station_keeping_rms_m"] != by_seed[r["seed"]]["station_keeping_rms_m"] for r in rows)


def test_a_grasp_value_outside_its_declared_range_is_refused(tmp_path, grasp):
    f = tmp_path / "bad.toml"
    f.write_text(f'system = "{grasp.as_posix()}"\n[parameters]\n"camera.light_half_angle" = [30, 95]\n')
    with pytest.raises(InputError, match=r"camera\.light_half_angle'.*95.*\[1\.0, 89\.0\]"):
        load_campaign(f)
