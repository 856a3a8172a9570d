"""FMU import: the only part of cosim that talks to fmpy."""

from .model import SIGNAL_TYPE, FmuModel, Variable, load_model
from .slave import IoGroup, Slave, StepOutcome

__all__ = ["SIGNAL_TYPE", "FmuModel", "IoGroup", "Slave", "StepOutcome", "Variable", "load_model"]
