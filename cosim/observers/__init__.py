"""Observers: read-only watchers of a run (recorders and progress)."""

from .csv import CsvRecorder
from .mcap import McapRecorder, Recording, read_mcap
from .memory import MemoryRecorder
from .selection import select_ports

__all__ = ["CsvRecorder", "McapRecorder", "MemoryRecorder", "Recording", "read_mcap", "select_ports"]
