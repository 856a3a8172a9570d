import math

import pytest

from cosim.units import BUILTIN_UNITS, Conversion, Unit, UnitRegistry, convert


def test_degc_to_kelvin_applies_offset():
    c = convert(BUILTIN_UNITS["degC"], BUILTIN_UNITS["K"])
    assert c(0.0) == pytest.approx(273.15)
    assert c(-273.15) == pytest.approx(0.0, abs=1e-12)


def test_kelvin_to_degc_is_inverse():
    to_c = convert(BUILTIN_UNITS["K"], BUILTIN_UNITS["degC"])
    to_k = convert(BUILTIN_UNITS["degC"], BUILTIN_UNITS["K"])
    for x in (-40.0, 0.0, 21.5, 100.0):
        assert to_c(to_k(x)) == pytest.approx(x, abs=1e-12)


def test_degf_to_degc_at_known_points():
    c = convert(BUILTIN_UNITS["degF"], BUILTIN_UNITS["degC"])
    assert c(32.0) == pytest.approx(0.0, abs=1e-12)
    assert c(212.0) == pytest.approx(100.0)
    assert c(-40.0) == pytest.approx(-40.0)


def test_scale_conversions():
    reg = UnitRegistry()
    assert reg.conversion("bar", "Pa")(1.0) == pytest.approx(1e5)
    assert reg.conversion("rpm", "rad/s")(60.0) == pytest.approx(2 * math.pi)
    assert reg.conversion("%", "1")(50.0) == pytest.approx(0.5)
    assert reg.conversion("MPa", "dbar")(61.3) == pytest.approx(6130.0)


def test_different_dimensions_do_not_convert():
    reg = UnitRegistry()
    assert reg.conversion("m", "s") is None
    assert reg.conversion("rpm", "Hz") is None  # rad/s vs 1/s: the radian exponent differs
    with pytest.raises(ValueError):
        convert(BUILTIN_UNITS["K"], BUILTIN_UNITS["Pa"])


def test_missing_unit_passes_unchanged_and_unknown_names_do_not_convert():
    reg = UnitRegistry()
    assert reg.conversion(None, "K").is_identity
    assert reg.conversion("furlong", "furlong").is_identity
    assert reg.conversion("furlong", "m") is None


def test_document_definitions_override_builtins():
    weird = Unit.from_base("bar", 2.0, kg=1, m=-1, s=-2)
    reg = UnitRegistry.of([weird])
    assert reg.conversion("bar", "Pa")(1.0) == 2.0


def test_conversion_composition_is_affine_composition():
    a, b = Conversion(2.0, 1.0), Conversion(3.0, -4.0)
    for x in (-1.0, 0.0, 2.5):
        assert a.then(b)(x) == pytest.approx(b(a(x)))
