"""The plain, immutable data model of an SSP system, as read from its files.

Names follow the SSP standard's own attribute names (``startElement``,
``suppressUnitConversion``) in snake_case, so the standard documents the model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..coupling import Coupling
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
    "SignalDictionary",
    "DictionaryReference",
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
    "Int8": "Integer",
    "UInt8": "Integer",
    "Int16": "Integer",
    "UInt16": "Integer",
    "Int32": "Integer",
    "UInt32": "Integer",
    "Int64": "Integer",
    "UInt64": "Integer",
    "Boolean": "Boolean",
    "String": "String",
    "Enumeration": "Integer",
    "Binary": "Binary",
    "Clock": "Clock",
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
    """A connector of a component or system.

    ``dimensions`` (SSP 2.0 ``ssc:Dimension``) gives an array connector's sizes; a size
    set by ``sizeConnector`` is ``None`` (known only from the FMU).
    """

    name: str
    kind: str
    type: str = "Real"
    unit: str | None = None
    annotations: tuple[Annotation, ...] = ()
    dimensions: tuple[int | None, ...] = ()


@dataclass(frozen=True)
class Connection:
    """A connection; an element of None (absent or empty in the file) is the enclosing system.

    ``start_indices``/``end_indices`` (SSP 2.0) restrict the link to one element of an
    array connector, as the 1-based indices written in the file.
    """

    start_element: str | None
    start_connector: str
    end_element: str | None
    end_connector: str
    suppress_unit_conversion: bool = False
    transformation: LinearTransformation | None = None
    start_indices: tuple[int, ...] = ()
    end_indices: tuple[int, ...] = ()


@dataclass(frozen=True)
class ParameterValue:
    """One parameter of an SSV parameter set (an SSP 2.0 array value is a tuple, row-major)."""

    name: str
    type: str
    value: float | int | bool | str | tuple[float | int | bool | str, ...]
    unit: str | None = None


@dataclass(frozen=True)
class MappingEntry:
    """One SSM entry: parameter ``source`` is applied to variable ``target``."""

    source: str
    target: str
    transformation: LinearTransformation | None = None


@dataclass(frozen=True)
class ParameterBinding:
    """An ``ssd:ParameterBinding``: values from an SSV (inline or a file), maybe mapped.

    ``prefix`` is prepended to every parameter name before names are resolved and mapped
    (SSP 1.0/2.0). ``mapped`` tells whether a ParameterMapping is attached: then only
    the mapped parameters apply, under their target names (even if the mapping is empty).
    """

    file: str
    prefix: str = ""
    parameters: tuple[ParameterValue, ...] = ()
    mapping: tuple[MappingEntry, ...] = ()
    units: tuple[Unit, ...] = ()
    mapped: bool = False


@dataclass(frozen=True)
class SignalDictionary:
    """An ``ssd:SignalDictionary`` of a system: its entries as connectors (name, type, unit)."""

    name: str
    entries: tuple[Connector, ...] = ()


@dataclass(frozen=True)
class DictionaryReference:
    """An ``ssd:SignalDictionaryReference`` element: connectors that name dictionary entries."""

    name: str
    dictionary: str
    connectors: tuple[Connector, ...] = ()


@dataclass(frozen=True)
class Component:
    """An ``ssd:Component``: usually an FMU.

    ``implementation`` is the SSD's attribute: ``any`` (the default: co-simulation when
    the FMU has it, else model exchange), ``CoSimulation`` or ``ModelExchange``.
    ``tolerance`` is the relative tolerance a model-exchange FMU is integrated with,
    from the SSD's annotations (cosim's or OpenModelica's).
    """

    name: str
    source: str
    type: str = "application/x-fmu-sharedlibrary"
    implementation: str = "any"
    connectors: tuple[Connector, ...] = ()
    bindings: tuple[ParameterBinding, ...] = ()
    annotations: tuple[Annotation, ...] = ()
    step_size: float | None = None
    tolerance: float | None = None
    #: ``cosim:Component isolate="true"``: host this FMU in a worker process of its own
    isolate: bool = False
    #: ``cosim:Component sandbox="true"``: an untrusted FMU, confined by the kernel in its worker
    sandbox: bool = False
    #: the folder ``source`` is relative to (the SSD's own, for a component of a referenced SSP)
    base: Path | None = None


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
    dictionaries: tuple[SignalDictionary, ...] = ()
    dictionary_refs: tuple[DictionaryReference, ...] = ()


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
    #: relative tolerance for model-exchange FMUs (cosim's, OpenModelica's annotations)
    tolerance: float | None = None
    algorithm: str | None = None
    stop_when: str | None = None
    #: ``module:function`` that adds a scenario's own keys to the run summary
    summary: str | None = None
    #: ``module:function`` that ``cosim plot`` calls to draw a recording of this system
    plot: str | None = None
    #: ``module:Class`` of the system's Foxglove scene (:mod:`cosim.observers.foxglove`)
    scene: str | None = None
    #: algebraic loops, extrapolation and the adaptive master's tolerances (:mod:`cosim.coupling`)
    coupling: Coupling | None = None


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
    #: where the file departs from the SSP schema of its version (warnings; errors with --strict)
    schema_problems: tuple[str, ...] = ()
    #: other recoverable defects the reader worked around (undeclared prefixes, ignored parts)
    warnings: tuple[str, ...] = ()
    #: the file the user gave (an .ssp archive, a folder or the .ssd), for messages
    source: Path | None = None
    #: what makes it unrunnable, all at once (an OSP system structure's unconnectable groups)
    problems: tuple[str, ...] = ()
    #: what breaks an interface contract but runs (an OSP-IS group of another kind, unit or axis)
    contract_problems: tuple[str, ...] = ()
