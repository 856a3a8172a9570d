"""The allocation C FMU against its CasADi function, without Python; the pseudo-inverse FMU
behind the same contract; the vehicle-controller FMU against its component."""

import subprocess
import zipfile

import numpy as np
import pytest
from conftest import REPO
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from components.allocation import qp_function
from components.control import VehicleController
from components.thrusters import Thrusters
from fmus_src.common.c_fmu import compile_shared

TAU = ["tau.X", "tau.Y", "tau.Z", "tau.K", "tau.M", "tau.N"]
W = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 1.0])


def run_allocation(fmu, tau):
    start = dict(zip(TAU, tau, strict=True))
    res = simulate_fmu(
        str(fmu),
        stop_time=0.1,
        step_size=0.1,
        start_values=start,
        output=[f"thrust_sp[{i}]" for i in range(1, 9)],
    )
    return np.array([res[f"thrust_sp[{i}]"][-1] for i in range(1, 9)])


@pytest.mark.parametrize("name", ["allocation", "allocation_pinv", "vehicle_controller"])
def test_model_descriptions_are_valid(product_fmus, name):
    assert validate_fmu(str(product_fmus[name])) == []


def test_c_allocation_fmu_equals_the_casadi_function(product_fmus):
    qp = qp_function(Thrusters().matrix)
    rng = np.random.default_rng(3)
    for _ in range(10):
        tau = rng.uniform(-400, 400, 6) * np.array([1, 1, 1, 0.05, 0.05, 0.3])
        ref = np.asarray(qp(tau, W, 1e-3, -112.0, 150.0, np.zeros(8))).ravel()
        np.testing.assert_allclose(run_allocation(product_fmus["allocation"], tau), ref, rtol=0, atol=1e-9)


def test_c_allocation_fmu_runs_with_no_python(product_fmus, tmp_path):
    with zipfile.ZipFile(product_fmus["allocation"]) as zf:
        zf.extract("binaries/linux64/allocation.so", tmp_path)
    lib = tmp_path / "binaries/linux64/allocation.so"
    assert "python" not in subprocess.run(["ldd", str(lib)], capture_output=True, text=True).stdout.lower()
    harness = compile_shared(
        [REPO / "tests/fmus/c/fmu_harness.c"], tmp_path / "harness", link=["-ldl"], executable=True
    )
    tau = [120.0, -30.0, 80.0, 0.0, 0.0, 15.0]
    env = {"PATH": "/usr/bin:/bin"}  # no Python on the path, nothing Python in the process
    proc = subprocess.run([str(harness), str(lib), *map(str, tau)], capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    f = np.array([float(x) for x in proc.stdout.split()])
    np.testing.assert_allclose(Thrusters().matrix @ f, tau, atol=1e-6)


def test_pseudo_inverse_fmu_honours_the_same_contract(product_fmus):
    tau = np.array([60.0, 20.0, -40.0, 0.0, 0.0, 10.0])
    b = Thrusters().matrix
    for name in ("allocation", "allocation_pinv"):
        f = run_allocation(product_fmus[name], tau)
        np.testing.assert_allclose(b @ f, tau, atol=1e-6)


def test_vehicle_controller_fmu_matches_component(product_fmus):
    start = {"wp.x": 10.0, "wp.psi": 1.0, "eta_hat.z": 2.0, "ff.Z": 20.0}
    res = simulate_fmu(
        str(product_fmus["vehicle_controller"]),
        stop_time=1.0,
        step_size=0.1,
        start_values=start,
        output=["tau.X", "tau.Y", "tau.Z", "tau.N"],
    )
    c = VehicleController()
    for _ in range(10):
        tau = c.step(np.array([10.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0, 0.0]), 0.1, 20.0)
    assert res["tau.X"][-1] == pytest.approx(tau[0], rel=1e-12)
    assert res["tau.Z"][-1] == pytest.approx(tau[2], rel=1e-12)
    assert res["tau.N"][-1] == pytest.approx(tau[5], rel=1e-12)


def test_arm_controller_fmu_matches_component_and_flags_unreachable_targets(product_fmus):
    from components.arm_control import ArmController

    start = {
        "mode": 1,
        "target.x": 0.9,
        "target.y": 0.2,
        "target.z": 0.8,
        "q[1]": 0.0,
        "q[2]": -1.2,
        "q[3]": -2.6,
    }
    res = simulate_fmu(
        str(product_fmus["arm_controller"]),
        stop_time=2.0,
        step_size=0.1,
        start_values=start,
        output=["q_des[1]", "q_des[2]", "q_des[3]", "reachable"],
    )
    c = ArmController()
    c.reset(np.array([0.0, -1.2, -2.6]))
    c.set_target(np.array([0.9, 0.2, 0.8]))
    for _ in range(20 * 10):
        c.step(np.array([0.0, -1.2, -2.6]), np.zeros(3), 0.01)
    np.testing.assert_allclose([res[f"q_des[{j}]"][-1] for j in (1, 2, 3)], c.q_des, rtol=1e-12)
    assert res["reachable"][-1]
    far = simulate_fmu(
        str(product_fmus["arm_controller"]),
        stop_time=0.3,
        step_size=0.1,
        start_values={**start, "target.x": 3.0},
        output=["reachable", "q_des[1]"],
    )
    assert not far["reachable"][-1] and np.isfinite(far["q_des[1]"]).all()


def test_mission_fmu_runs_the_state_machine_and_times_out(product_fmus):
    res = simulate_fmu(
        str(product_fmus["mission"]),
        stop_time=10.0,
        step_size=0.1,
        start_values={"eta_hat.z": 5950.0, "altitude": 50.0, "altitude_valid": True, "init_time": 1.0},
        output=["phase", "release_weight", "wp.z"],
    )
    assert list(dict.fromkeys(res["phase"])) == [0, 1, 2]  # init, descent, approach (seabed in range)
    assert res["release_weight"][-1]
    # towards the survey altitude above the DVL's seabed, at the approach rate (0.5 m/s)
    t_approach = res["time"][list(res["phase"]).index(2)]
    expected = min(5950.0 + 0.5 * (10.0 - t_approach), 5950.0 + 50.0 - 3.0)
    assert res["wp.z"][-1] == pytest.approx(expected, abs=0.06)
