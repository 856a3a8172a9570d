"""The results files: an append-only JSON-lines log, and the Parquet table made from it.

Rows are written as cases finish (``results.jsonl``, flushed and synced: a killed campaign
keeps every finished case, and ``--resume`` skips them); ``results.parquet`` is rewritten
from the log, atomically, often while that is cheap and at most 5 % of the driver's time.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = ["METRICS", "Results", "write_parquet", "read_results"]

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


class Results:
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
        """Append a finished case's row (once) and keep the Parquet file near the log."""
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
        """Rewrite results.parquet from the log, timing it."""
        t0 = time.monotonic()
        write_parquet(self.log, self.out / "results.parquet")
        self._last = time.monotonic()
        self._cost = self._last - t0

    def close(self) -> None:
        """Close the log and write the final Parquet file."""
        self._f.close()
        self.write_parquet()


#: the type of every column the engine writes (a column that is null in every row so far
#: still has its type); a parameter's column is typed from its values (all-null: float64)
_COLUMNS = {
    "case": "string",
    "trunk": "string",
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
