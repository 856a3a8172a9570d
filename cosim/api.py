"""The Python API: load a system, override parameters, run it, get arrays back.

>>> import cosim
>>> system = cosim.load("scenarios/station_keeping.ssp")   # doctest: +SKIP
>>> res = cosim.simulate(system, stop_time=60, seed=1)     # doctest: +SKIP
>>> res["hydrodynamics.eta.x"], res["hydrodynamics.time"]  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from numpy.typing import NDArray

from .checkpoint import Checkpoint
from .coupling import Coupling
from .execution import Execution, Observer, RunOptions, RunResult
from .observers import CsvRecorder, McapRecorder, MemoryRecorder
from .system import SystemStructure, load_system

__all__ = ["load", "simulate", "SimulationResult"]


def load(path: str | Path) -> SystemStructure:
    """Load an SSP (archive, folder or .ssd) or a single FMU, resolved but not instantiated."""
    return load_system(path)


@dataclass
class SimulationResult:
    """The outcome of :func:`simulate` and the recorded values."""

    result: RunResult
    recorder: MemoryRecorder

    def __getitem__(self, name: str) -> NDArray[Any]:
        """``res["comp.var"]`` (or ``res["comp.time"]``)."""
        arrays = self.arrays
        if name in arrays:
            return arrays[name]
        raise KeyError(f"{name!r} was not recorded; recorded: {', '.join(sorted(arrays))}")

    @property
    def arrays(self) -> dict[str, NDArray[Any]]:
        """Every recorded variable as ``{"comp.var": array}``."""
        if not hasattr(self, "_arrays"):
            self._arrays = self.recorder.arrays()
        return self._arrays


def simulate(
    system: SystemStructure | str | Path,
    *,
    start_time: float | None = None,
    stop_time: float | None = None,
    step_size: float | None = None,
    params: Mapping[str, Any] | None = None,
    algorithm: str | None = None,
    stop_when: str | None = None,
    seed: int | None = None,
    record: Sequence[str] = (),
    interval: float | None = None,
    output: str | Path | None = None,
    inputs: Mapping[str, Any] | None = None,
    observers: Sequence[Observer] = (),
    faults: Sequence[str | Path] = (),
    isolate: Sequence[str] | str = (),
    step_timeout: float | None = None,
    checkpoint_at: Sequence[float] = (),
    checkpoint_dir: str | Path | None = None,
    start_from: str | Path | Checkpoint | None = None,
    coupling: Coupling | None = None,
) -> SimulationResult:
    """Run ``system`` and return its recorded values.

    Parameters
    ----------
    system
        A loaded system or a path to one (.ssp, folder, .ssd, .fmu).
    start_time, stop_time, step_size
        Override the experiment (seconds). ``step_size`` is the base step.
    params
        ``{"comp.var": value}``, applied after the SSD's parameter bindings.
    algorithm
        ``"gauss-seidel"``, ``"jacobi"`` or ``"adaptive"`` (error-controlled steps,
        :mod:`cosim.adaptive`).
    stop_when
        A Boolean output ``comp.var`` that ends the run when true.
    seed
        Sets every component's ``seed`` parameter (derived per component).
    record
        Extra variables to record (globs), besides every output.
    interval
        Recording interval in seconds.
    output
        Also write an ``.mcap`` or ``.csv`` file.
    inputs
        ``{"comp.var": (times, values)}`` driving inputs from a table.
    observers
        Further observers.
    faults
        Fault scenario files (OSP's format, and cosim's extensions: :mod:`cosim.faults`).
    isolate
        Components to host in worker processes of their own (``"all"`` for every one).
    step_timeout
        Seconds an isolated FMU's call may take before its worker is killed.
    checkpoint_at
        Simulated times at which to write a checkpoint of the whole run (:mod:`cosim.checkpoint`)
        into ``checkpoint_dir`` (default: the working folder), named ``<system>.t<T>.checkpoint``.
    start_from
        Go on from a checkpoint (its file, or :func:`cosim.checkpoint.read_checkpoint`'s result):
        the system must be the checkpoint's; ``params`` may change its tunable parameters and
        inputs, ``seed`` the noise, ``faults`` add faults. The values recorded start at its time.
    coupling
        Algebraic loops (solved by default), extrapolation and the adaptive master's
        tolerances (:class:`cosim.coupling.Coupling`).

    Raises
    ------
    CosimError
        On bad input or a failed simulation (after the recordings are closed).
    """
    structure = system if isinstance(system, SystemStructure) else load_system(system)
    options = RunOptions(
        start_time=start_time,
        stop_time=stop_time,
        step_size=step_size,
        algorithm=algorithm,
        params=dict(params or {}),
        stop_when=stop_when,
        seed=seed,
        inputs=dict(inputs or {}),
        faults=list(faults),
        isolate=isolate,
        step_timeout=step_timeout,
        checkpoint_at=list(checkpoint_at),
        checkpoint_dir=None if checkpoint_dir is None else Path(checkpoint_dir),
        start_from=start_from,
        recording=None if output is None else Path(output).resolve(),
        coupling=coupling or Coupling(),
    )
    mem = MemoryRecorder(record, interval)
    obs: list[Observer] = [mem, *observers]
    if output is not None:
        out = Path(output)
        obs.append(
            CsvRecorder(out, record, interval)
            if out.suffix == ".csv"
            else McapRecorder(out, record, interval)
        )
    with Execution(structure, options, obs) as ex:
        result = ex.run()
    return SimulationResult(result, mem)
