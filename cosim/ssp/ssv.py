"""SSV parameter sets and SSM parameter mappings (SSP 1.0 and 2.0)."""

from __future__ import annotations

from pathlib import Path

from lxml import etree

from ..errors import SspError
from .model import SIGNAL_TYPES, LinearTransformation, MappingEntry, ParameterValue
from .units_xml import read_units
from .xml import NS, local, parse_xml

__all__ = ["read_parameter_set", "read_mapping", "read_transformation", "load_xml_file"]

_TYPES = {k: v for k, v in SIGNAL_TYPES.items() if k not in ("Binary", "Clock")}


def load_xml_file(path: Path, what: str, warnings: list[str] | None = None) -> etree._Element:
    """Read and safely parse an XML file, with an error naming it when missing."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise SspError(
            f"The {what} '{path}' cannot be read ({e.strerror}). Check the 'source' "
            "attribute that refers to it, relative to the SSP's root folder."
        ) from e
    return parse_xml(data, path, SspError, warnings)


def _scalar(typ: str, raw: str) -> float | int | bool | str:
    if typ == "Real":
        return float(raw)
    if typ == "Integer":
        return int(raw)
    if typ == "Boolean":
        if raw not in ("true", "false", "1", "0"):
            raise ValueError(raw)
        return raw in ("true", "1")
    return raw


def _value(el: etree._Element, name: str, file: str) -> ParameterValue:
    kind = local(el.tag)
    typ = _TYPES.get(kind)
    if typ is None:
        raise SspError(
            f"Parameter '{name}' in '{file}' has type '{kind}', which cosim cannot apply to an FMU "
            "variable (Binary and Clock parameters are not supported); remove it from the set."
        )
    raw = el.get("value")
    value: float | int | bool | str | tuple[float | int | bool | str, ...]
    try:
        if raw is None:
            # SSP 2.0: String/Enumeration arrays as <Value> children
            items = [
                v.get("value", v.text or "") for v in el if isinstance(v.tag, str) and local(v.tag) == "Value"
            ]
            if not items:
                raise SspError(f"Parameter '{name}' in '{file}' has no value.")
            value = tuple(_scalar(typ, x) for x in items)
        elif typ in ("String",) or (kind == "Enumeration" and not raw.strip().lstrip("-").isdigit()):
            value = raw
        else:
            parts = raw.split()  # SSP 2.0 array value: a space-separated list, row-major
            value = tuple(_scalar(typ, x) for x in parts) if len(parts) > 1 else _scalar(typ, raw.strip())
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
        children = [c for c in p if isinstance(c.tag, str) and local(c.tag) in SIGNAL_TYPES]
        if len(children) != 1:
            raise SspError(f"Parameter '{name}' in '{file}' must have exactly one value element.")
        params.append(_value(children[0], name, file))
    units = read_units(root.find("ssv:Units", NS), file)
    return tuple(params), units


def read_transformation(
    el: etree._Element | None, file: str, warnings: list[str] | None = None
) -> LinearTransformation | None:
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
                f"'{file}' uses a {name} (line {child.sourceline}), which cosim does not support yet; use a "
                "LinearTransformation or convert the values in the FMU."
            )
    return None


def read_mapping(
    root: etree._Element, file: str, warnings: list[str] | None = None
) -> tuple[MappingEntry, ...]:
    """Return the entries of an ``ssm:ParameterMapping`` element.

    An entry whose ``source`` or ``target`` is empty maps nothing: SSP does not forbid it
    (the schema has no minimum length), OpenModelica writes such entries as a template
    for the user to fill, and OMSimulator drops them. So does cosim, with a warning.
    Two entries that map onto one target are an error.
    """
    if local(root.tag) != "ParameterMapping":
        raise SspError(f"'{file}' is not an SSM file: its root element is '{local(root.tag)}'.")
    entries = []
    targets: dict[str, str] = {}
    for e in root.iterfind("ssm:MappingEntry", NS):
        src, tgt = e.get("source"), e.get("target")
        if src is None or tgt is None:
            raise SspError(
                f"A MappingEntry in '{file}' (line {e.sourceline}) lacks its source or target attribute."
            )
        if not src or not tgt:
            if warnings is not None:
                warnings.append(
                    f"'{file}': the MappingEntry at line {e.sourceline} has an empty "
                    f"{'source' if not src else 'target'} (source='{src}', target='{tgt}'); it maps nothing "
                    "and is skipped"
                )
            continue
        if tgt in targets and targets[tgt] != src:
            raise SspError(
                f"'{file}': parameters '{targets[tgt]}' and '{src}' are both mapped onto '{tgt}'; a target "
                "takes one source."
            )
        targets[tgt] = src
        entries.append(MappingEntry(src, tgt, read_transformation(e, file, warnings)))
    return tuple(entries)
