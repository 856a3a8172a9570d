"""The mission at full ocean depth: scenarios/challenger.ssp at the Challenger Deep, the same
parameter set at 6000, 8000 and 10 000 m, and the 6000 m-rated recovery vehicle sent deeper.

Each is a whole mission (about 35 s): surface to basket, the starfish at a fixed site."""

import json

import numpy as np
import pytest
from conftest import REPO

from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.observers.mcap import read_mcap


def _run(tmp_path, product_fmus, scenario, *params):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / scenario, fmu_dir, tmp_path / f"{scenario}.ssp")
    out = tmp_path / "run.mcap"
    args = ["--quiet", "run", str(ssp), "--seed", "1", "-o", str(out)]
    for p in params:
        args += ["--param", p]
    assert main(args) == 0
    return read_mcap(out), json.loads((tmp_path / "run.summary.json").read_text())


def _never_below_the_seabed(rec, seafloor):
    h = rec.channels["hydrodynamics"].values
    keel = np.asarray(h["eta.z"]) + 0.45 * np.cos(np.asarray(h["eta.phi"])) * np.cos(
        np.asarray(h["eta.theta"])
    )
    assert keel.max() < seafloor + 0.1  # at most the sediment's give


@pytest.mark.parametrize("depth", [None, 6000.0, 8000.0, 10000.0])
def test_the_full_depth_vehicle_succeeds_from_6000_m_to_the_challenger_deep(tmp_path, product_fmus, depth):
    params = [] if depth is None else [f"ocean.seafloor_depth={depth}"]
    rec, s = _run(tmp_path, product_fmus, "challenger", *params)
    seafloor = 10935.0 if depth is None else depth
    assert s["success"], s["failure"]
    assert s["max_depth_m"] == pytest.approx(seafloor - 1.0, abs=2.0)  # hovering 1 m above it
    _never_below_the_seabed(rec, seafloor)
    # the recovery mission's bars
    assert s["station_keeping_rms_m"] <= 0.10
    assert s["ee_error_pregrasp_m"] <= 0.02
    assert s["object_final_position_error_m"] <= 0.05 and s["object_in_basket"]
    # at bottom lock, as far off as the last USBL fixes let it be (its own 3 sigma)
    assert s["ins_error_at_bottom_lock_sigmas"] < 3.0
    assert s["seabed_contacts"] == []
    # the gauge (137.9 MPa) never saturated; the foam's margin stayed positive
    assert all(rec.channels["pressure_sensor"].values["valid"])
    assert min(rec.channels["compression"].values["foam_margin"]) > 0


def test_the_6000_m_vehicle_sent_to_8000_m_stops_naming_its_pressure_gauge(tmp_path, product_fmus):
    # the recovery vehicle's 70 MPa gauge saturates near 6900 m: flagged, not fused, and the
    # mission stops before flying on an unaided depth near the seabed (never below it)
    rec, s = _run(tmp_path, product_fmus, "recovery", "ocean.seafloor_depth=8000")
    assert not s["success"]
    assert s["failure"]["code"] == 105 and "pressure sensor" in s["failure"]["reason"]
    valid = np.asarray(rec.channels["pressure_sensor"].values["valid"])
    assert valid[0] and not valid[-1]
    _never_below_the_seabed(rec, 8000.0)
