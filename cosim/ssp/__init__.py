"""SSP reading: archives, SSD systems, SSV parameter sets, SSM mappings and units."""

from .model import (
    Annotation,
    Component,
    Connection,
    Connector,
    DefaultExperiment,
    LinearTransformation,
    MappingEntry,
    MasterSettings,
    ParameterBinding,
    ParameterValue,
    System,
    SystemStructureDescription,
)
from .ssd import open_ssp, read_ssd

__all__ = [
    "Annotation",
    "Component",
    "Connection",
    "Connector",
    "DefaultExperiment",
    "LinearTransformation",
    "MappingEntry",
    "MasterSettings",
    "ParameterBinding",
    "ParameterValue",
    "System",
    "SystemStructureDescription",
    "open_ssp",
    "read_ssd",
]
