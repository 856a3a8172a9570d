"""Reading ``ssc:Unit`` definitions."""

from __future__ import annotations

from lxml import etree

from ..errors import SspError
from ..units import BASE_UNITS, Unit
from .xml import NS

__all__ = ["read_units"]


def read_units(units_el: etree._Element | None, file: str) -> tuple[Unit, ...]:
    """Read the ``ssc:Unit`` children of an ``ssd:Units``/``ssv:Units`` element."""
    if units_el is None:
        return ()
    out = []
    for u in units_el.iterfind("ssc:Unit", NS):
        name = u.get("name")
        bu = u.find("ssc:BaseUnit", NS)
        if not name or bu is None:
            raise SspError(f"A Unit in '{file}' lacks its name or its BaseUnit element.")
        try:
            exps = tuple(int(bu.get(b, "0")) for b in BASE_UNITS)
            out.append(Unit(name, exps, float(bu.get("factor", "1")), float(bu.get("offset", "0"))))
        except ValueError as e:
            raise SspError(f"Unit '{name}' in '{file}' has a non-numeric BaseUnit attribute.") from e
    return tuple(out)
