"""Reading SystemStructure.ssd files (SSP 1.0 and 1.1) into :mod:`cosim.ssp.model`."""

from __future__ import annotations

import logging
import os
from pathlib import Path

import fmpy
from lxml import etree

from ..archive import CACHE
from ..errors import SspError
from .annotations import component_step, master_settings, read_annotations
from .model import (
    SIGNAL_TYPES,
    Component,
    Connection,
    Connector,
    DefaultExperiment,
    MappingEntry,
    ParameterBinding,
    System,
    SystemStructureDescription,
)
from .ssv import load_xml_file, read_mapping, read_parameter_set, read_transformation
from .units_xml import read_units
from .xml import NS, local

__all__ = ["open_ssp", "read_ssd"]

log = logging.getLogger(__name__)

_CONNECTOR_TYPES = SIGNAL_TYPES
_KINDS = {
    "input",
    "output",
    "parameter",
    "calculatedParameter",
    "inout",
    "structuralParameter",
    "constant",
    "local",
    "inputOutput",
}


def open_ssp(path: str | Path) -> tuple[Path, Path]:
    """Return (root folder, SSD file) of an .ssp archive, an unpacked folder or an .ssd file.

    Archives are extracted safely, once per process, into a temporary folder.
    """
    p = Path(path)
    if not p.exists():
        raise SspError(f"The system '{p}' does not exist. Give an .ssp file, a folder or an .ssd file.")
    if p.is_dir():
        ssd = p / "SystemStructure.ssd"
        if not ssd.exists():
            raise SspError(f"The folder '{p}' has no SystemStructure.ssd.")
        return p, ssd
    if p.suffix.lower() == ".ssd":
        return p.parent, p
    root, _ = CACHE.extract(p)
    ssd = root / "SystemStructure.ssd"
    if not ssd.exists():
        raise SspError(f"The archive '{p}' has no SystemStructure.ssd at its root.")
    return root, ssd


def _schema(version: str) -> etree.XMLSchema:
    d = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
    name = "SystemStructureDescription.xsd" if version == "1.0" else "SystemStructureDescription11.xsd"
    return etree.XMLSchema(file=os.path.join(d, name))


def schema_problems(root: etree._Element, version: str) -> tuple[str, ...]:
    """Validate the SSD against the SSP schema; return the problems found (may be empty)."""
    schema = _schema(version)
    if schema.validate(root):
        return ()
    return tuple(f"line {e.line}: {e.message}" for e in schema.error_log)


def read_ssd(path: str | Path) -> SystemStructureDescription:
    """Read an SSP (archive, folder or .ssd file) into a :class:`SystemStructureDescription`."""
    root_dir, ssd_path = open_ssp(path)
    shown = Path(path) if Path(path).suffix.lower() == ".ssp" else ssd_path
    el = load_xml_file(ssd_path, "system structure description")
    if local(el.tag) != "SystemStructureDescription":
        raise SspError(
            f"'{shown}' is not an SSD: its root element is '{local(el.tag)}', expected "
            "'SystemStructureDescription'."
        )
    version = el.get("version", "1.0")
    problems = schema_problems(el, version)
    file = str(shown)
    sys_el = el.find("ssd:System", NS)
    if sys_el is None:
        raise SspError(f"'{file}' has no ssd:System element.")
    reader = _Reader(root_dir, file)
    system = reader.system(sys_el)
    de_el = el.find("ssd:DefaultExperiment", NS)
    de = DefaultExperiment()
    if de_el is not None:
        de = DefaultExperiment(
            _float(de_el.get("startTime"), file, "startTime"),
            _float(de_el.get("stopTime"), file, "stopTime"),
            read_annotations(de_el.find("ssd:Annotations", NS)),
        )
    annotations = read_annotations(el.find("ssd:Annotations", NS))
    return SystemStructureDescription(
        name=el.get("name", system.name),
        version=version,
        system=system,
        path=ssd_path,
        root=root_dir,
        units=read_units(el.find("ssd:Units", NS), file),
        default_experiment=de,
        master=master_settings(de.annotations + annotations, file),
        annotations=annotations,
        schema_problems=problems,
    )


def _float(v: str | None, file: str, what: str) -> float | None:
    if v is None:
        return None
    try:
        return float(v)
    except ValueError as e:
        raise SspError(f"'{file}': attribute {what}='{v}' is not a number.") from e


class _Reader:
    def __init__(self, root: Path, file: str) -> None:
        self.root = root
        self.file = file

    def connectors(self, parent: etree._Element, owner: str) -> tuple[Connector, ...]:
        out = []
        for c in parent.iterfind("ssd:Connectors/ssd:Connector", NS):
            name, kind = c.get("name"), c.get("kind")
            if not name or not kind:
                raise SspError(f"'{self.file}': a connector of '{owner}' lacks its name or kind.")
            if kind not in _KINDS:
                raise SspError(f"'{self.file}': connector '{owner}.{name}' has unknown kind '{kind}'.")
            typ, unit = "Real", None
            for t in c:
                if isinstance(t.tag, str) and local(t.tag) in _CONNECTOR_TYPES:
                    typ = _CONNECTOR_TYPES[local(t.tag)]
                    unit = t.get("unit")
                    break
            out.append(Connector(name, kind, typ, unit, read_annotations(c.find("ssd:Annotations", NS))))
        return tuple(out)

    def bindings(self, parent: etree._Element, owner: str) -> tuple[ParameterBinding, ...]:
        out = []
        for b in parent.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            src = b.get("source")
            if b.get("sourceBase", "SSD") != "SSD":
                raise SspError(
                    f"'{self.file}': the parameter binding of '{owner}' uses sourceBase="
                    f"'{b.get('sourceBase')}'; cosim supports sources relative to the SSD only."
                )
            if src:
                path = self.root / src
                ssv = load_xml_file(path, f"parameter file of '{owner}'")
                file = str(path.relative_to(self.root))
            else:
                values = b.find("ssd:ParameterValues", NS)
                ssv = values.find("ssv:ParameterSet", NS) if values is not None else None
                if ssv is None:
                    raise SspError(
                        f"'{self.file}': the parameter binding of '{owner}' has neither a "
                        "source nor inline ParameterValues."
                    )
                file = f"{self.file} (inline, {owner})"
            params, units = read_parameter_set(ssv, file)
            mapping: tuple[MappingEntry, ...] = ()
            m = b.find("ssd:ParameterMapping", NS)
            if m is not None:
                msrc = m.get("source")
                if msrc:
                    mroot = load_xml_file(self.root / msrc, f"parameter mapping of '{owner}'")
                    mapping = read_mapping(mroot, msrc)
                else:
                    inline = m.find("ssm:ParameterMapping", NS)
                    if inline is not None:
                        mapping = read_mapping(inline, file)
            out.append(ParameterBinding(file, b.get("prefix", ""), params, mapping, units))
        return tuple(out)

    def component(self, c: etree._Element) -> Component:
        name, source = c.get("name"), c.get("source")
        if not name or not source:
            raise SspError(f"'{self.file}': a component lacks its name or source attribute.")
        typ = c.get("type", "application/x-fmu-sharedlibrary")
        if typ != "application/x-fmu-sharedlibrary":
            raise SspError(
                f"'{self.file}': component '{name}' is of type '{typ}'; cosim runs FMU "
                "components (application/x-fmu-sharedlibrary). Nest systems as ssd:System."
            )
        anns = read_annotations(c.find("ssd:Annotations", NS))
        return Component(
            name=name,
            source=source,
            type=typ,
            implementation=c.get("implementation", "CoSimulation"),
            connectors=self.connectors(c, name),
            bindings=self.bindings(c, name),
            annotations=anns,
            step_size=component_step(anns, f"{self.file}, component '{name}'"),
        )

    def system(self, s: etree._Element) -> System:
        name = s.get("name") or "system"
        comps, subs = [], []
        elements = s.find("ssd:Elements", NS)
        if elements is not None:
            for e in elements:
                if not isinstance(e.tag, str):
                    continue
                kind = local(e.tag)
                if kind == "Component":
                    comps.append(self.component(e))
                elif kind == "System":
                    subs.append(self.system(e))
                elif kind == "SignalDictionaryReference":
                    log.warning("%s: signal dictionaries are ignored (system '%s')", self.file, name)
                else:
                    raise SspError(f"'{self.file}': unknown element '{kind}' in system '{name}'.")
        conns = []
        for c in s.iterfind("ssd:Connections/ssd:Connection", NS):
            sc, ec = c.get("startConnector"), c.get("endConnector")
            if not sc or not ec:
                raise SspError(f"'{self.file}': a connection in '{name}' lacks a connector name.")
            conns.append(
                Connection(
                    c.get("startElement"),
                    sc,
                    c.get("endElement"),
                    ec,
                    c.get("suppressUnitConversion", "false") in ("true", "1"),
                    read_transformation(c, self.file),
                )
            )
        return System(
            name=name,
            components=tuple(comps),
            systems=tuple(subs),
            connectors=self.connectors(s, name),
            connections=tuple(conns),
            bindings=self.bindings(s, name),
            annotations=read_annotations(s.find("ssd:Annotations", NS)),
        )
