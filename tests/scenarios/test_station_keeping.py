"""Station keeping 1.4 m above the seabed at 6000 m against the current, with the C QP
allocation and with the Python pseudo-inverse behind the same contract."""

import numpy as np
import pytest
from conftest import REPO

import cosim
from cosim.cli.build import pack_scenario


@pytest.mark.parametrize("scenario", ["station_keeping", "station_keeping_pinv"])
def test_station_keeping_holds_within_a_decimetre(tmp_path, product_fmus, scenario):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / scenario, fmu_dir, tmp_path / f"{scenario}.ssp")
    res = cosim.simulate(ssp, stop_time=90.0, seed=2)
    x, y, z = (res[f"hydrodynamics.eta.{a}"] for a in "xyz")
    err = np.sqrt(x**2 + y**2 + (z - 5998.6) ** 2)
    assert np.sqrt(np.mean(err[-300:] ** 2)) < 0.10
    assert res["dvl.valid"][-100:].all()
    assert np.abs(res["hydrodynamics.eta.psi"]).max() < np.radians(2.0)
