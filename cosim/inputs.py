"""Inputs driven from tables (``cosim run --input IN.csv``, ``simulate(inputs=...)``).

Linear interpolation between rows for continuous Reals, else the last row held. At a time
that appears twice in the table (a step), the later row applies from that time on, as in
the FMI cross-check input files. An input no connection feeds is set before each base step
(the native kernel keeps running); one that a connection also feeds is overridden after
the connection's transfer.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .algorithm import FixedStepAlgorithm
from .errors import InputError
from .fmi import Slave
from .system import Port, SystemStructure

__all__ = ["install_inputs", "table_function"]

log = logging.getLogger(__name__)


def install_inputs(
    structure: SystemStructure,
    alg: FixedStepAlgorithm,
    slaves: Mapping[str, Slave],
    inputs: Mapping[str, tuple[NDArray[Any], NDArray[Any]]],
    start_time: float,
) -> None:
    """Drive each ``comp.var`` of ``inputs`` from its (times, values) table."""
    connected = {c.target.name for c in structure.connections}
    for key, (times, values) in inputs.items():
        try:
            port = structure.port(key)
        except InputError as e:
            log.warning("--input column '%s' is left out: %s", key, e)
            continue
        if port.variable.causality not in ("input", "parameter"):
            log.warning("--input column '%s': %s is not an input (causality %s); ignored",
                        key, port.name, port.variable.causality)  # fmt: skip
            continue
        t_arr = np.asarray(times, dtype=float)
        v_arr = np.asarray(values, dtype=float)
        continuous = port.variable.signal_type == "Real" and port.variable.variability == "continuous"
        value_at = table_function(t_arr, v_arr, continuous)
        if port.component not in slaves:

            def drive(t: float, p: Port = port, f: Any = value_at) -> None:
                alg.set_system_value(p, f(t))

            alg.pre_tick.append(drive)
            drive(start_time)
            continue
        plan = alg.plan(port.component)
        io = plan.slave.io(port.variable.type, [port.variable.value_reference])

        def apply(t: float, io: Any = io, f: Any = value_at) -> None:
            io.values[0] = f(t)
            io.set()

        if port.name in connected:
            plan.overrides.append(apply)
        else:
            alg.pre_tick.append(apply)
            apply(start_time)


def table_function(
    times: NDArray[np.float64], values: NDArray[np.float64], continuous: bool
) -> Callable[[float], float]:
    """Return a function of time from a table: linear between rows (continuous) or held.

    A repeated time is a step, whose later row holds from that time on.
    """
    n = len(times)

    def at(t: float) -> float:
        i = int(np.searchsorted(times, t + 1e-12 * max(1.0, abs(t)), side="right")) - 1
        if i < 0:
            return float(values[0])
        if i >= n - 1 or not continuous:
            return float(values[min(i, n - 1)])
        t0, t1 = times[i], times[i + 1]
        if t1 <= t0:
            return float(values[i + 1])
        return float(values[i] + (values[i + 1] - values[i]) * (t - t0) / (t1 - t0))

    return at
