"""Physical units and the affine conversion between them.

A unit is defined as in FMI and SSP: exponents of the SI base units (and ``rad``), a
``factor`` and an ``offset``, such that ``value_SI = factor * value + offset``. Two
units convert when their exponents agree; the conversion is ``y = a * x + b``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

__all__ = [
    "BASE_UNITS",
    "Unit",
    "UnitRegistry",
    "Conversion",
    "IDENTITY",
    "BUILTIN_UNITS",
]

#: Base-unit exponent names, in FMI/SSP order.
BASE_UNITS: tuple[str, ...] = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class Unit:
    """A unit: base-unit exponents, factor and offset (``SI = factor * x + offset``)."""

    name: str
    exponents: tuple[int, ...] = (0, 0, 0, 0, 0, 0, 0, 0)
    factor: float = 1.0
    offset: float = 0.0

    @classmethod
    def from_base(cls, name: str, factor: float = 1.0, offset: float = 0.0, **exponents: int) -> Unit:
        """Build a unit from keyword exponents, e.g. ``Unit.from_base("N", kg=1, m=1, s=-2)``."""
        unknown = set(exponents) - set(BASE_UNITS)
        if unknown:
            raise ValueError(f"unknown base units {sorted(unknown)} in unit '{name}'")
        exps = tuple(int(exponents.get(b, 0)) for b in BASE_UNITS)
        return cls(name, exps, float(factor), float(offset))

    def dimension(self) -> str:
        """Return the exponents as a readable product, e.g. ``kg.m.s-2``."""
        parts = [b if e == 1 else f"{b}{e}" for b, e in zip(BASE_UNITS, self.exponents, strict=True) if e]
        return ".".join(parts) or "1"

    def same_dimension(self, other: Unit) -> bool:
        """Whether values of ``self`` and ``other`` can be converted into each other."""
        return self.exponents == other.exponents


@dataclass(frozen=True)
class Conversion:
    """An affine map ``y = a * x + b`` between two units."""

    a: float = 1.0
    b: float = 0.0

    def __call__(self, x: float) -> float:
        """Apply the conversion to one value."""
        return self.a * x + self.b

    def then(self, other: Conversion) -> Conversion:
        """Compose: first ``self``, then ``other``."""
        return Conversion(other.a * self.a, other.a * self.b + other.b)

    @property
    def is_identity(self) -> bool:
        """Whether the map leaves every value unchanged."""
        return self.a == 1.0 and self.b == 0.0

    def __str__(self) -> str:
        if self.is_identity:
            return "y = x"
        if self.b == 0.0:
            return f"y = {self.a:.10g}*x"
        return f"y = {self.a:.10g}*x {'+' if self.b >= 0 else '-'} {abs(self.b):.10g}"


IDENTITY = Conversion()


def _u(name: str, factor: float = 1.0, offset: float = 0.0, **exps: int) -> Unit:
    return Unit.from_base(name, factor, offset, **exps)


_PI = math.pi
#: Units cosim knows without a definition in the SSD or modelDescription.
BUILTIN_UNITS: dict[str, Unit] = {
    u.name: u
    for u in [
        _u("1"),
        _u("-"),
        _u("px"),
        _u("%", 0.01),
        _u("m", m=1),
        _u("km", 1e3, m=1),
        _u("cm", 1e-2, m=1),
        _u("mm", 1e-3, m=1),
        _u("s", s=1),
        _u("ms", 1e-3, s=1),
        _u("min", 60.0, s=1),
        _u("h", 3600.0, s=1),
        _u("Hz", s=-1),
        _u("kg", kg=1),
        _u("g", 1e-3, kg=1),
        _u("K", K=1),
        _u("degC", 1.0, 273.15, K=1),
        _u("degF", 5.0 / 9.0, 273.15 - 32.0 * 5.0 / 9.0, K=1),
        _u("rad", rad=1),
        _u("deg", _PI / 180.0, rad=1),
        _u("rad/s", rad=1, s=-1),
        _u("deg/s", _PI / 180.0, rad=1, s=-1),
        _u("rpm", 2.0 * _PI / 60.0, rad=1, s=-1),
        _u("rad/s2", rad=1, s=-2),
        _u("m/s", m=1, s=-1),
        _u("km/h", 1e3 / 3600.0, m=1, s=-1),
        _u("knot", 1852.0 / 3600.0, m=1, s=-1),
        _u("m/s2", m=1, s=-2),
        _u("m2", m=2),
        _u("m3", m=3),
        _u("L", 1e-3, m=3),
        _u("kg/m3", kg=1, m=-3),
        _u("kg.m2", kg=1, m=2),
        _u("kg/s", kg=1, s=-1),
        _u("kg/m", kg=1, m=-1),
        _u("kg.m2/s", kg=1, m=2, s=-1),
        _u("1/m", m=-1),
        _u("1/s", s=-1),
        _u("1/s2", s=-2),
        _u("N/m", kg=1, s=-2),
        _u("N/(m.s)", kg=1, s=-3),
        _u("N.s/m", kg=1, s=-1),
        _u("N.m/rad", kg=1, m=2, s=-2, rad=-1),
        _u("N.m/(rad.s)", kg=1, m=2, s=-3, rad=-1),
        _u("N.m.s/rad", kg=1, m=2, s=-1, rad=-1),
        _u("N", kg=1, m=1, s=-2),
        _u("kN", 1e3, kg=1, m=1, s=-2),
        _u("N.m", kg=1, m=2, s=-2),
        _u("Nm", kg=1, m=2, s=-2),
        _u("J", kg=1, m=2, s=-2),
        _u("W", kg=1, m=2, s=-3),
        _u("kW", 1e3, kg=1, m=2, s=-3),
        _u("Pa", kg=1, m=-1, s=-2),
        _u("kPa", 1e3, kg=1, m=-1, s=-2),
        _u("MPa", 1e6, kg=1, m=-1, s=-2),
        _u("bar", 1e5, kg=1, m=-1, s=-2),
        _u("dbar", 1e4, kg=1, m=-1, s=-2),
        _u("V", kg=1, m=2, s=-3, A=-1),
        _u("A", A=1),
        _u("m/s/Hz", m=1),
    ]
}


@dataclass
class UnitRegistry:
    """Unit definitions by name: document definitions first, then the built-in table."""

    units: dict[str, Unit] = field(default_factory=dict)

    @classmethod
    def of(cls, *definitions: Iterable[Unit] | Mapping[str, Unit]) -> UnitRegistry:
        """Build a registry from several sources; later sources override earlier ones."""
        reg = cls()
        for d in definitions:
            items = d.values() if isinstance(d, Mapping) else d
            for u in items:
                reg.units[u.name] = u
        return reg

    def lookup(self, name: str | None) -> Unit | None:
        """Return the unit called ``name``, or None when nothing defines it."""
        if name is None or name == "":
            return None
        return self.units.get(name) or BUILTIN_UNITS.get(name)

    def conversion(self, source: str | None, target: str | None) -> Conversion | None:
        """Return the conversion from ``source`` to ``target`` units, or None if impossible.

        Missing units on either side (None or empty) mean "no unit declared": the value
        passes unchanged. Equal names pass unchanged even when undefined.
        """
        if not source or not target or source == target:
            return IDENTITY
        us, ut = self.lookup(source), self.lookup(target)
        if us is None or ut is None or not us.same_dimension(ut):
            return None
        return convert(us, ut)


def convert(source: Unit, target: Unit) -> Conversion:
    """Return the affine conversion from ``source`` to ``target`` (same dimension)."""
    if not source.same_dimension(target):
        raise ValueError(
            f"unit '{source.name}' ({source.dimension()}) does not convert to "
            f"'{target.name}' ({target.dimension()})"
        )
    a = source.factor / target.factor
    b = (source.offset - target.offset) / target.factor
    return Conversion(a, b)
