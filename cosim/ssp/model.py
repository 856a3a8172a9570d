"""The plain, immutable data model of an SSP system, as read from its files.

Names follow the SSP standard's own attribute names (``startElement``,
``suppressUnitConversion``) in snake_case, so the standard documents the model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..units import Unit

__all__ = [
    "SIGNAL_TYPES",
    "Annotation",
    "LinearTransformation",
    "Connector",
    "Connection",
    "ParameterValue",
    "MappingEntry",
    "ParameterBinding",
    "Component",
    "System",
    "DefaultExperiment",
    "MasterSettings",
    "SystemStructureDescription",
]


#: SSP/SSV value element name -> the signal type cosim stores it as (SSP 1.0 and 2.0 names)
SIGNAL_TYPES = {
    "Real": "Real",
    "Float64": "Real",
    "Float32": "Real",
    "Integer": "Integer",
    "Int32": "Integer",
    "Int64": "Integer",
    "Boolean": "Boolean",
    "String": "String",
    "Enumeration": "Integer",
    "Binary": "Binary",
}


@dataclass(frozen=True)
class Annotation:
    """An ``ssc:Annotation``: its type and its content as XML text."""

    type: str
    xml: str


@dataclass(frozen=True)
class LinearTransformation:
    """``target = factor * source + offset``, applied after unit conversion."""

    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Connector:
    """A connector of a component or system."""

    name: str
    kind: str
    type: str = "Real"
    unit: str | None = None
    annotations: tuple[Annotation, ...] = ()


@dataclass(frozen=True)
class Connection:
    """A connection; an element of None means the enclosing system itself."""

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    suppress_unit_conversion: bool = False
    transformation: LinearTransformation | None = None


@dataclass(frozen=True)
class ParameterValue:
    """One parameter of an SSV parameter set."""

    name: str
    type: str
    value: float | int | bool | str
    unit: str | None = None


@dataclass(frozen=True)
class MappingEntry:
    """One SSM entry: parameter ``source`` is applied to variable ``target``."""

    source: str
    target: str
    transformation: LinearTransformation | None = None


@dataclass(frozen=True)
class ParameterBinding:
    """An ``ssd:ParameterBinding``: values from an SSV (inline or a file), maybe mapped."""

    file: str
    prefix: str = ""
    parameters: tuple[ParameterValue, ...] = ()
    mapping: tuple[MappingEntry, ...] = ()
    units: tuple[Unit, ...] = ()


@dataclass(frozen=True)
class Component:
    """An ``ssd:Component``: usually an FMU."""

    name: str
    source: str
    type: str = "application/x-fmu-sharedlibrary"
    implementation: str = "CoSimulation"
    connectors: tuple[Connector, ...] = ()
    bindings: tuple[ParameterBinding, ...] = ()
    annotations: tuple[Annotation, ...] = ()
    step_size: float | None = None


@dataclass(frozen=True)
class System:
    """An ``ssd:System``: components, subsystems, connectors and connections."""

    name: str
    components: tuple[Component, ...] = ()
    systems: tuple[System, ...] = ()
    connectors: tuple[Connector, ...] = ()
    connections: tuple[Connection, ...] = ()
    bindings: tuple[ParameterBinding, ...] = ()
    annotations: tuple[Annotation, ...] = ()


@dataclass(frozen=True)
class DefaultExperiment:
    """``ssd:DefaultExperiment``."""

    start_time: float | None = None
    stop_time: float | None = None
    annotations: tuple[Annotation, ...] = ()


@dataclass(frozen=True)
class MasterSettings:
    """Master-algorithm settings from cosim's (or OSP's) annotations.

    See ``docs/ssp-annotations.md``.
    """

    base_step: float | None = None
    algorithm: str | None = None
    stop_when: str | None = None
    #: ``module:function`` that adds a scenario's own keys to the run summary
    summary: str | None = None
    #: ``module:function`` that ``cosim plot`` calls to draw a recording of this system
    plot: str | None = None


@dataclass(frozen=True)
class SystemStructureDescription:
    """A whole SSD, with where it came from."""

    name: str
    version: str
    system: System
    path: Path
    root: Path
    units: tuple[Unit, ...] = ()
    default_experiment: DefaultExperiment = field(default_factory=DefaultExperiment)
    master: MasterSettings = field(default_factory=MasterSettings)
    annotations: tuple[Annotation, ...] = ()
    schema_problems: tuple[str, ...] = ()
