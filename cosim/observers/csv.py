"""CSV recorder in the FMI cross-check format: quoted header, ``time`` first."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from .selection import RecorderBase

__all__ = ["CsvRecorder"]


class CsvRecorder(RecorderBase):
    """Writes every recorded variable as one column, one row per recording interval.

    Column names are the FMU's variable names in a single-FMU run and
    ``component.variable`` in a system.
    """

    def __init__(self, path: str | Path, patterns: Sequence[str] = (), interval: float | None = None) -> None:
        super().__init__(patterns, interval)
        self.path = Path(path)
        self._f: TextIO | None = None

    def start(self, execution) -> None:  # type: ignore[no-untyped-def]
        """Open the file and write the header."""
        self._setup(execution)
        single = len(execution.structure.components) == 1 and execution.structure.ssd is None
        cols = []
        for ports in self.ports.values():
            cols += [p.variable.name if single else p.name for p in ports]
        self.period = min(self.periods.values()) if self.periods else 1
        self._f = open(self.path, "w", newline="")  # noqa: SIM115 (closed in finish)
        self._f.write(",".join('"' + c.replace('"', '""') + '"' for c in ["time", *cols]) + "\n")
        self._types = [p.variable.signal_type for ps in self.ports.values() for p in ps]

    def sample(self, tick: int, time: float) -> None:
        """Write a row at the recording interval."""
        if tick % self.period or self._f is None:
            return
        vals = [repr(float(time))]
        for name in self.ports:
            if name in self.readers:
                vals += [_fmt(x) for x in self.readers[name]()]
        j = 1
        for i, typ in enumerate(self._types):
            if typ != "Real":
                vals[j + i] = str(int(float(vals[j + i])))
        self._f.write(",".join(vals) + "\n")

    def finish(self, result) -> None:  # type: ignore[no-untyped-def]
        """Close the file (whatever happened)."""
        if self._f is not None:
            self._f.close()
            self._f = None


def _fmt(x: float) -> str:
    if math.isnan(x):
        return "nan"
    return repr(float(x))
