"""Reliability campaigns: many variants of one system, run in parallel, and what they say.

A campaign file (TOML) names the system, the seeds, the parameters to vary (levels: a full
factorial; distributions: sampled by ``grid``, ``random``, ``lhs`` or ``sobol`` from
``scipy.stats.qmc``) and optional fault files. Each case (parameter values, seed, fault file)
is one run of the system in a worker: a local process pool, or a Dask cluster (an existing
scheduler, or a LocalCluster). Results are written as cases finish: ``results.jsonl`` (one
line per case, flushed: a killed campaign keeps every finished case, and ``--resume`` skips
them) and ``results.parquet`` (rewritten from it, atomically). The report
(``report.md`` and figures) gives the success rate with its 95 % Wilson interval, per level
of each factor, the failures by phase and code, and with Sobol sampling the first-order and
total Sobol indices of success and of every metric.

File format::

    system = "scenarios/grasp.ssp"     # relative to the campaign file, else to the cwd
    stop_time = 300.0                   # optional; step = 0.1 too
    seeds = [1, 2, 3]                   # or a count: seeds = 20 (1..20)
    keep = "failed"                     # recordings kept: none | failed | all
    [parameters]
    "ocean.current_deep" = [0.0, 0.1, 0.2]
    "camera.c.g" = { distribution = "uniform", low = 0.05, high = 0.4 }
    [sampling]
    method = "sobol"                    # grid | random | lhs | sobol
    samples = 64                        # sobol: base samples N (N (d + 2) points)
    seed = 0
    [faults]
    files = ["scenarios/faults/dvl_dropout.json"]
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import threading
import time
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CosimError, InputError

__all__ = [
    "Campaign",
    "Factor",
    "load_campaign",
    "cases",
    "run",
    "campaign",
    "wilson",
    "sobol_from_design",
    "read_results",
    "report",
]

#: the summary's numbers that become result columns (when the system's summary has them)
METRICS = (
    "station_keeping_rms_m",
    "ee_error_pregrasp_m",
    "object_final_position_error_m",
    "ins_error_end_m",
    "ins_error_at_bottom_lock_m",
    "ins_error_pct_distance",
    "max_depth_m",
)
_DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("mean", "std"),
    "loguniform": ("low", "high"),
}
_METHODS = ("grid", "random", "lhs", "sobol")


@dataclass(frozen=True)
class Factor:
    """One varied parameter: ``levels`` (a list) or a ``distribution`` with its arguments."""

    name: str
    levels: tuple[Any, ...] = ()
    distribution: str | None = None
    args: tuple[float, ...] = ()

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Map unit-interval samples to the distribution's values."""
        from scipy import stats

        a, b = self.args
        if self.distribution == "uniform":
            return a + (b - a) * u
        if self.distribution == "loguniform":
            return np.exp(np.log(a) + (np.log(b) - np.log(a)) * u)
        if self.distribution == "normal":
            return stats.norm.ppf(u, loc=a, scale=b)
        return stats.lognorm.ppf(u, s=b, scale=math.exp(a))


@dataclass
class Campaign:
    """A parsed, validated campaign file."""

    path: Path
    system: Path
    seeds: list[int]
    factors: list[Factor]
    method: str = "grid"
    samples: int = 8
    sampling_seed: int = 0
    faults: list[Path] = field(default_factory=list)
    stop_time: float | None = None
    step: float | None = None
    keep: str = "failed"

    @property
    def sampled(self) -> list[Factor]:
        """The factors with a distribution."""
        return [f for f in self.factors if f.distribution]

    @property
    def leveled(self) -> list[Factor]:
        """The factors with levels."""
        return [f for f in self.factors if not f.distribution]


def _err(path: Path, key: str, what: str) -> InputError:
    return InputError(f"The campaign file '{path}', key '{key}': {what}. Nothing was run.")


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file: every key, every variable against the system, every range.

    Raises :class:`InputError` naming the file and the key before anything runs.
    """
    from .system import load_system

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as e:
        raise InputError(f"The campaign file '{path}' cannot be read ({e.strerror}).") from e
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"The campaign file '{path}' is not valid TOML: {e}.") from e
    known = {"system", "seeds", "parameters", "sampling", "faults", "stop_time", "step", "keep"}
    for k in data:
        if k not in known:
            raise _err(path, k, f"unknown key; the keys are {', '.join(sorted(known))}")
    if "system" not in data:
        raise _err(path, "system", "missing: name the .ssp (or folder, .fmu) to run")

    def resolve(p: str) -> Path:
        for base in (path.parent, Path.cwd()):
            if (base / p).exists():
                return (base / p).resolve()
        return (path.parent / p).resolve()

    system = resolve(str(data["system"]))
    if not system.exists():
        raise _err(path, "system", f"'{data['system']}' does not exist (looked beside the file, in the cwd)")
    seeds_raw = data.get("seeds", [1])
    if isinstance(seeds_raw, int) and not isinstance(seeds_raw, bool):
        if seeds_raw < 1:
            raise _err(path, "seeds", "a count must be at least 1")
        seeds = list(range(1, seeds_raw + 1))
    elif isinstance(seeds_raw, list) and all(isinstance(s, int) for s in seeds_raw) and seeds_raw:
        seeds = list(seeds_raw)
    else:
        raise _err(path, "seeds", "give a list of integers or a count")
    sampling = data.get("sampling", {})
    method = sampling.get("method", "grid")
    if method not in _METHODS:
        raise _err(path, "sampling.method", f"'{method}' is not one of {', '.join(_METHODS)}")
    samples = int(sampling.get("samples", 8))
    if samples < 1:
        raise _err(path, "sampling.samples", "must be at least 1")
    keep = data.get("keep", "failed")
    if keep not in ("none", "failed", "all"):
        raise _err(path, "keep", f"'{keep}': use none, failed or all")
    structure = load_system(system)
    factors = []
    for name, spec in data.get("parameters", {}).items():
        key = f"parameters.{name}"
        if structure.ssd is None:  # one FMU: its variables may be named without the component
            only = next(iter(structure.components))
            if not name.startswith(only + "."):
                name = f"{only}.{name}"
        try:
            port = structure.port(name)
        except CosimError as e:
            raise _err(path, key, f"no such variable in '{system.name}': {e}") from None
        v = port.variable
        if v.causality not in ("parameter", "input"):
            raise _err(path, key, f"'{name}' has causality {v.causality}: only parameters and inputs vary")
        lo = getattr(v, "min", None)
        hi = getattr(v, "max", None)

        def check(x: float, what: str, key: str = key, lo: Any = lo, hi: Any = hi) -> None:
            if (lo is not None and x < lo) or (hi is not None and x > hi):
                raise _err(path, key, f"{what} {x!r} is outside the variable's declared range [{lo}, {hi}]")

        if isinstance(spec, list):
            if not spec:
                raise _err(path, key, "an empty list of levels")
            for x in spec:
                if isinstance(x, int | float) and not isinstance(x, bool):
                    check(float(x), "the level")
            factors.append(Factor(name, levels=tuple(spec)))
        elif isinstance(spec, dict):
            dist = spec.get("distribution")
            if dist not in _DISTRIBUTIONS:
                raise _err(path, key, f"unknown distribution {dist!r}; use {', '.join(_DISTRIBUTIONS)}")
            try:
                args = tuple(float(spec[a]) for a in _DISTRIBUTIONS[dist])
            except KeyError as e:
                need = ", ".join(_DISTRIBUTIONS[dist])
                raise _err(path, key, f"the {dist} distribution needs {need}") from e
            if dist in ("uniform", "loguniform"):
                if not args[0] < args[1]:
                    raise _err(path, key, "low must be below high")
                check(args[0], "low")
                check(args[1], "high")
            elif args[1] <= 0:
                raise _err(path, key, "std must be positive")
            factors.append(Factor(name, distribution=dist, args=args))
        else:
            raise _err(path, key, "give a list of levels or a table with a distribution")
    faults = [resolve(f) for f in data.get("faults", {}).get("files", [])]
    for f, raw in zip(faults, data.get("faults", {}).get("files", []), strict=True):
        if not f.exists():
            raise _err(path, "faults.files", f"'{raw}' does not exist")
    c = Campaign(
        path,
        system,
        seeds,
        factors,
        method,
        samples,
        int(sampling.get("seed", 0)),
        faults,
        data.get("stop_time"),
        data.get("step"),
        keep,
    )
    if method == "sobol" and not c.sampled:
        raise _err(path, "sampling.method", "sobol needs at least one parameter with a distribution")
    return c


def _unit_points(c: Campaign) -> tuple[np.ndarray, list[str]]:
    """Unit-cube points for the sampled factors, and each point's design label (Sobol: A, B, AB<i>)."""
    from scipy.stats import qmc

    d = len(c.sampled)
    if d == 0:
        return np.zeros((1, 0)), [""]
    n = c.samples
    if c.method == "grid":
        axis = (np.arange(n) + 0.5) / n
        pts = np.array(list(itertools.product(axis, repeat=d)))
        return pts, [""] * len(pts)
    if c.method == "random":
        pts = np.random.default_rng(c.sampling_seed).random((n, d))
        return pts, [""] * n
    if c.method == "lhs":
        pts = qmc.LatinHypercube(d=d, seed=c.sampling_seed).random(n)
        return pts, [""] * n
    # Saltelli's design: A, B and AB_i (A with column i from B), N (d + 2) points
    base = qmc.Sobol(d=2 * d, scramble=True, seed=c.sampling_seed).random(n)
    a, b = base[:, :d], base[:, d:]
    blocks, labels = [a, b], ["A"] * n + ["B"] * n
    for i in range(d):
        ab = a.copy()
        ab[:, i] = b[:, i]
        blocks.append(ab)
        labels += [f"AB{i}"] * n
    return np.vstack(blocks), labels


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    return x


def cases(c: Campaign) -> Iterator[dict[str, Any]]:
    """Every case of the campaign, in a stable order: ``{case, values, seed, fault, design, row}``."""
    pts, labels = _unit_points(c)
    sampled = c.sampled
    columns = [f.ppf(pts[:, j]) for j, f in enumerate(sampled)]
    rows = {lab: 0 for lab in set(labels)}
    point_rows = []
    for lab in labels:
        point_rows.append(rows[lab])
        rows[lab] += 1
    leveled = c.leveled
    combos = list(itertools.product(*(f.levels for f in leveled))) if leveled else [()]
    faults: list[Path | None] = list(c.faults) or [None]
    for k in range(len(pts)):
        point = {f.name: float(col[k]) for f, col in zip(sampled, columns, strict=True)}
        for combo in combos:
            values = {f.name: _jsonable(x) for f, x in zip(leveled, combo, strict=True)}
            values.update(point)
            for fault in faults:
                for seed in c.seeds:
                    key = json.dumps(
                        [sorted(values.items()), seed, fault.name if fault else None], sort_keys=True
                    )
                    yield {
                        "case": hashlib.sha256(key.encode()).hexdigest()[:16],
                        "values": values,
                        "seed": seed,
                        "fault": str(fault) if fault else None,
                        "design": labels[k],
                        "row": point_rows[k],
                    }


# -- the worker side -------------------------------------------------------------------------

_LOADED: dict[str, Any] = {}
#: one case at a time per process: a Dask worker with several threads must not run two
#: systems' FMUs (which keep process-wide state) side by side
_LOCK = threading.Lock()


def _structure(system: str) -> Any:
    """Load (and unpack) the system once per worker process."""
    from .system import load_system

    s = _LOADED.get(system)
    if s is None:
        s = _LOADED[system] = load_system(system)
    return s


def _base_row(case: dict[str, Any]) -> dict[str, Any]:
    return {
        "case": case["case"],
        "seed": case["seed"],
        "fault": Path(case["fault"]).name if case["fault"] else None,
        "design": case["design"],
        "row": case["row"],
        **case["values"],
    }


def run_case(system: str, case: dict[str, Any], out_dir: str, keep: str, stop_time: Any, step: Any) -> dict:
    """Run one case in this process; return its result row (a failed run is a row, not an error)."""
    with _LOCK:
        return _run_case(system, case, out_dir, keep, stop_time, step)


def _run_case(system: str, case: dict[str, Any], out_dir: str, keep: str, stop_time: Any, step: Any) -> dict:
    from .execution import Execution, RunOptions
    from .observers.mcap import McapRecorder

    t0 = time.perf_counter()
    row = _base_row(case)
    runs = Path(out_dir) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    rec = runs / f"{case['case']}.mcap"
    summary: dict[str, Any] = {}
    error: CosimError | None = None
    ex = None
    try:
        structure = _structure(system)
        hook = structure.ssd.master.summary if structure.ssd is not None else None
        options = RunOptions(
            stop_time=stop_time,
            step_size=step,
            params=dict(case["values"]),
            seed=case["seed"],
            faults=[case["fault"]] if case["fault"] else [],
        )
        record = hook or keep != "none"
        observers = [McapRecorder(rec, (), None, {"seed": str(case["seed"])})] if record else []
        ex = Execution(structure, options, observers)
        with ex:
            ex.run()
    except CosimError as e:
        error = e
    result = getattr(ex, "result", None)
    if result is not None:
        summary = {
            "success": bool(result.success),
            "stop_reason": result.stop_reason,
            "sim_time_s": result.end_time - result.start_time,
            "failure": result.failure,
        }
        if hook and rec.exists():
            import importlib

            module, _, func = hook.partition(":")
            try:
                getattr(importlib.import_module(module), func)(rec, summary)
            except Exception as e:  # a broken report must not lose the row
                summary["success"] = False
                summary["failure"] = f"the summary function {hook} failed: {type(e).__name__}: {e}"
    elif error is not None:  # it never started (a bad value, an FMU that will not instantiate)
        summary = {"success": False, "failure": f"{type(error).__name__}: {str(error).splitlines()[0]}"}
    failure = summary.get("failure")
    row["success"] = bool(summary.get("success")) and error is None
    if isinstance(failure, dict):
        row["failure"] = failure.get("reason")
        code = failure.get("code")
        row["failure_code"] = code if isinstance(code, int) and not isinstance(code, bool) else None
        row["phase_reached"] = failure.get("phase")
    else:
        row["failure"] = str(failure) if failure else (str(error).splitlines()[0] if error else None)
        row["failure_code"] = None
        phases = summary.get("phases") or []
        row["phase_reached"] = phases[-1]["name"] if phases else summary.get("stop_reason")
    if row["success"]:
        row["failure"] = None
    row["sim_time_s"] = float(summary["sim_time_s"]) if summary.get("sim_time_s") is not None else None
    row["wall_time_s"] = time.perf_counter() - t0
    for m in METRICS:
        x = summary.get(m)
        row[m] = float(x) if isinstance(x, int | float) and not isinstance(x, bool) else None
    if rec.exists() and not (keep == "all" or (keep == "failed" and not row["success"])):
        rec.unlink()
    return row


# -- the driver side -------------------------------------------------------------------------


class _Results:
    """The durable results: an append-only JSON-lines log, and the Parquet file made from it."""

    def __init__(self, out: Path, resume: bool) -> None:
        self.out = out
        self.log = out / "results.jsonl"
        out.mkdir(parents=True, exist_ok=True)
        self.done: set[str] = set()
        if resume and self.log.exists():
            for line in self.log.read_text().splitlines():
                try:
                    self.done.add(json.loads(line)["case"])
                except (ValueError, KeyError):
                    continue  # a line cut by a kill: that case runs again
        elif self.log.exists() and not resume:
            raise InputError(
                f"'{out}' already holds a campaign's results; give --resume to continue it, or "
                "another --out (or delete the folder) to start afresh."
            )
        self._f = open(self.log, "a")  # noqa: SIM115 (closed in close)
        self._last = time.monotonic()
        self._cost = 0.0  # seconds the last Parquet rewrite took
        import pyarrow.parquet  # noqa: F401 (imported here, so the first rewrite's cost is its own)

    def add(self, row: dict[str, Any]) -> None:
        if row["case"] in self.done:
            return
        self._f.write(json.dumps(row) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())
        self.done.add(row["case"])
        # the Parquet file follows the log: after every case while rewriting it is cheap, at
        # most 5 % of the driver's time once the campaign is large (the log is always current)
        if time.monotonic() - self._last >= 20.0 * self._cost:
            self.write_parquet()

    def write_parquet(self) -> None:
        t0 = time.monotonic()
        write_parquet(self.log, self.out / "results.parquet")
        self._last = time.monotonic()
        self._cost = self._last - t0

    def close(self) -> None:
        self._f.close()
        self.write_parquet()


#: the type of every column the engine writes (a column that is null in every row so far
#: still has its type); a parameter's column is typed from its values (all-null: float64)
_COLUMNS = {
    "case": "string",
    "seed": "int64",
    "fault": "string",
    "design": "string",
    "row": "int64",
    "success": "bool",
    "failure": "string",
    "failure_code": "int64",
    "phase_reached": "string",
    "sim_time_s": "float64",
    "wall_time_s": "float64",
    **dict.fromkeys(METRICS, "float64"),
}


def _arrow_type(kinds: set[type]) -> Any:
    import pyarrow as pa

    kinds = kinds - {type(None)}
    if not kinds:
        return pa.float64()
    if kinds == {bool}:
        return pa.bool_()
    if kinds == {int}:
        return pa.int64()
    if kinds <= {int, float}:
        return pa.float64()
    return pa.string()


def write_parquet(log: Path, target: Path, chunk: int = 2000) -> Path:
    """Convert the JSON-lines log to Parquet, a chunk at a time (bounded memory), atomically.

    A first pass finds every column and its type (a column that is a float in one row and
    null in another is a nullable float64; a column of mixed kinds is a string), the second
    writes the rows; a row repeated in the log (a case finished twice) is written once.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    kinds: dict[str, set[type]] = {}

    def rows() -> Iterator[dict[str, Any]]:
        if not log.exists():
            return
        with open(log) as f:
            for line in f:
                try:
                    yield json.loads(line)
                except ValueError:
                    continue  # a line cut by a kill

    for r in rows():
        for k, v in r.items():
            kinds.setdefault(k, set()).add(type(v))
    for k in _COLUMNS:
        kinds.setdefault(k, set())
    fields = [
        (k, pa.type_for_alias(_COLUMNS[k]) if k in _COLUMNS else _arrow_type(v)) for k, v in kinds.items()
    ]
    schema = pa.schema(fields)
    tmp = target.with_suffix(".parquet.tmp")
    seen: set[str] = set()
    batch: list[dict[str, Any]] = []
    with pq.ParquetWriter(tmp, schema) as writer:

        def flush() -> None:
            if batch:
                cols = {}
                for fld in schema:
                    vals = [r.get(fld.name) for r in batch]
                    if pa.types.is_string(fld.type):
                        vals = [v if v is None or isinstance(v, str) else json.dumps(v) for v in vals]
                    cols[fld.name] = pa.array(vals, type=fld.type)
                writer.write_table(pa.table(cols, schema=schema))
                batch.clear()

        for r in rows():
            if r.get("case") in seen:
                continue
            seen.add(r["case"])
            batch.append(r)
            if len(batch) >= chunk:
                flush()
        flush()
    os.replace(tmp, target)
    return target


def read_results(out: str | Path) -> Any:
    """Read the results as a pyarrow Table (one row per case)."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "results.parquet")


def _progress(total: int, initial: int) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency of the campaign extra
        return None
    return tqdm(total=total, initial=initial, unit="case", dynamic_ncols=True)


def run(
    c: Campaign,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: bool = False,
    resume: bool = False,
    progress: bool = True,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    limit: int | None = None,
) -> Path:
    """Run every case not yet done; return ``out``. ``limit`` stops after that many new cases."""
    out = Path(out).resolve()
    results = _Results(out, resume)
    todo: Iterator[dict[str, Any]] = (x for x in cases(c) if x["case"] not in results.done)
    total = sum(1 for _ in cases(c))
    bar = _progress(total, len(results.done)) if progress else None
    ok = [0, 0]

    def finished(row: dict[str, Any]) -> None:
        results.add(row)
        ok[0] += bool(row["success"])
        ok[1] += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(success=f"{100 * ok[0] / ok[1]:.0f}%")
            if not row["success"]:
                vals = ", ".join(f"{k}={row[k]}" for k in (f.name for f in c.factors))
                where = f"seed {row['seed']}" + (f", {vals}" if vals else "")
                bar.write(f"failed {row['case']} ({where}): {row['failure']}")
        if on_row is not None:
            on_row(row)

    args = (str(c.system), str(out), c.keep, c.stop_time, c.step)
    if limit is not None:
        todo = itertools.islice(todo, limit)
    try:
        if scheduler or dask_local:
            _run_dask(todo, args, finished, scheduler, workers)
        else:
            _run_pool(todo, args, finished, workers or os.cpu_count() or 1)
    finally:
        if bar is not None:
            bar.close()
        results.close()
    report(out, c)
    return out


def _crash_row(case: dict[str, Any], why: str) -> dict[str, Any]:
    row = _base_row(case)
    row.update(success=False, failure=f"crash: {why}", failure_code=None, phase_reached=None)
    row.update(sim_time_s=None, wall_time_s=None)
    row.update(dict.fromkeys(METRICS))
    return row


def _worker(conn: Any, parent: int) -> None:
    """Run, as a pool worker, the cases the driver sends, until it says stop or goes away."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver decides what an interrupt stops

    def watch() -> None:  # the driver killed (SIGKILL): do not run on as an orphan
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, daemon=True).start()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        try:
            row = run_case(*msg)
        except Exception as e:  # run_case turns a failed run into a row; this is cosim's own bug
            row = {"__error__": f"{type(e).__name__}: {e}"}
        try:
            conn.send(row)
        except (BrokenPipeError, OSError):
            return


def _exit_text(code: int | None) -> str:
    import signal

    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def _run_pool(todo: Iterator[dict], args: tuple, finished: Callable, workers: int) -> None:
    """Run on local worker processes (spawned), one case each at a time.

    Each worker has its own pipe, so a worker that dies (a segfault in an FMU, the OOM
    killer) is known to have died on its case: that case runs once more on a fresh worker,
    and if it kills that one too it is recorded as a crash. The others are not disturbed.
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("spawn")
    attempts: dict[str, int] = {}
    retry: list[dict] = []
    idle: list[tuple[Any, Any]] = []
    busy: dict[Any, tuple[Any, dict]] = {}  # connection -> (process, case)

    def spawn() -> tuple[Any, Any]:
        mine, theirs = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(theirs, os.getpid()), daemon=True, name="cosim-campaign")
        proc.start()
        theirs.close()
        return proc, mine

    procs = [spawn() for _ in range(workers)]
    idle.extend(procs)
    try:
        exhausted = False
        while True:
            while idle and not exhausted:
                case = retry.pop() if retry else next(todo, None)
                if case is None:
                    exhausted = True
                    break
                proc, conn = idle.pop()
                conn.send((args[0], case, *args[1:]))
                busy[conn] = (proc, case)
            if not busy:
                break
            ready = wait([*busy, *(p.sentinel for p, _ in busy.values())])
            for conn in list(busy):
                proc, case = busy[conn]
                row = None
                if conn in ready or proc.sentinel in ready:
                    try:
                        if conn.poll():
                            row = conn.recv()
                    except (EOFError, OSError):
                        row = None
                    if row is None and proc.is_alive():
                        continue  # woken by another worker
                else:
                    continue
                del busy[conn]
                if row is not None:
                    idle.append((proc, conn))
                    if "__error__" in row:
                        finished(_crash_row(case, f"cosim failed in the worker: {row['__error__']}"))
                    else:
                        finished(row)
                    continue
                proc.join(1.0)
                why = _exit_text(proc.exitcode)
                conn.close()
                idle.append(spawn())
                attempts[case["case"]] = attempts.get(case["case"], 0) + 1
                if attempts[case["case"]] >= 2:
                    finished(_crash_row(case, f"the worker process died twice on this case ({why})"))
                else:
                    retry.append(case)
                    exhausted = False
    finally:
        for proc, conn in [*idle, *((p, c) for c, (p, _) in busy.items())]:
            if conn in busy or not proc.is_alive():
                proc.terminate()  # an interrupted case: it runs again on --resume
            else:
                try:
                    conn.send(None)
                except OSError:
                    proc.terminate()
        for proc, conn in [*idle, *((p, c) for c, (p, _) in busy.items())]:
            proc.join(2.0)
            if proc.is_alive():
                proc.kill()
            conn.close()


def _run_dask(
    todo: Iterator[dict], args: tuple, finished: Callable, scheduler: str | None, workers: int | None
) -> None:
    """Dask distributed: an existing scheduler (any deployment), or a LocalCluster."""
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True)
        client = Client(cluster)
    paused: dict[str, list[str]] = {}
    try:
        # Dask's statistical profiler samples every task's stack every 10 ms from the worker's
        # event loop; on a simulation that costs about a tenth of its time. Paused for the
        # campaign, resumed after it (the workers may be shared)
        with contextlib.suppress(Exception):
            paused = client.run(_profiler, False)
        n = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
        pending = as_completed()
        futures: dict[Any, dict] = {}

        def submit(case: dict) -> None:
            fut = client.submit(
                run_case, args[0], case, *args[1:], key=f"case-{case['case']}", retries=1, pure=False
            )
            futures[fut] = case
            pending.add(fut)

        for case in itertools.islice(todo, 2 * n):
            submit(case)
        for fut in pending:
            case = futures.pop(fut)
            try:
                finished(fut.result())
            except Exception as e:  # a worker killed twice on it (KilledWorker) or lost
                finished(_crash_row(case, f"{type(e).__name__}: {e}"))
            nxt = next(todo, None)
            if nxt is not None:
                submit(nxt)
    finally:
        if paused:
            with contextlib.suppress(Exception):
                client.run(_profiler, True)
        client.close()
        if cluster is not None:
            cluster.close()


def _profiler(on: bool, dask_worker: Any = None) -> list[str]:
    """Stop (or restart) a Dask worker's profiling callbacks; return their names."""
    names = []
    for name, cb in getattr(dask_worker, "periodic_callbacks", {}).items():
        if name.startswith("profile"):
            cb.start() if on else cb.stop()
            names.append(name)
    return names


def campaign(
    path: str | Path,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: bool = False,
    resume: bool = False,
    progress: bool = True,
    keep: str | None = None,
    limit: int | None = None,
) -> Path:
    """Run the campaign file ``path`` (see the module docstring); return the results folder.

    ``keep`` (none | failed | all) overrides the file's; ``limit`` stops after that many new
    cases. Read the rows with :func:`read_results`.
    """
    c = load_campaign(path)
    if keep is not None:
        if keep not in ("none", "failed", "all"):
            raise InputError(f"keep={keep!r}: use none, failed or all.")
        c.keep = keep
    folder = Path(out) if out is not None else Path("runs") / "campaigns" / Path(path).stem
    return run(c, folder, workers=workers, scheduler=scheduler, dask_local=dask_local, resume=resume,
               progress=progress, limit=limit)  # fmt: skip


# -- statistics and the report -------------------------------------------------------------


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Return the Wilson score interval of a proportion k/n (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return (lo, hi)


def sobol_from_design(
    f_a: np.ndarray, f_b: np.ndarray, f_ab: np.ndarray, *, bootstrap: int = 0
) -> tuple[np.ndarray, ...]:
    """First-order and total Sobol indices from Saltelli's design (scipy.stats.sobol_indices).

    ``f_a`` and ``f_b`` are the outputs at the N points of A and B, ``f_ab`` the (d, N)
    outputs at AB_i. With ``bootstrap`` resamples, also their 95 % bootstrap intervals:
    ``(s1, st, s1_low, s1_high, st_low, st_high)`` (seeded: the same numbers every time).
    """
    from scipy.stats import sobol_indices

    n = len(f_a)
    func = {"f_A": np.asarray(f_a, float)[None, :], "f_B": np.asarray(f_b, float)[None, :],
            "f_AB": np.asarray(f_ab, float)[:, None, :]}  # fmt: skip
    res = sobol_indices(func=func, n=n, rng=np.random.default_rng(0))
    s1, st = np.asarray(res.first_order).ravel(), np.asarray(res.total_order).ravel()
    if not bootstrap:
        return s1, st
    b = res.bootstrap(confidence_level=0.95, n_resamples=bootstrap)
    ci1, cit = b.first_order.confidence_interval, b.total_order.confidence_interval
    return s1, st, *(np.asarray(x).ravel() for x in (ci1.low, ci1.high, cit.low, cit.high))


def report(out: str | Path, c: Campaign | None = None) -> Path:
    """Write ``report.md`` and its figures from ``results.parquet``; return the report's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    rows = read_results(out).to_pylist()
    n = len(rows)
    k = sum(bool(r["success"]) for r in rows)
    lo, hi = wilson(k, n)
    factor_names = [f.name for f in c.factors] if c else sorted(
        {key for r in rows for key in r} - {"case", "seed", "fault", "design", "row", "success", "failure",
                                             "phase_reached", "sim_time_s", "wall_time_s", *METRICS}
    )  # fmt: skip
    lines = [
        f"# Campaign: {c.path.name if c else out.name}",
        "",
        f"{n} cases: **{k} succeeded, {100 * k / n if n else 0:.1f} %** "
        f"(95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %).",
        "",
    ]
    figures = []
    for name in factor_names:
        vals = [r.get(name) for r in rows]
        numeric = [v for v in vals if isinstance(v, int | float)]
        levels = sorted(set(vals), key=lambda x: (str(type(x)), x)) if len(set(vals)) <= 8 else None
        groups: list[tuple[str, list[dict]]] = []
        if levels is not None:
            groups = [(repr(lv), [r for r in rows if r.get(name) == lv]) for lv in levels]
        elif numeric:
            edges = np.quantile(numeric, [0, 0.25, 0.5, 0.75, 1.0])
            for a, b in itertools.pairwise(edges):
                sel = [r for r in rows if r.get(name) is not None and a <= r[name] <= b]
                groups.append((f"{a:.3g}-{b:.3g}", sel))
        lines += [f"## {name}", "", "| level | cases | success | 95 % interval |", "|---|---|---|---|"]
        rates, errs, labels = [], [], []
        for lab, g in groups:
            kk = sum(bool(r["success"]) for r in g)
            a, b = wilson(kk, len(g))
            rate = kk / len(g) if g else 0.0
            lines.append(f"| {lab} | {len(g)} | {100 * rate:.1f} % | {100 * a:.1f}-{100 * b:.1f} % |")
            rates.append(rate)
            errs.append((rate - a, b - rate))
            labels.append(lab)
        lines.append("")
        if groups:
            fig, ax = plt.subplots(figsize=(6, 3.2))
            ax.bar(range(len(rates)), rates, yerr=np.array(errs).T, capsize=4, color="tab:blue")
            ax.set_xticks(range(len(rates)), labels, rotation=20, fontsize=8)
            ax.set_ylim(0, 1.05)
            ax.set_ylabel("success rate")
            ax.set_title(name)
            fig.tight_layout()
            png = out / f"success_{name.replace('/', '_')}.png"
            fig.savefig(png, dpi=110)
            plt.close(fig)
            figures.append(png)
            lines += [f"![{name}]({png.name})", ""]
    # failures by phase and reason
    failed = [r for r in rows if not r["success"]]
    if failed:
        table: dict[tuple[str, str], int] = {}
        for r in failed:
            key = (str(r.get("phase_reached")), str(r.get("failure")))
            table[key] = table.get(key, 0) + 1
        lines += ["## Failures", "", "| phase reached | failure | cases |", "|---|---|---|"]
        lines += [f"| {p} | {f} | {m} |" for (p, f), m in sorted(table.items(), key=lambda x: -x[1])]
        lines.append("")
    # Sobol indices (Saltelli's design)
    if c is not None and c.method == "sobol" and c.sampled:
        d, nb = len(c.sampled), c.samples
        lines += ["## Sobol indices", "", f"First-order (S1) and total (ST) indices over the sampled "
                  f"factors, from Saltelli's design with N = {nb} (outputs averaged over seeds, levels "
                  "and faults), with 95 % bootstrap intervals: with a small N they are wide, and an "
                  "index whose interval holds 0 is not told apart from none.", ""]  # fmt: skip
        outputs = ["success", *[m for m in METRICS if any(r.get(m) is not None for r in rows)]]
        for o in outputs:
            acc: dict[tuple[str, int], list[float]] = {}
            for r in rows:
                v = r.get(o)
                if v is None:
                    continue
                acc.setdefault((r["design"], r["row"]), []).append(float(v))
            keys = [("A", i) for i in range(nb)] + [("B", i) for i in range(nb)]
            keys += [(f"AB{j}", i) for j in range(d) for i in range(nb)]
            missing = sum(k not in acc for k in keys)
            if missing:
                why = "their cases failed before it was measured" if o != "success" else "unfinished"
                lines += [f"- {o}: no indices, {missing} of {len(keys)} design points have no value ({why})"]
                lines.append("")
                continue
            fa = np.array([np.mean(acc[("A", i)]) for i in range(nb)])
            fb = np.array([np.mean(acc[("B", i)]) for i in range(nb)])
            fab = np.array([[np.mean(acc[(f"AB{j}", i)]) for i in range(nb)] for j in range(d)])
            if np.var(np.concatenate([fa, fb])) == 0:
                lines += [f"- {o}: constant over the design (no variance to apportion)", ""]
                continue
            import warnings

            with warnings.catch_warnings():  # a factor with no effect at all: BCa has no interval
                warnings.simplefilter("ignore")
                s1, st, s1l, s1h, stl, sth = sobol_from_design(fa, fb, fab, bootstrap=999)
            lines += [f"**{o}**", "", "| factor | S1 | 95 % | ST | 95 % |", "|---|---|---|---|---|"]

            def ci(a: float, b: float) -> str:
                return f"{a:.2f} to {b:.2f}" if np.isfinite(a) and np.isfinite(b) else "none (no effect)"

            for j, f in enumerate(c.sampled):
                lines.append(f"| {f.name} | {s1[j]:.2f} | {ci(s1l[j], s1h[j])} | {st[j]:.2f} | "
                             f"{ci(stl[j], sth[j])} |")  # fmt: skip
            lines.append("")
    # two factors: the success map
    if len(factor_names) == 2 and n:
        fx, fy = factor_names
        xs = [r.get(fx) for r in rows]
        ys = [r.get(fy) for r in rows]
        if all(isinstance(v, int | float) for v in xs + ys):
            fig, ax = plt.subplots(figsize=(5, 4))
            col = ["tab:green" if r["success"] else "tab:red" for r in rows]
            ax.scatter(xs, ys, c=col, s=18)
            ax.set_xlabel(fx)
            ax.set_ylabel(fy)
            ax.set_title("success (green) and failure (red)")
            fig.tight_layout()
            png = out / "success_map.png"
            fig.savefig(png, dpi=110)
            plt.close(fig)
            figures.append(png)
            lines += ["## Success map", "", f"![success map]({png.name})", ""]
    walls = [r["wall_time_s"] for r in rows if r.get("wall_time_s") is not None]
    if walls:
        lines += [f"Wall time per case: median {np.median(walls):.2f} s, "
                  f"total {sum(walls):.0f} s of worker time.", ""]  # fmt: skip
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main_report(out: str | Path, campaign_file: str | Path | None = None) -> Path:
    """Rebuild the report of a finished (or partial) campaign folder."""
    c = load_campaign(campaign_file) if campaign_file else None
    return report(out, c)
