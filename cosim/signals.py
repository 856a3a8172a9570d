"""Signals: where every exchanged value lives, and the read-only view observers are given.

The algorithm keeps one numpy vector per signal type (Real, Integer, Boolean); each source
variable has its slots in one of them (an FMI 3.0 array variable a run of slots, row-major).
:class:`SignalTable` says where; :class:`Signals` is what an observer sees of it through
:attr:`cosim.execution.Execution.signals`: the vectors after each step, and their slots.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import SimulationError
from .fmi import Variable
from .system import Port

__all__ = ["SignalTable", "Signals", "element_names", "element_ports", "n_elements", "DTYPE"]

#: the numpy type of each signal type's vector
DTYPE = {"Real": np.float64, "Integer": np.int64, "Boolean": np.bool_}


def element_names(v: Variable) -> list[str]:
    """Names of an FMI 3.0 array variable's elements (row-major, 1-based): ``x[1]``, ``A[1,2]``."""
    if not v.shape:
        return [v.name]
    return [
        f"{v.name}[{','.join(str(i + 1) for i in idx)}]"
        for idx in itertools.product(*(range(d) for d in v.shape))
    ]


def element_ports(port: Port) -> list[Port]:
    """Return a port, or for an FMI 3.0 array one port per element (named ``x[1]``...)."""
    v = port.variable
    if not v.shape:
        return [port]
    return [
        Port(port.component, dataclasses.replace(v, name=n, shape=(), array=v.name, index=i))
        for i, n in enumerate(element_names(v))
    ]


def n_elements(v: Variable) -> int:
    """Return the number of values of a variable (1 for a scalar; -1 if an array's size is not fixed)."""
    n = 1
    for d in v.shape:
        if d < 0:
            return -1
        n *= d
    return n


@dataclass
class SignalTable:
    """Where each source variable's current value lives: (signal type, first slot).

    An FMI 3.0 array variable takes ``width[name]`` consecutive slots, row-major.
    """

    slots: dict[str, tuple[str, int]] = field(default_factory=dict)
    width: dict[str, int] = field(default_factory=dict)
    sizes: dict[str, int] = field(default_factory=lambda: {"Real": 0, "Integer": 0, "Boolean": 0})
    names: dict[str, list[str]] = field(default_factory=lambda: {"Real": [], "Integer": [], "Boolean": []})
    owners: dict[str, list[tuple[str, str]]] = field(
        default_factory=lambda: {"Real": [], "Integer": [], "Boolean": []}
    )
    by_component: dict[str, list[tuple[Variable, str, int]]] = field(default_factory=dict)

    def add(self, port: Port) -> tuple[str, int]:
        """Give ``port`` its slots (once) and return (signal type, first slot)."""
        key = port.name
        if key not in self.slots:
            st = port.variable.signal_type
            n = n_elements(port.variable)
            if st not in DTYPE or n < 0:
                kind = port.variable.type + (" array sized by a structural parameter" if n < 0 else "")
                raise SimulationError(
                    f"Variable '{key}' is of type {kind}; "
                    "cosim exchanges Real, Integer and Boolean signals (scalars and fixed-size arrays). "
                    "Leave it unconnected or convert it in the FMU."
                )
            start = self.sizes[st]
            self.slots[key] = (st, start)
            self.width[key] = n
            self.sizes[st] += n
            for i, e in enumerate(element_names(port.variable)):
                self.names[st].append(f"{port.component}.{e}")
                self.owners[st].append((port.component, e))
                if port.variable.shape:
                    self.slots[f"{port.component}.{e}"] = (st, start + i)
            self.by_component.setdefault(port.component, []).append((port.variable, st, start))
        return self.slots[key]


@dataclass(frozen=True)
class Signals:
    """What observers see of the signals: the vectors (read them, never write) and the table.

    ``values[signal type]`` is the live vector (its contents change every step; copy what
    you keep); ``table.slots["comp.var"]`` is (signal type, first slot), ``table.owners``
    the (component, variable) of every slot.
    """

    values: dict[str, NDArray[Any]]
    table: SignalTable

    def slot(self, name: str) -> tuple[str, int] | None:
        """Return (signal type, slot) of output ``comp.var``, or None if it has none."""
        return self.table.slots.get(name)
