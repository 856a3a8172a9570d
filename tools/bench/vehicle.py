"""Vehicle and ocean FMUs: wall time per simulated second at the scenario's rates.

Each FMU alone (through cosim, inputs at their start values, at its step in the
descent scenario), then the four coupled in scenarios/descent.ssp, with and without
MCAP recording. Target (issue 3): the four together under 2 ms per simulated second.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import cosim  # noqa: E402
from cosim.execution import Execution, RunOptions  # noqa: E402
from cosim.observers import McapRecorder  # noqa: E402

RATES = {"ocean": 0.1, "compression": 1.0, "thrusters": 0.1, "hydrodynamics": 0.1}  # as in scenarios/descent


def timed(
    system: object,
    stop: float,
    step: float | None = None,
    out: Path | None = None,
    params: dict[str, object] | None = None,
) -> float:
    obs = [McapRecorder(out)] if out else []
    opts = RunOptions(stop_time=stop, step_size=step, params=params or {})
    with Execution(system, opts, obs) as ex:  # type: ignore[arg-type]
        ex.initialize()
        t0 = time.perf_counter()
        ex.run()
        return time.perf_counter() - t0


def best_of(
    system: object, stop: float, step: float | None = None, repeat: int = 5, **kw: object
) -> tuple[float, float]:
    """(fastest, median) wall seconds of ``repeat`` runs: the fastest is the cost, the spread is
    the machine's noise (a shared VM here), as timeit reports it."""
    times = sorted(timed(system, stop, step, **kw) for _ in range(repeat))  # type: ignore[arg-type]
    return times[0], times[len(times) // 2]


def main() -> None:
    fmus = REPO / "build" / "fmus"
    stop = 600.0
    print(f"wall ms per simulated second ({stop:g} s simulated)")
    total = 0.0
    for name, h in RATES.items():
        system = cosim.load(fmus / f"{name}.fmu")
        ms = timed(system, stop, h) / stop * 1e3
        total += ms
        print(f"  {name:14} at {1 / h:4.0f} Hz: {ms:6.3f}")
    print(f"  {'sum':14}          {total:6.3f}")
    sys.path.insert(0, str(REPO / "tools"))
    from ssdgen import vehicle_only, write

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "vehicle"
        write(vehicle_only(), fmus, folder)
        (folder / "resources").mkdir()
        for name in RATES:
            (folder / "resources" / f"{name}.fmu").write_bytes((fmus / f"{name}.fmu").read_bytes())
        coupled = timed(cosim.load(folder), stop) / stop * 1e3
        rec = timed(cosim.load(folder), stop, out=Path(tmp) / "d.mcap") / stop * 1e3
    print(f"  the four coupled (SSP):          {coupled:6.3f}  (with MCAP recording: {rec:.3f})")
    full = timed(cosim.load(REPO / "scenarios" / "descent.ssp"), stop) / stop * 1e3
    print(f"  scenarios/descent.ssp (8 FMUs, with sensors and INS): {full:.3f}")
    print("Target (issue 3): the four together under 2 ms per simulated second at 10 Hz.")


if __name__ == "__main__":
    main()
