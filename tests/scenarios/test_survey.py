"""One survey leg (``scenarios/survey``): 3 m above the seabed at 6000 m the vehicle runs a
lane until the camera finds the starfish 8 m ahead; the run stops at the detection."""

import json

import numpy as np
from conftest import REPO

from components.frames import rotation
from components.mission import Phase
from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.observers.mcap import read_mcap


def test_the_survey_leg_ends_at_a_detection_placed_within_a_few_centimetres(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "survey", fmu_dir, tmp_path / "survey.ssp")
    out = tmp_path / "survey.mcap"
    assert main(["--quiet", "run", str(ssp), "--seed", "2", "-o", str(out)]) == 0
    s = json.loads((tmp_path / "survey.summary.json").read_text())
    assert s["stop_reason"] == "stop-when camera.detected"
    rec = read_mcap(out)
    cam, hyd, arm, m = (rec.channels[c] for c in ("camera", "hydrodynamics", "arm", "mission"))
    assert bool(cam.values["detected"][-1]) and not np.asarray(cam.values["detected"][:-1]).any()
    assert int(m.values["phase"][-1]) == Phase.SURVEY  # the mission sees it in the next step
    # the starfish comes into view when the vehicle has run ~6.5 of the 8 m at 0.4 m/s
    assert 15.0 < cam.time[-1] < 35.0
    eta = np.array([hyd.values[f"eta.{a}"][-1] for a in ("x", "y", "z", "phi", "theta", "psi")])
    obj = np.array([arm.values[f"object.{a}"][-1] for a in "xyz"])
    truth = rotation(*eta[3:]).T @ (obj - eta[:3])
    est = np.array([cam.values[f"target_body.{a}"][-1] for a in "xyz"])
    assert np.linalg.norm(est[:2] - truth[:2]) < 0.10  # at the frame's edge, pitched, moving
