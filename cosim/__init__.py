"""cosim: an FMI/SSP co-simulation engine.

Load an SSP system of FMI 1.0/2.0/3.0 co-simulation FMUs, step it with a fixed-step
multi-rate master, record it to MCAP or CSV, and check its interface contracts.
"""

from __future__ import annotations

__version__ = "0.1.0"

# first, before numpy loads: the numerical libraries' CPU choices pinned (cosim.numerics)
from .numerics import PINNED  # noqa: F401  (isort: skip)
from .api import SimulationResult, load, simulate
from .campaign import campaign
from .errors import CosimError
from .execution import Execution, RunOptions, RunResult
from .system import SystemStructure, load_system

__all__ = [
    "__version__",
    "CosimError",
    "Execution",
    "RunOptions",
    "RunResult",
    "SimulationResult",
    "SystemStructure",
    "campaign",
    "load",
    "load_system",
    "simulate",
]
