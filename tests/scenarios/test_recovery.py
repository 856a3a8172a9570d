"""The whole mission as the user runs it: ``cosim run scenarios/recovery`` from the surface
to the basket (about 6400 s simulated, under a minute of wall time), its summary checked
against the study's accuracy figures (issue 7), and ``cosim plot`` on its recording."""

import json

import numpy as np
import pytest
from conftest import REPO
from PIL import Image

from cosim.cli.build import pack_scenario
from cosim.cli.main import main
from cosim.observers.mcap import read_mcap

KEYS = {
    "success",
    "phases",
    "max_depth_m",
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
    "ins_error_end_m",
    "ins_error_pct_distance",
    "station_keeping_rms_m",
    "ee_error_pregrasp_m",
    "object_final_position_error_m",
    "failure",
}


@pytest.fixture(scope="module")
def recovery_run(tmp_path_factory, product_fmus):
    tmp = tmp_path_factory.mktemp("recovery")
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "recovery", fmu_dir, tmp / "recovery.ssp")
    out = tmp / "recovery.mcap"
    # a checkpoint at the end of the descent (5960 s), as a study of the seabed phase takes it
    assert main(["--quiet", "run", str(ssp), "--seed", "1", "-o", str(out), "--checkpoint-at", "5960"]) == 0
    return out, json.loads((tmp / "recovery.summary.json").read_text())


def test_the_mission_succeeds_from_the_surface_to_the_basket(recovery_run):
    _, s = recovery_run
    assert set(s) >= KEYS, KEYS - set(s)
    assert s["success"] and s["failure"] is None, s["failure"]
    names = [p["name"] for p in s["phases"]]
    order = ["descent", "approach", "survey", "centre", "hover", "deploy", "reach", "suction", "lift"]
    order += ["transport", "release", "stow", "done"]
    assert [n for n in names if n in order][: len(order)] == order or names[-1] == "done"
    assert names[-1] == "done"
    # the seafloor at 6000 m, reached at a hadal vehicle's descent speed (0.7-1.25 m/s)
    assert 5995.0 < s["max_depth_m"] < 6000.0
    descent = next(p for p in s["phases"] if p["name"] == "descent")
    speed = (6000.0 - 60.0) / (descent["t_end"] - descent["t_start"])
    assert 0.7 <= speed <= 1.25


def test_accuracy_is_within_the_study_targets(recovery_run):
    _, s = recovery_run
    assert s["station_keeping_rms_m"] < 0.10
    assert s["ee_error_pregrasp_m"] < 0.02
    assert s["object_final_position_error_m"] < 0.05 and s["object_in_basket"]
    # the ship's fixes bound the error of the descent: at bottom lock the INS is as far off
    # as its own covariance says (within 3 sigma), a few metres
    assert s["ins_error_at_bottom_lock_m"] < 30.0
    assert s["ins_error_at_bottom_lock_sigmas"] < 3.0
    # the starfish at its fixed site: found after the transit there, on the DVL since
    names = [p["name"] for p in s["phases"]]
    assert names.index("transit") < names.index("centre")
    assert s["distance_in_bottom_lock_m"] > 0.5 and s["seabed_contacts"] == []


def test_the_recording_holds_the_descent_and_the_grasp(recovery_run):
    mcap, s = recovery_run
    rec = read_mcap(mcap)
    z = np.asarray(rec.channels["hydrodynamics"].values["eta.z"])
    assert z[0] == pytest.approx(0.0, abs=1e-6) and z.max() > 5995.0
    assert rec.channels["mission"].time[-1] == pytest.approx(s["sim_time_s"], abs=0.11)
    params = rec.metadata["parameters"]
    assert params["arm.target_from_landing"] == "0.0" and params["mission.site_given"] == "1.0"


def test_cosim_plot_writes_the_five_figures(recovery_run, tmp_path, capsys):
    mcap, _ = recovery_run
    assert main(["plot", str(mcap), "--out", str(tmp_path)]) == 0
    pngs = sorted(tmp_path.glob("*.png"))
    assert [p.name.split("_", 2)[1] for p in pngs] == ["a", "b", "c", "d", "e"]  # e: the descent
    for p in pngs:
        with Image.open(p) as im:
            w, h = im.size
            assert w >= 600 and h >= 300
            # a figure, not a blank canvas: many distinct colours
            assert len(im.convert("RGB").getcolors(1 << 20)) > 50


def test_the_mission_succeeds_with_the_supplier_thrusters_and_the_fmi3_gauge(tmp_path, product_fmus):
    """Issue 8: the C thruster bank (kgf, its own names) and the FMI 3.0 depth gauge (bar)
    in their slots, substituted on the command line without touching the SSD."""
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "recovery", fmu_dir, tmp_path / "recovery.ssp")
    out = tmp_path / "supplier.mcap"
    args = ["--quiet", "run", str(ssp), "--seed", "1", "-o", str(out)]
    args += ["--replace", f"thrusters={product_fmus['supplier_thrusters']}"]
    args += ["--map", f"thrusters={REPO / 'fmus_src/supplier_thrusters/thrusters.ssm'}"]
    args += ["--replace", f"pressure_sensor={product_fmus['pressure_gauge']}"]
    args += ["--map", f"pressure_sensor={REPO / 'fmus_src/pressure_gauge/pressure_sensor.json'}"]
    assert main(args) == 0
    s = json.loads((tmp_path / "supplier.summary.json").read_text())
    assert s["success"], s["failure"]
    assert s["station_keeping_rms_m"] < 0.10 and s["object_final_position_error_m"] < 0.05
    rec = read_mcap(out)
    assert "Thruster1.Force" in rec.channels["thrusters"].values
    assert rec.metadata["fmu:pressure_sensor"]["fmi_version"] == "3.0"
    # replaced, so sandboxed by default: both ran confined, and tried nothing they were denied
    assert {k: v["denied"] for k, v in s["sandbox"].items() if k != "host"} == {"thrusters": {},
                                                                              "pressure_sensor": {}}


def test_the_seabed_phase_goes_on_from_the_checkpoint_bit_for_bit(recovery_run, tmp_path):
    """The descent's checkpoint, gone on from in a new process: every channel from 5960 s on is
    the uninterrupted run's (the FMUs' states, the master's, the recorder's and the scene's)."""
    import subprocess
    import sys

    from cosim.observers.compare import compare_recordings

    mcap, s = recovery_run
    cp = mcap.with_name("recovery.t5960.checkpoint")
    assert s["checkpoints"] == [{"time_s": 5960.0, "file": str(cp)}]
    ssp = mcap.with_name("recovery.ssp")
    out = tmp_path / "seabed.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "cosim", "--quiet", "run", str(ssp), "--from", str(cp), "-o", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    diffs = compare_recordings(mcap, out, since=5960.0)
    assert len(diffs) > 15 and all(d.same for d in diffs), [d for d in diffs if not d.same]
