"""Our scenarios in another master: OSP's libcosim (through libcosimpy) runs grasp.ssp as
packed, reading its standard parts only (component-level parameter sets, OSP step
annotations), and the mission ends with the starfish in the basket."""

import pytest
from conftest import REPO

from cosim.cli.build import pack_scenario

libcosimpy = pytest.importorskip("libcosimpy")


def test_grasp_reaches_done_with_the_starfish_in_the_basket_in_libcosim(tmp_path, product_fmus):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path / "grasp.ssp")
    log_output_level(CosimLogLevel.ERROR)
    # no step size given: libcosim takes it from the SSD's osp:FixedStepAlgorithm annotation
    ex = CosimExecution.from_ssp_file(str(ssp))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    assert len(index) == 15

    def ref(comp, name):
        return next(v.reference for v in ex.slave_variables(index[comp]) if v.name.decode() == name)

    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    # the component-level parameter sets were applied: the vehicle starts 3 m above the seabed
    ex.step(1)
    assert obs.last_real_values(index["hydrodynamics"], [ref("hydrodynamics", "eta.z")])[0] == pytest.approx(
        5997.0, abs=0.1
    )
    finished = ref("mission", "finished")
    t = 0
    while t < 200:  # s; the mission takes ~95 s
        ex.simulate_until(int((t + 10) * 1e9))
        t += 10
        if obs.last_boolean_values(index["mission"], [finished])[0]:
            break
    mission = index["mission"]
    assert obs.last_boolean_values(mission, [finished])[0], f"not finished at t = {t} s"
    assert not obs.last_boolean_values(mission, [ref("mission", "failed")])[0]
    assert obs.last_boolean_values(mission, [ref("mission", "done")])[0]
    assert obs.last_boolean_values(index["arm"], [ref("arm", "in_basket")])[0]
