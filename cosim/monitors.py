"""Run-time monitors: signals outside their declared range, and contracts the run does not keep.

A Real output that declares a min or a max (in its FMU, or in its connector's
``cosim:Contract``) is checked after every step: ``warn`` reports it once and counts it,
``stop`` ends the run with a :class:`~cosim.errors.RangeError` naming it. A connector whose
contract names a rate the run does not keep is listed once, at the start.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import CosimError, RangeError, UsageError
from .signals import Signals
from .ssp.annotations import Contract, connector_contract
from .system import SystemStructure
from .time import TimeGrid

__all__ = ["RangeMonitor", "contracts", "contract_rate_violations"]

log = logging.getLogger(__name__)


def contracts(structure: SystemStructure) -> dict[tuple[str, str], Contract]:
    """Return the connectors' cosim:Contract annotations by (component, connector)."""
    table: dict[tuple[str, str], Contract] = {}
    for name, info in structure.components.items():
        for k in info.connectors.values():
            try:
                c = connector_contract(k.annotations, f"{name}.{k.name}")
            except CosimError:
                continue  # `cosim validate` reports an unreadable contract
            if c is not None:
                table[(name, k.name)] = c
    return table


def contract_rate_violations(
    table: dict[tuple[str, str], Contract], grid: TimeGrid, decimations: dict[str, int]
) -> list[dict[str, Any]]:
    """List the connectors whose contract rate this run does not keep.

    A safety net: the master steps each component at its SSD step, which `cosim validate`
    checks against the contracts.
    """
    out: list[dict[str, Any]] = []
    for (name, conn), c in table.items():
        step = grid.h0 * decimations[name]
        if c.rate is None or abs(step * c.rate - 1.0) < 1e-9:
            continue
        out.append({"connector": f"{name}.{conn}", "contract_hz": c.rate, "actual_hz": 1.0 / step})
    if out:
        log.warning(
            "%d connector(s) run at another rate than their contract says, e.g. %s at %g Hz "
            "(contract %g Hz); see the summary's contract_violations",
            len(out), out[0]["connector"], out[0]["actual_hz"], out[0]["contract_hz"],
        )  # fmt: skip
    return out


class RangeMonitor:
    """Checks the Real outputs that declare a range after every step.

    ``violations`` holds, by ``comp.var``: (the first time, its value, how many steps).
    """

    def __init__(
        self, idx: NDArray[np.int64], lo: NDArray[np.float64], hi: NDArray[np.float64], signals: Signals,
        policy: str,
    ) -> None:  # fmt: skip
        self.idx, self.lo, self.hi = idx, lo, hi
        self.values = signals.values["Real"]
        self.owners = signals.table.owners["Real"]
        self.policy = policy
        self.violations: dict[str, tuple[float, float, int]] = {}

    @classmethod
    def build(
        cls, structure: SystemStructure, signals: Signals, table: dict[tuple[str, str], Contract], policy: str
    ) -> RangeMonitor | None:
        """Return the monitor of the outputs with a declared range (None: none, or policy off)."""
        if policy not in ("off", "warn", "stop"):
            raise UsageError(f"--range-policy {policy}: use off, warn or stop.")
        if policy == "off":
            return None
        idx, lo, hi = [], [], []
        for slot, (comp, var) in enumerate(signals.table.owners["Real"]):
            info = structure.components.get(comp)
            v = info.model.by_name.get(var) if info is not None else None
            if info is None or v is None:
                continue  # a system connector, or an element of an array
            a = v.min if v.min is not None else -math.inf
            b = v.max if v.max is not None else math.inf
            k = info.connectors.get(var)
            contract = table.get((comp, var))
            if contract is not None and (contract.min is not None or contract.max is not None):
                # the contract's range is in the connector's unit: into the FMU's
                c_lo = contract.min if contract.min is not None else -math.inf
                c_hi = contract.max if contract.max is not None else math.inf
                if k is not None and k.unit and v.unit and k.unit != v.unit:
                    conv = info.units.conversion(k.unit, v.unit)
                    if conv is not None:
                        c_lo, c_hi = sorted((conv(c_lo), conv(c_hi)))
                a, b = max(a, c_lo), min(b, c_hi)
            if not (math.isfinite(a) or math.isfinite(b)):
                continue
            idx.append(slot)
            lo.append(a)
            hi.append(b)
        if not idx:
            return None
        return cls(np.array(idx, dtype=np.int64), np.array(lo), np.array(hi), signals, policy)

    def check(self, t: float) -> None:
        """Look at the values after the step that ended at ``t``."""
        x = self.values[self.idx]
        bad = (x < self.lo) | (x > self.hi)
        if not bad.any():
            return
        for k in np.flatnonzero(bad):
            comp, var = self.owners[int(self.idx[k])]
            if self.policy == "stop":
                raise RangeError(comp, var, float(x[k]), t, float(self.lo[k]), float(self.hi[k]))
            key = f"{comp}.{var}"
            first = self.violations.get(key)
            if first is None:
                log.warning(
                    "%s = %r at t = %g s is outside its declared range [%g, %g] (reported once)",
                    key, float(x[k]), t, self.lo[k], self.hi[k],
                )  # fmt: skip
                self.violations[key] = (t, float(x[k]), 1)
            else:
                self.violations[key] = (first[0], first[1], first[2] + 1)
