"""The export helper: modelDescription contents, validity and reproducible builds."""

import zipfile

from conftest import REPO
from fmpy.validation import validate_fmu
from lxml import etree

from fmus_src.common.python_fmu import build


def _md(path):
    with zipfile.ZipFile(path) as zf:
        return etree.fromstring(zf.read("modelDescription.xml"))


def test_model_description_has_units_ranges_and_dependencies(fmus):
    md = _md(fmus["thermal_sink"])
    units = {u.get("name"): u.find("BaseUnit").attrib for u in md.iter("Unit")}
    assert units["K"] == {"K": "1"} and units["Pa"] == {"kg": "1", "m": "-1", "s": "-2"}
    reals = {sv.get("name"): sv.find("Real") for sv in md.iter("ScalarVariable")}
    assert all(r.get("unit") for r in reals.values())
    outs = {u.get("index"): u.get("dependencies") for u in md.find("ModelStructure/Outputs")}
    names = [sv.get("name") for sv in md.iter("ScalarVariable")]
    assert outs[str(names.index("T_seen") + 1)] == str(names.index("T_in") + 1)
    src = _md(fmus["thermal_source"])
    assert all(u.get("dependencies") == "" for u in src.find("ModelStructure/Outputs"))


def test_fmus_validate_with_fmpy(fmus):
    for name in ("thermal_sink", "counter", "integrator", "linear"):
        assert validate_fmu(str(fmus[name])) == [], name


def test_build_is_reproducible_and_guid_is_content_hash(tmp_path):
    script = REPO / "tests/fmus/models/counter/counter.py"
    a = build(script, tmp_path / "a", packages=())
    b = build(script, tmp_path / "b", packages=())
    assert a.read_bytes() == b.read_bytes()
    guid = _md(a).get("guid")
    c = build(REPO / "tests/fmus/models/integrator/integrator.py", tmp_path / "c", packages=())
    assert _md(c).get("guid") != guid
