"""The grasp scenario at 6000 m (all mission FMUs in the loop), run as a user runs it
(``cosim run``, which ends it when the mission is finished and writes the summary): the
camera finds the starfish on a survey lane, the vehicle hovers over it, the arm reaches the
pre-grasp point, seals the cup on it, lifts it, carries it to the basket and lets go."""

import itertools
import json

import numpy as np
import pytest
from conftest import REPO

from components.frames import rotation
from components.mission import Phase
from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.observers.mcap import read_mcap

TARGET = np.array([0.75, 0.05])  # just ahead of the start, in view (grasp.ssv)


@pytest.fixture(scope="module")
def grasp_run(tmp_path_factory, product_fmus):
    tmp = tmp_path_factory.mktemp("grasp")
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp / "grasp.ssp")
    out = tmp / "grasp.mcap"
    assert main(["--quiet", "run", str(ssp), "--seed", "1", "-o", str(out)]) == 0
    summary = json.loads((tmp / "grasp.summary.json").read_text())
    return read_mcap(out), summary


def test_the_mission_puts_the_starfish_in_the_basket(grasp_run):
    _, s = grasp_run
    assert s["success"], s["failure"]
    assert s["stop_reason"] == "stop-when mission.finished"
    names = [p["name"] for p in s["phases"]]
    expected = [
        "survey",
        "centre",
        "hover",
        "deploy",
        "reach",
        "suction",
        "lift",
        "transport",
        "release",
        "stow",
        "done",
    ]
    assert [n for n in names if n in expected] == expected
    # the study's accuracy figures (issue 7)
    assert s["station_keeping_rms_m"] < 0.10
    assert s["ee_error_pregrasp_m"] < 0.02
    assert s["object_in_basket"]
    assert s["object_final_position_error_m"] < 0.05
    for p in s["phases"]:
        assert p["t_end"] >= p["t_start"]


def test_camera_places_the_starfish_while_hovering(grasp_run):
    rec, _ = grasp_run
    m, cam, hyd, arm = (rec.channels[c] for c in ("mission", "camera", "hydrodynamics", "arm"))
    phase = np.asarray(m.values["phase"])
    eta = np.stack([hyd.values[f"eta.{a}"] for a in ("x", "y", "z", "phi", "theta", "psi")], axis=1)
    obj = np.stack([arm.values[f"object.{a}"] for a in "xyz"], axis=1)
    est = np.stack([cam.values[f"target_body.{a}"] for a in "xyz"], axis=1)
    hover = np.nonzero((phase == Phase.HOVER) & np.asarray(cam.values["detected"]).astype(bool))[0]
    assert len(hover) > 50
    truth = np.array([rotation(*eta[k, 3:]).T @ (obj[k] - eta[k, :3]) for k in hover])
    horizontal = np.linalg.norm(est[hover, :2] - truth[:, :2], axis=1)
    assert np.percentile(horizontal, 95) < 0.05
    # the starfish had not moved from where the scenario put it until the cup took it
    assert np.linalg.norm(obj[0, :2] - TARGET) < 1e-3


def test_the_held_starfish_follows_the_cup_and_rests_in_the_basket(grasp_run):
    rec, _ = grasp_run
    m, arm = rec.channels["mission"], rec.channels["arm"]
    phase = np.asarray(m.values["phase"])
    ee = np.stack([arm.values[f"ee_body.{a}"] for a in "xyz"], axis=1)
    obj = np.stack([arm.values[f"object_body.{a}"] for a in "xyz"], axis=1)
    held = np.nonzero(np.isin(phase, (Phase.LIFT, Phase.TRANSPORT)))[0]
    assert len(held) > 20
    # glued under the cup face: half the starfish's thickness below it, all the way
    gap = np.linalg.norm(obj[held] - ee[held], axis=1)
    assert gap.max() < 0.03
    # the arm did not swing about while carrying it (the eq. 4 loop is damped): the cup's
    # path is not much longer than the straight legs between the mission's targets
    tgt = np.stack([np.asarray(m.values[f"arm_target.{a}"]) for a in "xyz"], axis=1)[held]
    corners = [ee[held[0]], *(tgt[k] for k in range(len(tgt)) if k == 0 or np.any(tgt[k] != tgt[k - 1]))]
    legs = sum(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(corners))
    path = float(np.sum(np.linalg.norm(np.diff(ee[held], axis=0), axis=1)))
    assert path < 1.5 * legs, (path, legs)
    assert bool(np.asarray(arm.values["in_basket"])[-1])


def test_same_seed_same_bits_another_seed_other_noise(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path / "grasp.ssp")
    runs = {}
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        out = tmp_path / f"{name}.mcap"
        assert (
            main(["--quiet", "run", str(ssp), "--seed", str(seed), "--stop-time", "30", "-o", str(out)]) == 0
        )
        runs[name] = read_mcap(out)
    for comp, ch in runs["a"].channels.items():
        other = runs["b"].channels[comp]
        for var, x in ch.values.items():
            assert np.array_equal(x, other.values[var]), f"{comp}.{var} differs between identical runs"
    # another seed: other sensor noise and turbulence, so other estimates and motion
    assert not np.array_equal(
        runs["a"].channels["imu"].values["f.x"], runs["c"].channels["imu"].values["f.x"]
    )
    assert not np.array_equal(
        runs["a"].channels["ocean"].values["current.n"], runs["c"].channels["ocean"].values["current.n"]
    )
    assert not np.array_equal(
        runs["a"].channels["ins"].values["eta_hat.x"], runs["c"].channels["ins"].values["eta_hat.x"]
    )


def test_the_mission_is_the_same_under_jacobi(tmp_path, product_fmus, grasp_run):
    # every FMU from the previous step's outputs (as OSP's libcosim steps them): the arm
    # tracks its setpoints at their timestamps and eq. 4 acts on the setpoint, so the
    # extra step of delay in every loop leaves the mission and its accuracy as they are
    _, gs = grasp_run
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path / "grasp.ssp")
    out = tmp_path / "jacobi.mcap"
    assert main(["--quiet", "run", str(ssp), "--seed", "1", "--algorithm", "jacobi", "-o", str(out)]) == 0
    s = json.loads((tmp_path / "jacobi.summary.json").read_text())
    assert s["success"], s["failure"]
    assert s["object_in_basket"] and s["object_final_position_error_m"] < 0.05
    assert s["ins_error_end_m"] < 2 * gs["ins_error_end_m"] + 0.02
    assert s["station_keeping_rms_m"] < 0.05 and s["ee_error_pregrasp_m"] < 0.02
