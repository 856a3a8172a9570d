"""cosim's own structural check of SSP 2.0 files (SSD, SSV, SSM).

SSP 1.0 files are validated against the official SSP 1.0 XML schemas that FMPy ships
(:func:`cosim.ssp.ssd.schema_problems`). For SSP 2.0 cosim does not ship the
official schemas; this module checks what a runner depends on, element by element, and
says so honestly in every message ("SSP 2.0 structure check"):

- the root element, its ``version`` (``1.0`` or ``2.0``: SSP keeps major.minor only) and
  its required ``name``;
- for every element the standard defines: which child elements it may have (unknown
  elements in an SSP namespace are reported; elements of other namespaces are allowed
  only inside ``ssc:Annotation``), how many of each, and its required attributes;
- attribute values with a fixed vocabulary (connector ``kind``, component
  ``implementation``, ``sourceBase``, booleans) and numeric attributes (times, factors,
  offsets, exponents, geometry, ``Dimension size``, ``start/endIndices``);
- names unique where the standard requires it (elements of a system, connectors of an
  element, parameters of a set) and ``ParameterBinding`` not having both a ``source``
  and inline values.

It does not check: attribute order, the order of child elements, ``xs:anyURI`` syntax,
MIME types beyond the ones cosim runs, or anything inside ``ssc:Annotation``.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field

from lxml import etree

from .xml import NS

__all__ = ["check_structure"]

_SSD, _SSC, _SSV, _SSM, _SSB = (NS[k] for k in ("ssd", "ssc", "ssv", "ssm", "ssb"))
_SSP_NAMESPACES = {_SSD, _SSC, _SSV, _SSM, _SSB}

_KINDS = {
    "input",
    "output",
    "inout",
    "parameter",
    "calculatedParameter",
    "structuralParameter",
    "constant",
    "local",
    "unspecified",
}
_TYPES = {
    "Real", "Float64", "Float32", "Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
    "Int64", "UInt64", "Boolean", "String", "Enumeration", "Binary", "Clock",
}  # fmt: skip
_IMPLEMENTATIONS = {"any", "CoSimulation", "ModelExchange", "ScheduledExecution"}
_BOOL = {"true", "false", "1", "0"}

_DOUBLE = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$|^\s*[-+]?(INF|NaN)\s*$")
_INT = re.compile(r"^\s*[-+]?\d+\s*$")


@dataclass(frozen=True)
class _Rule:
    """What one element may contain: children (ns, name) -> (min, max), attributes."""

    children: dict[tuple[str, str], tuple[int, int | None]] = field(default_factory=dict)
    required: tuple[str, ...] = ()
    doubles: tuple[str, ...] = ()
    ints: tuple[str, ...] = ()
    bools: tuple[str, ...] = ()
    enums: dict[str, set[str]] = field(default_factory=dict)
    #: any element may appear (values and types under a typed parent)
    open_children: bool = False


def _c(
    ns: str, *names: str, lo: int = 0, hi: int | None = 1
) -> dict[tuple[str, str], tuple[int, int | None]]:
    return {(ns, n): (lo, hi) for n in names}


_META = {**_c(_SSC, "MetaData", "Signature", hi=None)}
_ANN = _c(_SSD, "Annotations")
_TYPE_CHILDREN = {(_SSC, t): (0, 1) for t in _TYPES}
_TRANSFORMS = _c(
    _SSC,
    "LinearTransformation",
    "BooleanMappingTransformation",
    "IntegerMappingTransformation",
    "EnumerationMappingTransformation",
)

_RULES: dict[tuple[str, str], _Rule] = {
    (_SSD, "SystemStructureDescription"): _Rule(
        {
            **_c(_SSD, "System", lo=1),
            **_c(_SSD, "Enumerations", "Units", "DefaultExperiment", "Annotations", "SSDVariant"),
            **_META,
        },
        required=("version", "name"),
    ),
    (_SSD, "System"): _Rule(
        {
            **_c(_SSD, "Connectors", "ElementGeometry", "ParameterBindings", "Elements", "Connections"),
            **_c(_SSD, "SignalDictionaries", "Annotations", "SystemGeometry", "GraphicalElements"),
            **_META,
        },
        required=("name",),
    ),
    (_SSD, "Elements"): _Rule(_c(_SSD, "Component", "System", "SignalDictionaryReference", hi=None)),
    (_SSD, "Component"): _Rule(
        {**_c(_SSD, "Connectors", "ElementGeometry", "ParameterBindings", "Annotations"), **_META},
        required=("name",),
        enums={"implementation": _IMPLEMENTATIONS},
    ),
    (_SSD, "SignalDictionaryReference"): _Rule(
        {**_c(_SSD, "Connectors", "ElementGeometry", "ParameterBindings", "Annotations"), **_META},
        required=("name", "dictionary"),
    ),
    (_SSD, "Connectors"): _Rule(_c(_SSD, "Connector", hi=None)),
    (_SSD, "Connector"): _Rule(
        {
            **_TYPE_CHILDREN,
            **_c(_SSC, "Dimension", hi=None),
            **_c(_SSD, "ConnectorGeometry", "Annotations", "Clock"),
            **_c(_SSC, "Description"),
            **_META,
        },
        required=("name", "kind"),
        enums={"kind": _KINDS},
    ),
    (_SSD, "ConnectorGeometry"): _Rule(required=("x", "y"), doubles=("x", "y")),
    (_SSD, "ElementGeometry"): _Rule(
        required=("x1", "y1", "x2", "y2"),
        doubles=("x1", "y1", "x2", "y2", "rotation", "iconRotation"),
        bools=("iconFlip", "iconFixedAspectRatio"),
    ),
    (_SSC, "Dimension"): _Rule(ints=("size",)),
    (_SSD, "Connections"): _Rule(_c(_SSD, "Connection", hi=None)),
    (_SSD, "Connection"): _Rule(
        {**_TRANSFORMS, **_c(_SSD, "ConnectionGeometry", "Annotations"), **_META},
        required=("startConnector", "endConnector"),
        bools=("suppressUnitConversion",),
    ),
    (_SSC, "LinearTransformation"): _Rule(doubles=("factor", "offset")),
    (_SSD, "ParameterBindings"): _Rule(_c(_SSD, "ParameterBinding", hi=None)),
    (_SSD, "ParameterBinding"): _Rule(
        {**_c(_SSD, "ParameterValues", "ParameterMapping", "Annotations"), **_META},
        enums={"sourceBase": {"SSD", "component"}},
    ),
    (_SSD, "ParameterValues"): _Rule(open_children=True),
    (_SSD, "ParameterMapping"): _Rule(open_children=True, enums={"sourceBase": {"SSD", "component"}}),
    (_SSD, "DefaultExperiment"): _Rule({**_ANN, **_META}, doubles=("startTime", "stopTime")),
    (_SSD, "Units"): _Rule(_c(_SSC, "Unit", hi=None)),
    (_SSC, "Unit"): _Rule({**_c(_SSC, "BaseUnit", lo=1), **_META}, required=("name",)),
    (_SSC, "BaseUnit"): _Rule(
        ints=("kg", "m", "s", "A", "K", "mol", "cd", "rad"), doubles=("factor", "offset")
    ),
    (_SSD, "Annotations"): _Rule(_c(_SSC, "Annotation", lo=1, hi=None)),
    (_SSC, "Annotation"): _Rule(required=("type",), open_children=True),
    (_SSD, "SignalDictionaries"): _Rule(_c(_SSD, "SignalDictionary", hi=None)),
    (_SSD, "SignalDictionary"): _Rule(
        {**_c(_SSB, "SignalDictionary"), **_c(_SSD, "Annotations"), **_META}, required=("name",)
    ),
    # SSV
    (_SSV, "ParameterSet"): _Rule(
        {**_c(_SSV, "Enumerations", "Units", "Annotations"), **_c(_SSV, "Parameters", lo=1), **_META},
        required=("version", "name"),
    ),
    (_SSV, "Parameters"): _Rule(_c(_SSV, "Parameter", hi=None)),
    (_SSV, "Parameter"): _Rule(
        {
            **{(_SSV, t): (0, 1) for t in _TYPES},
            **_c(_SSC, "Dimension", hi=None),
            **_c(_SSV, "Annotations"),
            **_META,
        },
        required=("name",),
    ),
    (_SSV, "Units"): _Rule(_c(_SSC, "Unit", hi=None)),
    (_SSV, "Annotations"): _Rule(_c(_SSC, "Annotation", lo=1, hi=None)),
    # SSM
    (_SSM, "ParameterMapping"): _Rule(
        {**_c(_SSM, "MappingEntry", hi=None), **_c(_SSM, "Annotations"), **_META}, required=("version",)
    ),
    (_SSM, "MappingEntry"): _Rule(
        {**_TRANSFORMS, **_c(_SSM, "Annotations"), **_META},
        required=("source", "target"),
        bools=("suppressUnitConversion",),
    ),
    (_SSM, "Annotations"): _Rule(_c(_SSC, "Annotation", lo=1, hi=None)),
}

#: value elements of SSV parameters and SSD connector types may carry these
_VALUE_ATTRS = {"value": "value"}


def _split(tag: object) -> tuple[str, str]:
    t = str(tag)
    if t.startswith("{"):
        ns, _, name = t[1:].partition("}")
        return ns, name
    return "", t


def check_structure(root: etree._Element, what: str = "SSP 2.0") -> list[str]:
    """Return the structural problems of an SSD, SSV or SSM tree (empty when it conforms)."""
    problems: list[str] = []
    ns, name = _split(root.tag)
    if (ns, name) not in _RULES:
        return [f"line {root.sourceline}: the root element '{name}' is not an SSD, SSV or SSM root"]
    version = root.get("version")
    if version is not None and version not in ("1.0", "2.0"):
        problems.append(
            f"line {root.sourceline}: version='{version}' is neither 1.0 nor 2.0 (SSP writes "
            "major.minor only); read as 2.0"
        )
    _walk(root, problems, what)
    return problems


def _walk(el: etree._Element, problems: list[str], what: str) -> None:
    ns, name = _split(el.tag)
    rule = _RULES.get((ns, name))
    line = el.sourceline
    if rule is None:
        return
    for attr in rule.required:
        if el.get(attr) is None:
            problems.append(f"line {line}: <{name}> lacks its required attribute '{attr}' ({what})")
    for attr in rule.doubles:
        v = el.get(attr)
        if v is not None and not _DOUBLE.match(v):
            problems.append(f"line {line}: <{name} {attr}='{v}'> is not a number ({what})")
    for attr in rule.ints:
        v = el.get(attr)
        if v is not None and not _INT.match(v):
            problems.append(f"line {line}: <{name} {attr}='{v}'> is not an integer ({what})")
    for attr in rule.bools:
        v = el.get(attr)
        if v is not None and v not in _BOOL:
            problems.append(f"line {line}: <{name} {attr}='{v}'> is not a boolean ({what})")
    for attr, allowed in rule.enums.items():
        v = el.get(attr)
        if v is not None and v not in allowed:
            problems.append(
                f"line {line}: <{name} {attr}='{v}'> is not one of {', '.join(sorted(allowed))} ({what})"
            )
    if name in ("Connection",):
        for attr in ("startIndices", "endIndices"):
            v = el.get(attr)
            if v is not None and not all(_INT.match(x) for x in v.split()):
                problems.append(f"line {line}: <Connection {attr}='{v}'> is not a list of integers ({what})")
    if name == "ParameterBinding" and el.get("source") and el.find("ssd:ParameterValues", NS) is not None:
        problems.append(
            f"line {line}: a ParameterBinding has both a source and inline ParameterValues ({what})"
        )
    if rule.open_children:
        if (ns, name) == (_SSD, "ParameterValues"):
            for c in el:
                if isinstance(c.tag, str):
                    _walk(c, problems, what)
        return
    counts: Counter[tuple[str, str]] = Counter()
    for c in el:
        if not isinstance(c.tag, str):
            continue
        key = _split(c.tag)
        if key not in rule.children:
            where = "an SSP namespace" if key[0] in _SSP_NAMESPACES else f"namespace '{key[0] or 'none'}'"
            problems.append(
                f"line {c.sourceline}: <{key[1]}> ({where}) is not allowed inside <{name}> ({what})"
            )
            continue
        counts[key] += 1
        _walk(c, problems, what)
    for key, (lo, hi) in rule.children.items():
        n = counts.get(key, 0)
        if n < lo:
            problems.append(f"line {line}: <{name}> needs at least {lo} <{key[1]}> ({what})")
        if hi is not None and n > hi:
            problems.append(f"line {line}: <{name}> has {n} <{key[1]}>, at most {hi} allowed ({what})")
    _unique_names(el, name, problems, what)


def _unique_names(el: etree._Element, name: str, problems: list[str], what: str) -> None:
    groups: list[list[etree._Element]] = []
    if name == "Elements" or name in ("Connectors", "Parameters"):
        groups.append([c for c in el if isinstance(c.tag, str)])
    for group in groups:
        seen: Counter[str] = Counter(c.get("name", "") for c in group)
        for n, k in seen.items():
            if n and k > 1:
                problems.append(
                    f"line {el.sourceline}: the name '{n}' is used {k} times in <{name}> ({what})"
                )
