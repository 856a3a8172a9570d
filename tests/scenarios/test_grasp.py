"""The grasp scenario at 6000 m (all mission FMUs in the loop): the camera finds the
starfish on a survey lane, the vehicle hovers over it, the arm reaches the pre-grasp
point and seals the cup on it. Holding it through the lift and the transport to the
basket is not solved yet (the seal is lost within a second); this test stops at the seal."""

import numpy as np
from conftest import REPO

import cosim
from components.frames import rotation
from components.mission import Phase
from cosim.cli.build import pack_scenario

SEABED = 6000.0
TARGET = np.array([8.0, 0.2])


def test_survey_detect_hover_reach_and_grasp(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path / "grasp.ssp")
    res = cosim.simulate(ssp, stop_time=115.0, seed=1)
    phase = res["mission.phase"]
    reached = set(np.unique(phase).astype(int))
    for p in (Phase.SURVEY, Phase.CENTRE, Phase.HOVER, Phase.DEPLOY, Phase.REACH, Phase.SUCTION):
        assert p in reached, f"phase {Phase.NAMES[p]} never reached: {sorted(reached)}"
    # no failure before the seal
    assert not (phase[: int(np.argmax(phase == Phase.SUCTION))] == Phase.FAILED).any()

    # the camera's estimate of the starfish in the vehicle frame, against the truth, while hovering
    eta = np.stack([res[f"hydrodynamics.eta.{a}"] for a in ("x", "y", "z", "phi", "theta", "psi")], axis=1)
    obj = np.stack([res[f"arm.object.{a}"] for a in "xyz"], axis=1)
    est = np.stack([res[f"camera.target_body.{a}"] for a in "xyz"], axis=1)
    hover = np.nonzero((phase == Phase.HOVER) & res["camera.detected"].astype(bool))[0]
    assert len(hover) > 50
    truth = np.array([rotation(*eta[k, 3:]).T @ (obj[k] - eta[k, :3]) for k in hover])
    horizontal = np.linalg.norm(est[hover, :2] - truth[:, :2], axis=1)
    assert np.percentile(horizontal, 95) < 0.05

    # the end effector at the pre-grasp point when the mission moved on to the reach
    k = int(np.argmax(phase == Phase.REACH)) - 1
    ee = np.array([res[f"arm.ee_body.{a}"][k] for a in "xyz"])
    target = np.array([res[f"mission.arm_target.{a}"][k] for a in "xyz"])
    assert np.linalg.norm(ee - target) < 0.02

    # sealed on the starfish, which had not moved from where the scenario put it
    assert res["arm.grasped"].any()
    assert np.linalg.norm(obj[0, :2] - TARGET) < 1e-3
