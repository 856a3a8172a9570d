"""The descent scenario: four FMUs coupled; the vehicle sinks at the speed its net weight and
quadratic damping predict, and drifts with the current."""

import math

import numpy as np
from conftest import REPO

import cosim
from cosim.cli.build import pack_scenario
from cosim.observers import read_mcap


def test_descent_speed_matches_net_weight_and_damping(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "descent", fmu_dir, tmp_path / "descent.ssp")
    out = tmp_path / "descent.mcap"
    res = cosim.simulate(ssp, stop_time=300.0, seed=1, output=out)
    assert res.result.success
    w = res["hydrodynamics.nu.w"]
    t = res["hydrodynamics.time"]
    net = np.interp(t, res["compression.time"], res["compression.net"])
    rho = np.interp(t, res["ocean.time"], res["ocean.rho"])
    late = t > 200
    dl, dq = 80.0, 300.0 * rho[late] / 1025.0
    f = -net[late]
    w_expected = (-dl + np.sqrt(dl * dl + 4 * dq * f)) / (2 * dq)
    np.testing.assert_allclose(w[late], w_expected, rtol=0.01)
    assert w[late].mean() > 0.7  # realistic for hadal vehicles: 0.7-1.25 m/s
    z = res["hydrodynamics.eta.z"]
    assert z[-1] > 200.0
    assert math.hypot(res["hydrodynamics.eta.x"][-1], res["hydrodynamics.eta.y"][-1]) > 10.0  # drifted
    rec = read_mcap(out)
    assert set(rec.channels) == {
        "ocean",
        "compression",
        "thrusters",
        "hydrodynamics",
        "imu",
        "dvl",
        "pressure_sensor",
        "ins",
    }
    # no bottom lock on the way down; the INS follows the depth, and drifts horizontally
    # within what its covariance says (free-inertial, levelled against the AHRS)
    assert not res["dvl.valid"].any()
    ins_t = res["ins.time"]
    z_true = np.interp(ins_t, t, z)
    assert np.abs(res["ins.eta_hat.z"] - z_true)[-100:].max() < 1.5
    n_err = res["ins.eta_hat.x"][-1] - np.interp(ins_t[-1], t, res["hydrodynamics.eta.x"])
    assert abs(n_err) < 3 * res["ins.sigma.n"][-1]


def test_ocean_and_compression_at_1_hz_are_converged(tmp_path, product_fmus):
    """Justify the slow rate of the slowly varying parts.

    1 Hz instead of 10 Hz changes the position after 300 s of descent by under 5 cm,
    0.1 % of the 70 m drift (turbulence off: its random sequence depends on the step
    by construction).
    """
    from cosim.execution import Execution, RunOptions
    from cosim.observers import MemoryRecorder

    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "descent", fmu_dir, tmp_path / "descent.ssp")
    ends = []
    for step in (1.0, 0.1):
        mem = MemoryRecorder()
        opts = RunOptions(
            stop_time=300.0,
            seed=1,
            component_steps={"ocean": step, "compression": step},
            params={"ocean.turbulence_sigma": 0.0},
        )
        with Execution(cosim.load(ssp), opts, [mem]) as ex:
            ex.run()
        _, v = mem.component("hydrodynamics")
        ends.append(np.array([v["eta.x"][-1], v["eta.y"][-1], v["eta.z"][-1]]))
    assert np.max(np.abs(ends[0] - ends[1])) < 0.05
