"""The arm physics FMU: a valid model description, the static wrench of the component,
two instances in one process, setpoints reached through the FMI interface."""

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from components.arm_physics import ArmPhysics

TAU = ["tau_arm.X", "tau_arm.Y", "tau_arm.Z", "tau_arm.K", "tau_arm.M", "tau_arm.N"]


def test_model_description_is_valid(product_fmus):
    assert validate_fmu(str(product_fmus["arm"])) == []


def test_stowed_wrench_equals_the_component(product_fmus):
    res = simulate_fmu(
        str(product_fmus["arm"]),
        stop_time=3.0,
        step_size=0.1,
        start_values={"rho": 1054.9, "eta.z": 6000.0 - 2.0},
        output=[*TAU, "quiescent"],
    )
    a = ArmPhysics()
    try:
        for _ in range(30):
            a.step(0.1, np.array(a.q0), np.zeros(3), False, np.array([0, 0, 5998.0, 0, 0, 0]), 1054.9, 9.81)
        np.testing.assert_allclose([res[n][-1] for n in TAU], a.wrench, rtol=1e-9, atol=1e-9)
    finally:
        a.close()
    assert res["quiescent"][-1]
    assert res["tau_arm.Z"][-1] > 0  # the arm is heavy in water


def _instance(fmu, tmp, name):
    md = read_model_description(str(fmu))
    unzip = extract(str(fmu), unzipdir=str(tmp / name))
    s = FMU2Slave(
        guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
    )
    s.instantiate(loggingOn=True)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def test_two_instances_are_independent_and_track_setpoints(product_fmus, tmp_path):
    a, vr = _instance(product_fmus["arm"], tmp_path, "a")
    b, _ = _instance(product_fmus["arm"], tmp_path, "b")
    try:
        q_a = [0.4, 0.3, -1.6]
        a.setReal([vr[f"q_des[{j}]"] for j in (1, 2, 3)], q_a)
        t = 0.0
        for _ in range(50):
            a.doStep(t, 0.1)
            b.doStep(t, 0.1)
            t += 0.1
        qa = a.getReal([vr[f"q[{j}]"] for j in (1, 2, 3)])
        qb = b.getReal([vr[f"q[{j}]"] for j in (1, 2, 3)])
        np.testing.assert_allclose(qa, q_a, atol=0.02)
        np.testing.assert_allclose(qb, [0.0, -1.2, -2.6], atol=0.02)  # b stayed stowed
    finally:
        for s in (a, b):
            s.terminate()
            s.freeInstance()
