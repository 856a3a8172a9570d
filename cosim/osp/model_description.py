"""OSP-IS model descriptions: an FMU's variable groups (``<model>_OspModelDescription.xml``).

An ``OspModelDescription`` beside an FMU declares groups of its variables with a physical
meaning: quantities (Force, LinearVelocity ... of 1 to 3 variables), ports (an effort and a
flow: LinearMechanicalPort = Force + LinearVelocity ...), quasi-ports, the NMEA and thruster
groups, and Generic ones, nested to any depth. Read here are the namespaces in use: OSP-IS
1.0.1 and 1.0.0 (``https://open-simulation-platform.com/OspModelDescription/...``), the
older MSMI ``OSPModelDescription`` (with ``<Variable ref=...>`` or, older still,
``<VariableGroup type=... name=...><Variable name=...>``), and none.

It is found as libcosim finds it: ``<modelName>_OspModelDescription.xml`` beside the FMU,
then in the folder of the system structure; cosim also looks inside the FMU
(``extra/com.opensimulationplatform/OspModelDescription.xml``, where cosim's FMUs carry it).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from ..errors import InputError
from ..ssp.xml import local, parse_xml

__all__ = [
    "OspVariable",
    "OspGroup",
    "OspModelDescription",
    "read_model_description",
    "parse_model_description",
    "find_model_description",
    "GROUP_KINDS",
    "PORTS",
    "NAMESPACES",
    "INSIDE_FMU",
]

NAMESPACES = {
    "https://open-simulation-platform.com/OspModelDescription/1.0.1": "1.0.1",
    "https://open-simulation-platform.com/OspModelDescription/1.0.0": "1.0.0",
    "http://opensimulationplatform.com/MSMI/OSPModelDescription": "MSMI",
    "": "none",
}

#: where inside an FMU cosim's FMUs carry their OSP-IS description
INSIDE_FMU = "extra/com.opensimulationplatform/OspModelDescription.xml"

QUANTITIES = {
    "Force", "Torque", "Voltage", "Pressure", "LinearVelocity", "AngularVelocity", "Current",
    "VolumeFlowRate", "LinearDisplacement", "AngularDisplacement", "Charge", "Volume",
    "LinearAcceleration", "AngularAcceleration",
}  # fmt: skip
#: a port's effort and flow (or a quasi-port's effort and displacement), in that order
PORTS = {
    "LinearMechanicalPort": ("Force", "LinearVelocity"),
    "AngularMechanicalPort": ("Torque", "AngularVelocity"),
    "ElectromagneticPort": ("Voltage", "Current"),
    "HydraulicPort": ("Pressure", "VolumeFlowRate"),
    "LinearMechanicalQuasiPort": ("Force", "LinearDisplacement"),
    "AngularMechanicalQuasiPort": ("Torque", "AngularDisplacement"),
    "ElectromagneticQuasiPort": ("Voltage", "Charge"),
    "HydraulicQuasiPort": ("Pressure", "Volume"),
}
SINGLE = {"ElectricPower", "Frequency", "ShaftSpeed", "AzimuthAngle", "BladePitch", "NmeaTime", "NmeaStatus",
          "NmeaGstRms", "NmeaTrueHeading"}  # fmt: skip
FIXED = {"NmeaGgaLatitudeLongitude": 4, "NmeaGgaFix": 7, "NmeaGstEllipse": 3, "NmeaGstPositionError": 3,
         "NmeaWindDirection": 2, "NmeaWindSpeed": 2}  # fmt: skip
COMPOSITES = {
    "NmeaGga": ("NmeaTime", "NmeaGgaLatitudeLongitude", "NmeaGgaFix"),
    "NmeaGst": ("NmeaGstRms", "NmeaGstEllipse", "NmeaGstPositionError"),
    "NmeaMwv": ("NmeaWindDirection", "NmeaWindSpeed", "NmeaStatus"),
    "NmeaThs": ("NmeaTrueHeading", "NmeaStatus"),
    "NmeaSxn": ("AngularDisplacement", "NmeaStatus"),
    "BatteryFeedback": ("ElectricPower",),
    "GeneratorFeedback": ("ElectricPower", "Voltage", "Frequency"),
    "BusFeedback": ("ElectricPower", "Voltage", "Frequency"),
    "FixedThrusterSetpoint": ("ShaftSpeed", "BladePitch"),
    "FixedThrusterFeedback": ("ShaftSpeed", "BladePitch", "Force"),
    "AzimuthThrusterSetpoint": ("ShaftSpeed", "AzimuthAngle", "BladePitch"),
    "AzimuthThrusterFeedback": ("ShaftSpeed", "AzimuthAngle", "BladePitch", "Force"),
}
GROUP_KINDS = QUANTITIES | set(PORTS) | SINGLE | set(FIXED) | set(COMPOSITES) | {"Generic", "VariableGroup"}


@dataclass
class OspVariable:
    """A ``<Variable ref="..." unit="..." axis="...">`` of a group."""

    ref: str
    unit: str | None = None
    axis: str | None = None


@dataclass
class OspGroup:
    """A variable group: its kind (the element's name), name, variables and nested groups."""

    kind: str
    name: str
    variables: list[OspVariable] = field(default_factory=list)
    groups: list[OspGroup] = field(default_factory=list)
    #: the line in its file, for messages
    line: int = 0

    def flatten(self) -> list[OspVariable]:
        """Every variable of the group, nested groups first (libcosim's pairing order)."""
        out: list[OspVariable] = []
        for g in self.groups:
            out += g.flatten()
        return out + self.variables


@dataclass
class OspModelDescription:
    """One FMU's OSP-IS description."""

    path: str
    version: str
    groups: dict[str, OspGroup] = field(default_factory=dict)
    #: unit name -> (kg, m, s, A, K, mol, cd, rad, factor, offset)
    units: dict[str, tuple[float, ...]] = field(default_factory=dict)
    #: departures from the schema (warnings; errors with --strict)
    problems: list[str] = field(default_factory=list)

    def find(self, name: str) -> OspGroup | None:
        """Return the group ``name``: a top-level one, else a nested one (as libcosim looks)."""
        if name in self.groups:
            return self.groups[name]

        def walk(gs: list[OspGroup]) -> OspGroup | None:
            for g in gs:
                if g.name == name:
                    return g
                hit = walk(g.groups)
                if hit is not None:
                    return hit
            return None

        return walk(list(self.groups.values()))

    def all_groups(self) -> list[OspGroup]:
        """Every group, nested ones included."""
        out: list[OspGroup] = []

        def walk(gs: list[OspGroup]) -> None:
            for g in gs:
                out.append(g)
                walk(g.groups)

        walk(list(self.groups.values()))
        return out


_UNIT_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def parse_model_description(data: bytes, path: str) -> OspModelDescription:
    """Read an OspModelDescription from its bytes (``path`` names it in messages)."""
    root = parse_xml(data, path)
    if local(root.tag) != "OspModelDescription":
        raise InputError(f"'{path}' is not an OSP-IS model description: its root is '{local(root.tag)}'.")
    ns = etree.QName(root).namespace or ""
    version = NAMESPACES.get(ns)
    md = OspModelDescription(path, version or ns)
    if version is None:
        md.problems.append(f"{path}: unknown namespace '{ns}' (read as OSP-IS 1.0.1)")
    for u in root.iter("{*}Unit"):
        b = next(iter(u.iter("{*}BaseUnit")), None)
        vals = [float(b.get(k, "0")) if b is not None else 0.0 for k in _UNIT_KEYS]
        vals += [
            float(b.get("factor", "1")) if b is not None else 1.0,
            float(b.get("offset", "0")) if b is not None else 0.0,
        ]
        md.units[u.get("name", "")] = tuple(vals)
    groups = next((c for c in root if isinstance(c.tag, str) and local(c.tag) == "VariableGroups"), None)
    if groups is None:
        md.problems.append(f"{path}: no VariableGroups element (libcosim refuses such a file)")
        return md
    for el in groups:
        if not isinstance(el.tag, str):
            continue
        g = _group(el, path, md.problems)
        if g.name in md.groups:
            md.problems.append(f"{path}:{el.sourceline}: the group name '{g.name}' is used twice")
        md.groups[g.name] = g
    return md


def _group(el: etree._Element, path: str, problems: list[str]) -> OspGroup:
    kind = local(el.tag)
    if kind == "VariableGroup":  # MSMI 0.x: <VariableGroup type="effort" name="...">
        kind = "VariableGroup"
    g = OspGroup(kind, el.get("name", ""), line=el.sourceline or 0)
    if not g.name:
        problems.append(f"{path}:{el.sourceline}: a {kind} group has no name")
    if kind not in GROUP_KINDS:
        problems.append(f"{path}:{el.sourceline}: '{kind}' is not an OSP-IS variable group")
    for c in el:
        if not isinstance(c.tag, str):
            continue
        if local(c.tag) == "Variable":
            ref = c.get("ref") or c.get("name")
            if not ref:
                problems.append(f"{path}:{c.sourceline}: a Variable of group '{g.name}' has no ref")
                continue
            g.variables.append(OspVariable(ref, c.get("unit"), c.get("axis")))
        else:
            g.groups.append(_group(c, path, problems))
    return g


def read_model_description(path: str | Path) -> OspModelDescription:
    """Read an ``OspModelDescription.xml`` file."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise InputError(f"Cannot read the OSP-IS model description '{p}': {e.strerror}.") from e
    return parse_model_description(data, str(p))


def find_model_description(fmu: Path, model_name: str, config_dir: Path | None) -> OspModelDescription | None:
    """Find an FMU's OSP-IS description; None when it has none.

    As libcosim: beside the FMU, then beside the system structure; then inside the FMU.
    """
    name = f"{model_name}_OspModelDescription.xml"
    for folder in (fmu.parent, config_dir):
        if folder is not None and (folder / name).is_file():
            return read_model_description(folder / name)
    try:
        with zipfile.ZipFile(fmu) as zf:
            if INSIDE_FMU in zf.namelist():
                return parse_model_description(zf.read(INSIDE_FMU), f"{fmu}!{INSIDE_FMU}")
    except (OSError, zipfile.BadZipFile):
        return None
    return None
