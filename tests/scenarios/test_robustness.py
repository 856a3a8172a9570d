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


def test_recovery_seed_11_keeps_its_starfish_through_the_stow(ssps, tmp_path):
    """Seed 11 failed at c54af15 with code 103 in stow: the vehicle heaved as the arm folded and
    the starfish went through the basket's floor (tests/components/test_arm_physics.py holds
    the mechanism; this holds the seed)."""
    out = tmp_path / "s11.mcap"
    assert main(["--quiet", "run", str(ssps["recovery"]), "--seed", "11", "-o", str(out)]) == 0
    s = json.loads(out.with_suffix(".summary.json").read_text())
    assert s["success"], s["failure"]
    assert s["object_in_basket"] and s["object_final_position_error_m"] < 0.03
