"""Substituting a component's FMU without editing the SSD (``--replace comp=OTHER.fmu``).

The slot keeps its SSD connectors, connections, parameter bindings and step: they are
the interface contract the replacement must honour (``cosim validate --replace`` checks
it first). Units may differ as long as they convert: the connector's declared unit is
the contract and the engine converts to and from the FMU's own unit. When the supplier
names its variables differently, a mapping names, for each slot connector or parameter,
the FMU variable that implements it: an SSM file (``ssm:ParameterMapping`` whose entries
have ``source`` = the slot's name, ``target`` = the FMU's) or a JSON object
``{"slot name": "FMU name"}``, given as ``--map comp=MAP.ssm``.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError, UsageError
from .fmi import FmuModel, load_model

__all__ = ["Replacement", "parse_replacements", "replacement_model"]


@dataclass(frozen=True)
class Replacement:
    """The FMU that takes a component's slot, and the slot-to-FMU variable names."""

    component: str
    fmu: Path
    mapping: dict[str, str] = field(default_factory=dict)


def _read_mapping(path: Path, component: str) -> dict[str, str]:
    if not path.is_file():
        raise InputError(f"--map {component}={path}: the mapping file does not exist.")
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise InputError(f"--map {component}={path}: not valid JSON ({e}).") from e
        if not isinstance(data, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in data.items()
        ):
            raise InputError(
                f"--map {component}={path}: the JSON must be one object of slot name -> FMU variable name."
            )
        return dict(data)
    from .ssp.ssv import read_mapping
    from .ssp.xml import parse_xml

    entries = read_mapping(parse_xml(path.read_bytes(), str(path)), str(path))
    for entry in entries:
        if entry.transformation is not None:
            raise InputError(
                f"--map {component}={path}: entry '{entry.source}' has a transformation; a connector "
                "mapping renames only (units convert through the connector and FMU units)."
            )
    return {entry.source: entry.target for entry in entries}


def parse_replacements(replace: list[str], maps: list[str] | None = None) -> dict[str, Replacement]:
    """Parse ``comp=OTHER.fmu`` and ``comp=MAP.ssm|.json`` arguments."""
    out: dict[str, Replacement] = {}
    mapping: dict[str, dict[str, str]] = {}
    for spec in maps or []:
        comp, eq, file = spec.partition("=")
        if not eq or not comp or not file:
            raise UsageError(f"--map '{spec}': write it as component=MAPPING.ssm (or .json).")
        mapping[comp.strip()] = _read_mapping(Path(file.strip()), comp.strip())
    for spec in replace:
        comp, eq, file = spec.partition("=")
        if not eq or not comp or not file:
            raise UsageError(f"--replace '{spec}': write it as component=OTHER.fmu.")
        p = Path(file.strip())
        if not p.is_file():
            raise InputError(f"--replace {spec}: the FMU '{p}' does not exist.")
        out[comp.strip()] = Replacement(comp.strip(), p.resolve(), mapping.pop(comp.strip(), {}))
    if mapping:
        raise UsageError(f"--map given for {', '.join(mapping)}, which no --replace names.")
    return out


def replacement_model(rep: Replacement, slot_fmu: Path | None = None) -> FmuModel:
    """Load the replacement FMU, with the slot's names as aliases of the mapped variables.

    Without a mapping for a slot name, where the slot's FMU (``slot_fmu``) and the
    replacement both declare OSP-IS variable groups, a group of the same name (and kind)
    maps the slot's variables to the replacement's, by position (as an OSP-IS group
    connection pairs them).
    """
    model = dataclasses.replace(load_model(rep.fmu))  # a copy: the cached model stays as it is
    model.by_name = dict(model.by_name)
    mapping = {**_group_mapping(rep, slot_fmu, model), **rep.mapping}
    for slot, name in mapping.items():
        v = model.by_name.get(name)
        if v is None:
            raise InputError(
                f"Replacement of '{rep.component}': the mapping names '{name}' for '{slot}', but "
                f"'{rep.fmu.name}' has no such variable. `cosim inspect {rep.fmu.name}` lists them."
            )
        model.by_name[slot] = v
    return model


def _group_mapping(rep: Replacement, slot_fmu: Path | None, model: FmuModel) -> dict[str, str]:
    """Slot variable -> replacement variable, from OSP-IS groups both FMUs declare."""
    if slot_fmu is None or not Path(slot_fmu).is_file():
        return {}
    from .osp.model_description import find_model_description

    try:
        slot = load_model(slot_fmu)
        mine = find_model_description(Path(slot_fmu), slot.model_name, None)
        theirs = find_model_description(rep.fmu, model.model_name, None)
    except InputError:
        return {}
    if mine is None or theirs is None:
        return {}
    out: dict[str, str] = {}
    for g in mine.all_groups():
        other = theirs.find(g.name)
        if other is None or other.kind != g.kind:
            continue
        a, b = g.flatten(), other.flatten()
        if len(a) != len(b):
            continue
        for x, y in zip(a, b, strict=True):
            if x.ref not in model.by_name and y.ref in model.by_name:
                out[x.ref] = y.ref
    return out
