"""SSV parameter sets and SSM parameter mappings."""

from __future__ import annotations

from pathlib import Path

from lxml import etree

from ..errors import SspError
from .model import SIGNAL_TYPES, LinearTransformation, MappingEntry, ParameterValue
from .units_xml import read_units
from .xml import NS, local, parse_xml

__all__ = ["read_parameter_set", "read_mapping", "read_transformation", "load_xml_file"]

_TYPES = {k: v for k, v in SIGNAL_TYPES.items() if k != "Binary"}


def load_xml_file(path: Path, what: str) -> etree._Element:
    """Read and safely parse an XML file, with an error naming it when missing."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise SspError(
            f"The {what} '{path}' cannot be read ({e.strerror}). Check the 'source' "
            "attribute that refers to it, relative to the SSP's root folder."
        ) from e
    return parse_xml(data, path, SspError)


def _value(el: etree._Element, name: str, file: str) -> ParameterValue:
    kind = local(el.tag)
    typ = _TYPES.get(kind)
    if typ is None:
        raise SspError(f"Parameter '{name}' in '{file}' has unsupported type '{kind}'.")
    raw = el.get("value")
    if raw is None:
        raise SspError(f"Parameter '{name}' in '{file}' has no value attribute.")
    value: float | int | bool | str
    try:
        if typ == "Real":
            value = float(raw)
        elif typ == "Integer":
            value = int(raw)
        elif typ == "Boolean":
            if raw not in ("true", "false", "1", "0"):
                raise ValueError(raw)
            value = raw in ("true", "1")
        else:
            value = raw
    except ValueError as e:
        raise SspError(
            f"Parameter '{name}' in '{file}' has value '{raw}', which is not a valid {kind}."
        ) from e
    return ParameterValue(name, typ, value, el.get("unit"))


def read_parameter_set(root: etree._Element, file: str) -> tuple[tuple[ParameterValue, ...], tuple]:
    """Return (parameters, units) of an ``ssv:ParameterSet`` element."""
    if local(root.tag) != "ParameterSet":
        raise SspError(f"'{file}' is not an SSV file: its root element is '{local(root.tag)}'.")
    params = []
    for p in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        if not name:
            raise SspError(f"A parameter in '{file}' has no name.")
        children = [c for c in p if isinstance(c.tag, str) and local(c.tag) in _TYPES]
        if len(children) != 1:
            raise SspError(f"Parameter '{name}' in '{file}' must have exactly one value element.")
        params.append(_value(children[0], name, file))
    units = read_units(root.find("ssv:Units", NS), file)
    return tuple(params), units


def read_transformation(el: etree._Element | None, file: str) -> LinearTransformation | None:
    """Read an optional ``ssc:LinearTransformation`` child."""
    if el is None:
        return None
    for child in el:
        if not isinstance(child.tag, str):
            continue
        name = local(child.tag)
        if name == "LinearTransformation":
            try:
                return LinearTransformation(float(child.get("factor", "1")), float(child.get("offset", "0")))
            except ValueError as e:
                raise SspError(f"A LinearTransformation in '{file}' has a non-numeric value.") from e
        if name.endswith("Transformation"):
            raise SspError(
                f"'{file}' uses a {name}, which cosim does not support yet; use a "
                "LinearTransformation or convert the values in the FMU."
            )
    return None


def read_mapping(root: etree._Element, file: str) -> tuple[MappingEntry, ...]:
    """Return the entries of an ``ssm:ParameterMapping`` element."""
    if local(root.tag) != "ParameterMapping":
        raise SspError(f"'{file}' is not an SSM file: its root element is '{local(root.tag)}'.")
    entries = []
    for e in root.iterfind("ssm:MappingEntry", NS):
        src, tgt = e.get("source"), e.get("target")
        if not src or not tgt:
            raise SspError(f"A MappingEntry in '{file}' lacks its source or target attribute.")
        entries.append(MappingEntry(src, tgt, read_transformation(e, file)))
    return tuple(entries)
