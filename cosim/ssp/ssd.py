"""Reading SystemStructure.ssd files (SSP 1.0 and 2.0) into :mod:`cosim.ssp.model`.

Both versions share the SSP1 namespaces; a file says which it is in its ``version``
attribute, and each file of a package may say another. SSP 1.0 files are validated
against the official 1.0 schemas (shipped with FMPy), SSP 2.0 files by cosim's own
structure check (:mod:`cosim.ssp.check`); either way a foreign file's schema problems
are warnings (``SystemStructureDescription.schema_problems``), never a refusal.
"""

from __future__ import annotations

import functools
import logging
import os
from pathlib import Path

import fmpy
from lxml import etree

from ..archive import CACHE
from ..errors import SspError
from .annotations import component_settings, master_settings, read_annotations
from .check import check_structure
from .model import (
    SIGNAL_TYPES,
    Component,
    Connection,
    Connector,
    DefaultExperiment,
    DictionaryReference,
    MappingEntry,
    ParameterBinding,
    SignalDictionary,
    System,
    SystemStructureDescription,
)
from .ssv import load_xml_file, read_mapping, read_parameter_set, read_transformation
from .units_xml import read_units
from .xml import NS, local

__all__ = ["open_ssp", "read_ssd", "schema_problems"]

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
    "unspecified",
    "inputOutput",
}
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_TYPE = "application/x-ssp-definition"
SSP_TYPE = "application/x-ssp-package"


def open_ssp(path: str | Path) -> tuple[Path, Path]:
    """Return (root folder, SSD file) of an .ssp archive, an unpacked folder or an .ssd file.

    Archives are extracted safely, once per process, into a temporary folder. An
    archive or folder may name another SSD than ``SystemStructure.ssd`` (a variant) as
    ``PACKAGE.ssp#Variant.ssd``.
    """
    text = str(path)
    variant = None
    if "#" in text and not Path(text).exists():
        text, variant = text.split("#", 1)
    p = Path(text)
    if not p.exists():
        raise SspError(f"The system '{p}' does not exist. Give an .ssp file, a folder or an .ssd file.")
    name = variant or "SystemStructure.ssd"
    if p.is_dir():
        ssd = p / name
        if not ssd.exists():
            raise SspError(f"The folder '{p}' has no {name}.")
        return p, ssd
    if p.suffix.lower() == ".ssd":
        return p.parent, p
    root, _ = CACHE.extract(p)
    ssd = root / name
    if not ssd.exists():
        others = sorted(f.name for f in root.glob("*.ssd"))
        hint = f" It has {', '.join(others)}; name one as '{p}#{others[0]}'." if others else ""
        raise SspError(f"The archive '{p}' has no {name} at its root.{hint}")
    return root, ssd


@functools.lru_cache(maxsize=1)
def _schema_10() -> etree.XMLSchema:
    d = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
    return etree.XMLSchema(file=os.path.join(d, "SystemStructureDescription.xsd"))


def schema_problems(root: etree._Element, version: str) -> tuple[str, ...]:
    """Return where an SSD departs from the SSP schema of its version (may be empty).

    ``1.0``: the official SSP 1.0 XML schema; ``2.0`` (and anything else): cosim's own
    structure check of SSP 2.0 (see :mod:`cosim.ssp.check` for what it covers).
    """
    if version == "1.0":
        try:
            schema = _schema_10()
        except (etree.XMLSchemaParseError, OSError) as e:  # pragma: no cover - a broken FMPy install
            return (f"the SSP 1.0 schema could not be loaded ({e}); the file was not validated",)
        if schema.validate(root):
            return ()
        return tuple(f"line {e.line}: {e.message} (SSP 1.0 schema)" for e in schema.error_log)
    return tuple(check_structure(root, "SSP 2.0 structure check"))


def read_ssd(path: str | Path) -> SystemStructureDescription:
    """Read an SSP (archive, folder or .ssd file) into a :class:`SystemStructureDescription`."""
    root_dir, ssd_path = open_ssp(path)
    given = Path(str(path).split("#", 1)[0]) if "#" in str(path) else Path(path)
    shown = given if given.suffix.lower() == ".ssp" or given.is_dir() else ssd_path
    warnings: list[str] = []
    el = load_xml_file(ssd_path, "system structure description", warnings)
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
        raise SspError(f"'{file}' has no ssd:System element; an SSD describes one system.")
    reader = _Reader(root_dir, file, warnings)
    system = reader.system(sys_el)
    de_el = el.find("ssd:DefaultExperiment", NS)
    de = DefaultExperiment()
    if de_el is not None:
        de = DefaultExperiment(
            _float(de_el.get("startTime"), file, "startTime"),
            _float(de_el.get("stopTime"), file, "stopTime"),
            read_annotations(de_el.find("ssd:Annotations", NS), warnings),
        )
    annotations = read_annotations(el.find("ssd:Annotations", NS), warnings)
    return SystemStructureDescription(
        name=el.get("name") or system.name,
        version=version,
        system=system,
        path=ssd_path,
        root=root_dir,
        units=read_units(el.find("ssd:Units", NS), file),
        default_experiment=de,
        master=master_settings(de.annotations + annotations + system.annotations, file),
        annotations=annotations,
        schema_problems=problems,
        warnings=tuple(warnings),
        source=given,
    )


def _float(v: str | None, file: str, what: str) -> float | None:
    if v is None:
        return None
    try:
        return float(v)
    except ValueError as e:
        raise SspError(f"'{file}': attribute {what}='{v}' is not a number.") from e


def _element(v: str | None) -> str | None:
    """startElement/endElement: absent and empty both name the enclosing system."""
    return v if v else None


def _indices(v: str | None, file: str, what: str) -> tuple[int, ...]:
    if not v:
        return ()
    try:
        return tuple(int(x) for x in v.split())
    except ValueError as e:
        raise SspError(f"'{file}': {what}='{v}' is not a list of integers.") from e


class _Reader:
    def __init__(self, root: Path, file: str, warnings: list[str], depth: int = 0) -> None:
        self.root = root
        self.file = file
        self.warnings = warnings
        self.depth = depth

    def connectors(self, parent: etree._Element, owner: str) -> tuple[Connector, ...]:
        out = []
        for c in parent.iterfind("ssd:Connectors/ssd:Connector", NS):
            name, kind = c.get("name"), c.get("kind")
            if not name:
                raise SspError(f"'{self.file}': a connector of '{owner}' lacks its name.")
            if not kind:
                self.warnings.append(
                    f"'{self.file}': connector '{owner}.{name}' has no kind; read as 'unspecified'"
                )
                kind = "unspecified"
            if kind not in _KINDS:
                raise SspError(
                    f"'{self.file}': connector '{owner}.{name}' has unknown kind '{kind}'; SSP knows "
                    f"{', '.join(sorted(_KINDS - {'inputOutput'}))}."
                )
            typ, unit = "Real", None
            for t in c:
                if isinstance(t.tag, str) and local(t.tag) in _CONNECTOR_TYPES:
                    typ = _CONNECTOR_TYPES[local(t.tag)]
                    unit = t.get("unit")
                    break
            dims: list[int | None] = []
            for d in c.iterfind("ssc:Dimension", NS):
                size = d.get("size")
                try:
                    dims.append(int(size) if size is not None else None)
                except ValueError as e:
                    raise SspError(
                        f"'{self.file}': connector '{owner}.{name}' has a Dimension size '{size}' that is "
                        "not an integer."
                    ) from e
            out.append(
                Connector(
                    name,
                    kind,
                    typ,
                    unit,
                    read_annotations(c.find("ssd:Annotations", NS), self.warnings),
                    tuple(dims),
                )
            )
        return tuple(out)

    def bindings(
        self, parent: etree._Element, owner: str, component_dir: Path | None = None
    ) -> tuple[ParameterBinding, ...]:
        out = []
        for b in parent.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            typ = b.get("type", "application/x-ssp-parameter-set")
            if typ != "application/x-ssp-parameter-set":
                raise SspError(
                    f"'{self.file}': the parameter binding of '{owner}' is of type '{typ}'; cosim reads "
                    "SSV parameter sets (application/x-ssp-parameter-set)."
                )
            src = b.get("source")
            base = self._base(b.get("sourceBase", "SSD"), owner, component_dir, "parameter binding")
            if src:
                path = base / src
                ssv = load_xml_file(path, f"parameter file of '{owner}'", self.warnings)
                file = _shown(path, self.root)
            else:
                values = b.find("ssd:ParameterValues", NS)
                ssv = values.find("ssv:ParameterSet", NS) if values is not None else None
                if ssv is None:
                    self.warnings.append(
                        f"'{self.file}': the parameter binding of '{owner}' has neither a source nor inline "
                        "ParameterValues; it binds nothing"
                    )
                    continue
                file = f"{self.file} (inline, {owner})"
            params, units = read_parameter_set(ssv, file)
            mapping: tuple[MappingEntry, ...] = ()
            mapped = False
            m = b.find("ssd:ParameterMapping", NS)
            if m is not None:
                mapped = True
                msrc = m.get("source")
                if msrc:
                    mbase = self._base(m.get("sourceBase", "SSD"), owner, component_dir, "parameter mapping")
                    mroot = load_xml_file(mbase / msrc, f"parameter mapping of '{owner}'", self.warnings)
                    mapping = read_mapping(mroot, msrc, self.warnings)
                else:
                    inline = m.find("ssm:ParameterMapping", NS)
                    if inline is not None:
                        mapping = read_mapping(inline, file, self.warnings)
            out.append(ParameterBinding(file, b.get("prefix", ""), params, mapping, units, mapped))
        return tuple(out)

    def _base(self, source_base: str, owner: str, component_dir: Path | None, what: str) -> Path:
        if source_base == "SSD":
            return self.root
        if source_base == "component":
            if component_dir is None:
                raise SspError(
                    f"'{self.file}': the {what} of '{owner}' uses sourceBase=\"component\", which only a "
                    "component (an FMU or a referenced SSP) can have."
                )
            return component_dir
        raise SspError(
            f"'{self.file}': the {what} of '{owner}' has sourceBase='{source_base}'; SSP allows 'SSD' "
            "or 'component'."
        )

    def component(self, c: etree._Element, systems: list[System]) -> Component | None:
        name, source = c.get("name"), c.get("source")
        if not name:
            raise SspError(f"'{self.file}': a component lacks its name attribute.")
        typ = (c.get("type") or FMU_TYPE).split(";")[0].strip()
        anns = read_annotations(c.find("ssd:Annotations", NS), self.warnings)
        where = f"{self.file}, component '{name}'"
        settings = component_settings(anns, where)
        if source is None:
            raise SspError(
                f"'{self.file}': component '{name}' has no source attribute: in SSP 2.0 it is a design "
                "placeholder with no implementation, which cannot be simulated. Give it a source (an FMU "
                "or an SSP) before running the system."
            )
        if typ in (SSD_TYPE, SSP_TYPE):
            systems.append(self._referenced_system(c, name, source, typ))
            return None
        if typ != FMU_TYPE:
            raise SspError(
                f"'{self.file}': component '{name}' is of type '{c.get('type')}'; cosim runs FMUs "
                f"({FMU_TYPE}) and referenced SSDs/SSPs ({SSD_TYPE}, {SSP_TYPE})."
            )
        implementation = c.get("implementation", "any")
        if implementation == "ScheduledExecution":
            raise SspError(
                f"'{self.file}': component '{name}' asks for implementation=\"ScheduledExecution\"; cosim "
                "runs FMUs as CoSimulation or ModelExchange."
            )
        fmu_dir = self._fmu_dir(source) if _has_component_base(c) else None
        return Component(
            name=name,
            source=source,
            type=typ,
            implementation=implementation,
            connectors=self.connectors(c, name),
            bindings=self.bindings(c, name, fmu_dir),
            annotations=anns,
            step_size=settings.step_size,
            tolerance=settings.tolerance,
            isolate=settings.isolate,
            sandbox=settings.sandbox,
            base=self.root,
        )

    def _fmu_dir(self, source: str) -> Path:
        fmu = self.root / source
        if not fmu.is_file():
            raise SspError(f"'{self.file}': the FMU '{source}' does not exist.")
        return CACHE.extract(fmu)[0]

    def _referenced_system(self, c: etree._Element, name: str, source: str, typ: str) -> System:
        """Read a component that is another SSD or SSP as a nested system of that name."""
        if self.depth > 8:
            raise SspError(f"'{self.file}': component '{name}' nests SSPs more than 8 levels deep.")
        target = self.root / source
        root_dir, ssd_path = open_ssp(target)
        warnings = self.warnings
        el = load_xml_file(ssd_path, f"system structure of component '{name}'", warnings)
        sys_el = el.find("ssd:System", NS)
        if sys_el is None:
            raise SspError(f"'{ssd_path}' (component '{name}' of '{self.file}') has no ssd:System.")
        inner = _Reader(root_dir, f"{self.file} -> {source}", warnings, self.depth + 1).system(sys_el)
        outer_bindings = self.bindings(c, name, root_dir)
        outer_connectors = self.connectors(c, name)
        declared = {k.name: k for k in inner.connectors}
        for k in outer_connectors:
            if k.name not in declared:
                warnings.append(
                    f"'{self.file}': component '{name}' declares connector '{k.name}', which the referenced "
                    f"system '{source}' does not have"
                )
        return System(
            name=name,
            components=inner.components,
            systems=inner.systems,
            connectors=inner.connectors or outer_connectors,
            connections=inner.connections,
            bindings=inner.bindings + outer_bindings,  # the referencing level binds last (wins)
            annotations=inner.annotations,
            dictionaries=inner.dictionaries,
            dictionary_refs=inner.dictionary_refs,
        )

    def dictionaries(self, s: etree._Element, owner: str) -> tuple[SignalDictionary, ...]:
        out = []
        for d in s.iterfind("ssd:SignalDictionaries/ssd:SignalDictionary", NS):
            name = d.get("name", "")
            src = d.get("source")
            if src:
                body = load_xml_file(
                    self.root / src, f"signal dictionary '{name}' of '{owner}'", self.warnings
                )
            else:
                found = d.find("ssb:SignalDictionary", NS)
                body = found if found is not None else d
            entries = []
            for e in body.iterfind("ssb:DictionaryEntry", NS):
                ename = e.get("name")
                if not ename:
                    continue
                typ, unit = "Real", None
                for t in e:
                    if isinstance(t.tag, str) and local(t.tag) in _CONNECTOR_TYPES:
                        typ, unit = _CONNECTOR_TYPES[local(t.tag)], t.get("unit")
                        break
                entries.append(Connector(ename, "inout", typ, unit))
            out.append(SignalDictionary(name, tuple(entries)))
        return tuple(out)

    def system(self, s: etree._Element) -> System:
        name = s.get("name") or "system"
        comps: list[Component] = []
        subs: list[System] = []
        refs: list[DictionaryReference] = []
        elements = s.find("ssd:Elements", NS)
        if elements is not None:
            for e in elements:
                if not isinstance(e.tag, str):
                    continue
                kind = local(e.tag)
                if kind == "Component":
                    comp = self.component(e, subs)
                    if comp is not None:
                        comps.append(comp)
                elif kind == "System":
                    subs.append(self.system(e))
                elif kind == "SignalDictionaryReference":
                    refs.append(
                        DictionaryReference(
                            e.get("name", ""), e.get("dictionary", ""), self.connectors(e, name)
                        )
                    )
                else:
                    raise SspError(
                        f"'{self.file}': unknown element '{kind}' in system '{name}'; SSP elements are "
                        "Component, System and SignalDictionaryReference."
                    )
        conns = []
        for c in s.iterfind("ssd:Connections/ssd:Connection", NS):
            sc, ec = c.get("startConnector"), c.get("endConnector")
            if not sc or not ec:
                raise SspError(
                    f"'{self.file}': a connection in system '{name}' (line {c.sourceline}) lacks its "
                    "startConnector or endConnector."
                )
            conns.append(
                Connection(
                    _element(c.get("startElement")),
                    sc,
                    _element(c.get("endElement")),
                    ec,
                    c.get("suppressUnitConversion", "false") in ("true", "1"),
                    read_transformation(c, self.file, self.warnings),
                    _indices(c.get("startIndices"), self.file, "startIndices"),
                    _indices(c.get("endIndices"), self.file, "endIndices"),
                )
            )
        return System(
            name=name,
            components=tuple(comps),
            systems=tuple(subs),
            connectors=self.connectors(s, name),
            connections=tuple(conns),
            bindings=self.bindings(s, name),
            annotations=read_annotations(s.find("ssd:Annotations", NS), self.warnings),
            dictionaries=self.dictionaries(s, name),
            dictionary_refs=tuple(refs),
        )


def _has_component_base(c: etree._Element) -> bool:
    return any(
        b.get("sourceBase") == "component" or (m is not None and m.get("sourceBase") == "component")
        for b in c.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS)
        for m in [b.find("ssd:ParameterMapping", NS)]
    )


def _shown(path: Path, root: Path) -> str:
    try:
        return str(path.relative_to(root))
    except ValueError:
        return str(path)
