"""The missions under the new coupling: no algebraic loop in them (so the default master steps
them as before, bit for bit), and the grasp succeeds under ``--algorithm adaptive``."""

import json

from conftest import REPO

import cosim
from cosim.algorithm import component_edges, feedthrough_components
from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.graph import step_order
from cosim.loops import find_loops


def test_the_missions_have_no_algebraic_loops(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    for name in ("recovery", "grasp", "challenger"):
        s = cosim.load(pack_scenario(REPO / "scenarios" / name, fmu_dir, tmp_path / f"{name}.ssp"))
        order, _ = step_order(list(s.components), component_edges(s), feedthrough_components(s))
        assert find_loops(s, order) == []


def test_the_grasp_succeeds_under_the_adaptive_master(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path / "grasp.ssp")
    out = tmp_path / "grasp.mcap"
    assert main(["--quiet", "run", str(ssp), "--algorithm", "adaptive", "--no-scene", "-o", str(out)]) == 0
    summary = json.loads((tmp_path / "grasp.summary.json").read_text())
    assert summary["success"] and summary["stop_reason"] == "stop-when mission.finished"
    assert summary["object_final_position_error_m"] < 0.1  # in the basket
    # every component of the mission is a sampled design (a rate contract): each keeps its rate
    assert summary["adaptive"]["steps"] == summary["steps"]
    assert summary["adaptive"]["min_step"] > 0.0999
