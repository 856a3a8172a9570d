"""In-memory recorder: the results of a run as numpy arrays (the Python API's default)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .selection import RecorderBase

__all__ = ["MemoryRecorder"]


class MemoryRecorder(RecorderBase):
    """Keeps every sample; :meth:`arrays` returns ``{"comp.var": array}`` and times."""

    def __init__(self, patterns: Sequence[str] = (), interval: float | None = None) -> None:
        super().__init__(patterns, interval)
        self.rows: dict[str, list[NDArray[np.float64]]] = {}
        self.times: dict[str, list[float]] = {}

    def start(self, execution) -> None:  # type: ignore[no-untyped-def]
        """Prepare the readers."""
        self._setup(execution)
        for name in self.readers:
            self.rows[name] = []
            self.times[name] = []

    def sample(self, tick: int, time: float) -> None:
        """Keep a copy of each due component's values."""
        for name, read in self.readers.items():
            if tick % self.periods[name] == 0:
                self.rows[name].append(read().copy())
                self.times[name].append(time)

    def finish(self, result: Any) -> None:
        """Nothing to close."""

    def component(self, name: str) -> tuple[NDArray[np.float64], dict[str, NDArray[Any]]]:
        """Return (time, {variable: values}) of one component."""
        ports = self.ports.get(name, [])
        data = np.array(self.rows.get(name, []), dtype=float).reshape(-1, len(ports))
        out: dict[str, NDArray[Any]] = {}
        for j, p in enumerate(ports):
            col = data[:, j]
            st = p.variable.signal_type
            out[p.variable.name] = (
                col.astype(np.int64) if st == "Integer" else col.astype(bool) if st == "Boolean" else col
            )
        return np.array(self.times.get(name, []), dtype=float), out

    def arrays(self) -> dict[str, NDArray[Any]]:
        """Return ``{"comp.var": values}`` plus ``"comp.time"`` per component."""
        out: dict[str, NDArray[Any]] = {}
        for name in self.ports:
            t, vals = self.component(name)
            if not vals:
                continue
            out[f"{name}.time"] = t
            for k, v in vals.items():
                out[f"{name}.{k}"] = v
        return out
