"""OSP-IS, the Open Simulation Platform's interface specification, and libcosim's system files.

- :mod:`.model_description`: an FMU's variable groups (``OspModelDescription.xml``);
- :mod:`.structure`: ``OspSystemStructure.xml`` read as an SSD (``cosim run`` and
  ``cosim validate`` take it, or its folder);
- :mod:`.check`: the checks of its connections (kinds, sizes, causalities, units, axes);
- :mod:`.functions`: libcosim's functions as FMUs;
- :mod:`.export`: ``cosim export-osp``, an SSP written as an OSP system structure.
"""

from .model_description import (
    OspGroup,
    OspModelDescription,
    OspVariable,
    find_model_description,
    read_model_description,
)
from .structure import is_osp, osp_file, read_osp

__all__ = [
    "OspGroup",
    "OspModelDescription",
    "OspVariable",
    "find_model_description",
    "read_model_description",
    "is_osp",
    "osp_file",
    "read_osp",
]
