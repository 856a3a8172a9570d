"""Which variables a recorder records: outputs by default, plus ``--record`` patterns."""

from __future__ import annotations

import fnmatch
import re
from collections.abc import Callable, Sequence

from ..errors import UsageError
from ..signals import element_ports, n_elements
from ..system import Port, SystemStructure

__all__ = ["select_ports", "RecorderBase"]


def _matcher(pattern: str, names: set[str]) -> Callable[[str], bool]:
    """How a ``--record`` pattern matches a name: exactly if it is a name, else as a glob.

    Modelica and FMI names hold brackets (``x[1]``, ``outputs[2]``) that a glob would read
    as a character class, so a pattern that equals a variable's name matches that variable
    only; otherwise it is a glob in which ``[`` and ``]`` also match themselves.
    """
    if pattern in names:
        return lambda n: n == pattern
    lit = re.compile(
        "".join(".*" if c == "*" else "." if c == "?" else re.escape(c) for c in pattern) + r"\Z"
    )
    glob = re.compile(fnmatch.translate(pattern))
    return lambda n: bool(lit.match(n) or glob.match(n))


def select_ports(
    structure: SystemStructure, patterns: Sequence[str] = (), outputs: bool = True
) -> dict[str, list[Port]]:
    """Return the recorded ports by component, in declaration order.

    Parameters
    ----------
    structure
        The system.
    patterns
        Extra variables as ``comp.var`` names or globs (in a single-FMU run, the FMU's own
        variable names also match). An exact name always wins over a glob reading of it.
        Locals, states, parameters and inputs are welcome.
    outputs
        Include every output of every component (and of the top-level system).
    """
    single = len(structure.components) == 1 and structure.ssd is None
    out: dict[str, list[Port]] = {}
    names: set[str] = set()
    for name, c in structure.components.items():
        for v in c.model.variables:
            for p in element_ports(Port(name, v)):
                names.add(p.name)
                if single:
                    names.add(p.variable.name)
            names.add(f"{name}.{v.name}")
            if single:
                names.add(v.name)
    system_ports = list(structure.system_inputs.values()) + [c.target for c in structure.system_outputs]
    names.update(p.name for p in system_ports)
    matchers = {pat: _matcher(pat, names) for pat in patterns}
    matched = dict.fromkeys(patterns, False)
    for name, c in structure.components.items():
        ports = []
        for v in c.model.variables:
            if v.signal_type not in ("Real", "Integer", "Boolean") or n_elements(v) < 0:
                continue
            take = outputs and v.causality == "output"
            for p in element_ports(Port(name, v)):
                full = p.name
                t = take
                for pat, m in matchers.items():
                    if (
                        m(full)
                        or (single and m(p.variable.name))
                        or (p.variable.array and m(f"{name}.{v.name}"))
                    ):
                        t = True
                        matched[pat] = True
                if t:
                    ports.append(p)
        out[name] = ports
    if system_ports:
        sys_ports = []
        for p in system_ports:
            take = outputs
            for pat, m in matchers.items():
                if m(p.name):
                    take = True
                    matched[pat] = True
            if take:
                sys_ports.append(p)
        out[structure.system_name] = sys_ports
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
