"""Which variables a recorder records: outputs by default, plus ``--record`` patterns."""

from __future__ import annotations

import fnmatch
from collections.abc import Sequence

from ..errors import UsageError
from ..system import Port, SystemStructure

__all__ = ["select_ports", "RecorderBase"]


def select_ports(
    structure: SystemStructure, patterns: Sequence[str] = (), outputs: bool = True
) -> dict[str, list[Port]]:
    """Return the recorded ports by component, in declaration order.

    Parameters
    ----------
    structure
        The system.
    patterns
        Extra variables as ``comp.var`` globs (in a single-FMU run, the FMU's own
        variable names also match). Locals, states, parameters and inputs are welcome.
    outputs
        Include every output of every component.
    """
    single = len(structure.components) == 1 and structure.ssd is None
    out: dict[str, list[Port]] = {}
    matched = dict.fromkeys(patterns, False)
    for name, c in structure.components.items():
        ports = []
        for v in c.model.variables:
            if v.signal_type not in ("Real", "Integer", "Boolean") or not v.is_scalar:
                continue
            full = f"{name}.{v.name}"
            take = outputs and v.causality == "output"
            for pat in patterns:
                if fnmatch.fnmatchcase(full, pat) or (single and fnmatch.fnmatchcase(v.name, pat)):
                    take = True
                    matched[pat] = True
            if take:
                ports.append(Port(name, v))
        out[name] = ports
    missing = [p for p, ok in matched.items() if not ok]
    if missing:
        raise UsageError(
            f"--record {','.join(missing)}: no variable matches. Use component.variable names "
            "(globs allowed, e.g. 'vehicle.eta.*'); `cosim inspect` lists them."
        )
    return out


class RecorderBase:
    """Shared sampling logic: each component is sampled at its own period.

    A component's channel is sampled every ``max(interval, its step)`` (a multiple of
    its step), since its outputs change only when it steps.
    """

    def __init__(
        self, patterns: Sequence[str] = (), interval: float | None = None, outputs: bool = True
    ) -> None:
        self.patterns = list(patterns)
        self.interval = interval
        self.outputs = outputs

    def _setup(self, execution) -> None:  # type: ignore[no-untyped-def]
        self.execution = execution
        self.ports = select_ports(execution.structure, self.patterns, self.outputs)
        grid = execution.grid
        k = 1 if not self.interval else max(1, grid.ticks(self.interval))
        self.periods = {}
        self.readers = {}
        for name, ports in self.ports.items():
            if not ports:
                continue
            dec = execution.decimations[name]
            self.periods[name] = max(dec, -(-k // dec) * dec)
            self.readers[name] = execution.reader(ports)
