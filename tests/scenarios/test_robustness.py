"""The mission's reliability, guarded: a handful of grasp seeds as a campaign (the shape of
``make robustness``), and the recovery seeds that once failed, each a regression test.

docs/robustness.md names each failure mode found, its cause and the test that holds it.
"""

import json

import pytest
from conftest import REPO

from cosim.campaign import load_campaign, read_results, run, wilson
from cosim.cli.build import pack_scenario
from cosim.cli.main import main

pytest.importorskip("pyarrow")


@pytest.fixture(scope="module")
def ssps(product_fmus, tmp_path_factory):
    fmu_dir = next(iter(product_fmus.values())).parent
    d = tmp_path_factory.mktemp("robust")
    return {n: pack_scenario(REPO / "scenarios" / n, fmu_dir, d / f"{n}.ssp") for n in ("grasp", "recovery")}


def test_the_grasp_succeeds_for_a_handful_of_seeds(ssps, tmp_path):
    """The robustness study's file, on the grasp (the seabed phase alone): every seed succeeds,
    the starfish in the basket within the study's 5 cm of the drop point."""
    text = (REPO / "scenarios/campaigns/robustness.toml").read_text()
    f = tmp_path / "robustness.toml"
    f.write_text(text.replace('"../recovery.ssp"', json.dumps(str(ssps["grasp"]))))
    c = load_campaign(f)
    c.seeds = [2, 3, 4, 5]
    rows = read_results(run(c, tmp_path / "out", workers=1, progress=False)).to_pylist()
    assert len(rows) == 4
    for r in rows:
        assert r["success"], (r["seed"], r["failure"])
        assert r["object_final_position_error_m"] < 0.05
    lo, _ = wilson(len(rows), len(rows))
    assert lo > 0.5  # (4 of 4: the interval says little; the full study is make robustness)


#: the seeds that once failed, and how (docs/robustness.md)
ONCE_FAILED = {
    11: "c54af15: failure 103 in stow, the starfish through the basket's floor as the vehicle pitched",
    20: "failure 4, centre timed out: the sway integrator frozen outside its band, 0.55 m off",
}


@pytest.mark.parametrize("seed", sorted(ONCE_FAILED))
def test_a_recovery_seed_that_once_failed_succeeds(ssps, tmp_path, seed):
    """Each seed that failed once, on the mission as shipped (the mechanisms are held by
    tests/components/test_arm_physics.py and tests/components/test_control.py)."""
    out = tmp_path / f"s{seed}.mcap"
    assert main(["--quiet", "run", str(ssps["recovery"]), "--seed", str(seed), "-o", str(out)]) == 0
    s = json.loads(out.with_suffix(".summary.json").read_text())
    assert s["success"], (ONCE_FAILED[seed], s["failure"])
    assert s["object_in_basket"] and s["object_final_position_error_m"] < 0.03
