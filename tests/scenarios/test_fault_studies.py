"""Mission fault studies (scenarios/faults/): each fault's consequence, checked against physics."""

import numpy as np
import pytest
from conftest import REPO

import cosim
from components.hydrodynamics import HydroParams
from components.thrusters import Thrusters
from cosim.cli.build import pack_scenario

FAULTS = REPO / "scenarios" / "faults"


@pytest.fixture(scope="module")
def ssp(product_fmus, tmp_path_factory):
    fmu_dir = next(iter(product_fmus.values())).parent
    out = tmp_path_factory.mktemp("fault_studies")
    return lambda name: pack_scenario(REPO / "scenarios" / name, fmu_dir, out / f"{name}.ssp")


def _between(t, a, b):
    return (t >= a - 1e-9) & (t < b - 1e-9)


def test_dvl_dropout_the_ins_dead_reckons(ssp):
    s = ssp("survey")
    nominal = cosim.simulate(s, seed=1, stop_time=22.0)
    faulty = cosim.simulate(s, seed=1, stop_time=22.0, faults=[FAULTS / "dvl_dropout.json"])
    t = faulty["ins.time"]
    drop = _between(t, 5.0, 20.0)
    assert not faulty["ins.dvl_in_use"][drop][1:].any() and faulty["ins.dvl_in_use"][t > 21].all()

    def errors(r):
        tt, th = r["ins.time"], r["hydrodynamics.time"]
        truth = np.array([np.interp(tt, th, r[f"hydrodynamics.eta.{a}"]) for a in "xy"])
        est = np.array([r["ins.eta_hat.x"], r["ins.eta_hat.y"]])
        vel_truth = np.gradient(truth, tt, axis=1)
        vel_est = np.array([r["ins.vel.n"], r["ins.vel.e"]])
        return est - truth, vel_est - vel_truth

    dp, dv = errors(faulty)
    i0, i1 = np.flatnonzero(drop)[[0, -1]]
    # dead reckoning: the position error grows by the integral of the velocity error
    grown = dp[:, i1] - dp[:, i0]
    integral = np.trapezoid(dv[:, i0 : i1 + 1], t[i0 : i1 + 1], axis=1)
    assert np.linalg.norm(grown - integral) < 0.15 * np.linalg.norm(grown) + 0.01
    dp0, _ = errors(nominal)
    assert np.linalg.norm(dp[:, i1]) > 5 * np.linalg.norm(dp0[:, i1])  # without the DVL it drifts
    sigma = np.hypot(faulty["ins.sigma.n"], faulty["ins.sigma.e"])
    assert sigma[i1] > 1.5 * sigma[i0]  # and the filter knows it is less sure


def test_depth_sensor_bias_moves_the_vehicle_by_its_depth_equivalent(ssp):
    s = ssp("station_keeping")
    nominal = cosim.simulate(s, seed=2, stop_time=130.0)
    faulty = cosim.simulate(s, seed=2, stop_time=130.0, faults=[FAULTS / "depth_bias.json"])
    bias_pa = 10_000.0
    rho, g = faulty["ocean.rho"][-1], faulty["ocean.g"][-1]
    dz = bias_pa / (rho * g)  # the pressure bias as metres of this water column
    # the two runs' station-keeping errors differ by a few cm from second to second: the
    # shift is their mean difference over 40 s, long after the bias (at 20 s) has settled
    late = faulty["hydrodynamics.time"] > 90.0
    true_shift = np.mean(faulty["hydrodynamics.eta.z"][late]) - np.mean(nominal["hydrodynamics.eta.z"][late])
    assert true_shift == pytest.approx(-dz, abs=0.03)  # the depth loop holds the biased estimate
    ins_err = faulty["ins.eta_hat.z"][-1] - faulty["hydrodynamics.eta.z"][-1]
    assert ins_err == pytest.approx(dz, abs=0.03)


def test_stuck_thruster_the_others_take_over(ssp):
    s = ssp("station_keeping")
    nominal = cosim.simulate(s, seed=2, stop_time=90.0)
    faulty = cosim.simulate(s, seed=2, stop_time=90.0, faults=[FAULTS / "stuck_thruster.json"])
    t = faulty["thrusters.time"]
    stuck = faulty["thrusters.thrust[3]"][t >= 30.0 - 1e-9]
    assert np.all(stuck == stuck[0])  # the jammed thruster gives the thrust it had at 30 s
    th = Thrusters()

    def wrench(r):
        f = np.array([r[f"thrusters.thrust[{i}]"] for i in range(1, 9)]).T
        return np.array([th.wrench(x) for x in f])

    late = t > 70.0
    w0, w1 = wrench(nominal)[late].mean(axis=0), wrench(faulty)[late].mean(axis=0)
    # the same disturbance is balanced: the wrench delivered is the nominal one (X, Y, Z, N) ...
    assert np.allclose(w1[[0, 1, 2, 5]], w0[[0, 1, 2, 5]], atol=0.5)
    # ... by other thrusts: the healthy thrusters' share changed
    f0 = np.array([nominal[f"thrusters.thrust[{i}]"][late].mean() for i in (1, 2, 4)])
    f1 = np.array([faulty[f"thrusters.thrust[{i}]"][late].mean() for i in (1, 2, 4)])
    assert np.max(np.abs(f1 - f0)) > 0.2
    x, y, z = (faulty[f"hydrodynamics.eta.{a}"] for a in "xyz")
    err = np.sqrt(x**2 + y**2 + (z - 5998.6) ** 2)
    assert np.sqrt(np.mean(err[late] ** 2)) < 0.10


def test_current_surge_during_the_grasp(ssp):
    s = ssp("grasp")
    nominal = cosim.simulate(s, seed=1)
    faulty = cosim.simulate(s, seed=1, faults=[FAULTS / "current_surge.json"])
    phase = faulty["mission.phase"]
    tm = faulty["mission.time"]
    t0 = tm[np.argmax(phase == 7)]  # the surge starts when the arm reaches
    t = faulty["vehicle_controller.time"]

    def tau(r, a, b):
        tt = r["vehicle_controller.time"]
        return r["vehicle_controller.tau.X"][_between(tt, a, b)].mean()

    # the controller pushes against the drag of the surge: D(u) = d_lin u + d_quad |u| u
    p = HydroParams()
    u, rho = 0.25, faulty["ocean.rho"][-1]
    drag = p.linear_damping[0] * u + p.quadratic_damping[0] * (rho / p.rho_ref) * u * u
    change = (tau(faulty, t0 + 14, t0 + 20) - tau(faulty, t0 - 8, t0)) - (
        tau(nominal, t0 + 14, t0 + 20) - tau(nominal, t0 - 8, t0)
    )
    assert change == pytest.approx(-drag, rel=0.25)
    # the mission recovers from it, or fails with a code that names the cause
    ok = faulty["mission.phase"][-1] == 13
    assert ok or faulty["mission.failure"][-1] in (7, 8, 9, 10, 11, 102)
    if ok:
        assert faulty["arm.in_basket"][-1]
    assert len(t) > 0 and nominal["mission.phase"][-1] == 13
