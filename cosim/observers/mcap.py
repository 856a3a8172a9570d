"""MCAP recorder: one channel per component, ROS 2 message schemas, CDR, zstd chunks.

Foxglove opens the files as they are: each channel's schema is a ``ros2msg``
definition (``float64 time`` first, then the component's Real, Integer and Boolean
variables as ``float64``, ``int64`` and ``bool`` fields), messages are little-endian
CDR, and log times are simulation time in nanoseconds, so the same run gives the same
bytes. Field names are ROS-safe versions of the variable names; the channel metadata
maps them back (``variables``) and gives their units (``units``).

File metadata ``cosim`` holds the system, seed, times and versions; one metadata
record ``fmu:<component>`` per component holds its FMU name, GUID and SHA-256.
"""

from __future__ import annotations

import json
import os
import re
import struct
import time as _time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from .mcapfile import BatchWriter
from .mcapread import Channel, Recording, read_mcap
from .selection import RecorderBase, select_ports

__all__ = ["McapRecorder", "Recording", "Channel", "read_mcap", "SCHEMA_VERSION"]

SCHEMA_VERSION = "1"
_ROS = {"Real": "float64", "Integer": "int64", "Boolean": "bool"}


def field_names(names: Sequence[str]) -> list[str]:
    """ROS 2-safe field names (lowercase, ``[a-z][a-z0-9_]*``), unique, in order."""
    out: list[str] = []
    seen: set[str] = {"time"}
    for n in names:
        f = re.sub(r"[^a-z0-9]+", "_", n.lower()).strip("_") or "v"
        if not f[0].isalpha():
            f = "v_" + f
        base, i = f, 2
        while f in seen:
            f, i = f"{base}_{i}", i + 1
        seen.add(f)
        out.append(f)
    return out


class _ChannelPlan:
    """How one component's samples become Message records."""

    def __init__(self, cid: int, ports: list, signals, readers_extra, period: int) -> None:  # type: ignore[no-untyped-def]
        self.cid = cid
        self.period = period
        kinds = [p.variable.signal_type for p in ports]
        self.n = {k: kinds.count(k) for k in ("Real", "Integer", "Boolean")}
        fields = [
            ("op", "u1"),
            ("len", "<u8"),
            ("chan", "<u2"),
            ("seq", "<u4"),
            ("log", "<u8"),
            ("pub", "<u8"),
            ("enc", "u1", (4,)),
            ("time", "<f8"),
        ]
        for k, code in (("Real", "<f8"), ("Integer", "<i8"), ("Boolean", "u1")):
            if self.n[k]:
                fields.append((k, code, (self.n[k],)))
        self.dtype = np.dtype(fields)  # packed: exactly the bytes of the records
        self.content_len = self.dtype.itemsize - 9
        # per signal type: (column in the record, slot in the signal vector) for outputs,
        # and the columns read through the FMU when sampled (locals, parameters, ...)
        self.direct: dict[str, tuple[NDArray[np.intp], NDArray[np.intp]]] = {}
        self.extra_cols: dict[str, list[int]] = {k: [] for k in self.n}
        extra_ports = []
        col = dict.fromkeys(self.n, 0)
        cols_slots: dict[str, tuple[list[int], list[int]]] = {k: ([], []) for k in self.n}
        for p in ports:
            k = p.variable.signal_type
            slot = signals.slot(p.name)
            if slot is not None:
                cols_slots[k][0].append(col[k])
                cols_slots[k][1].append(slot[1])
            else:
                self.extra_cols[k].append(col[k])
                extra_ports.append(p)
            col[k] += 1
        for k, (c, sl) in cols_slots.items():
            self.direct[k] = (np.asarray(c, dtype=np.intp), np.asarray(sl, dtype=np.intp))
        self.extra_kinds = [p.variable.signal_type for p in extra_ports]
        self.read_extra = readers_extra(extra_ports) if extra_ports else None
        self.extra_rows: list[NDArray[np.float64]] = []
        # the columns read from the signal vectors, as a slice when they are all of a kind's
        # in order (a plain copy instead of a scatter)
        self.all_direct = {
            k: len(c) == self.n[k] and bool(np.array_equal(c, np.arange(len(c))))
            for k, (c, _) in self.direct.items()
        }
        self._records = np.zeros(0, dtype=self.dtype)

    def records(self, m: int) -> NDArray[Any]:
        """Return the first ``m`` records of a reused buffer, their constant fields filled."""
        if len(self._records) < m:
            rec = np.zeros(max(m, 2 * len(self._records)), dtype=self.dtype)
            rec["op"] = 0x05
            rec["len"] = self.content_len
            rec["chan"] = self.cid
            rec["enc"] = (0, 1, 0, 0)  # CDR, little endian
            self._records = rec
        return self._records[:m]


class McapRecorder(RecorderBase):
    """Records the run into an MCAP file.

    Samples are buffered as snapshots of the signal vectors (one copy per signal type
    per base step, whatever the number of components) and turned into Message records
    with numpy every few thousand steps, one chunk per channel.

    Parameters
    ----------
    path
        The .mcap file to write.
    patterns
        Extra variables to record (``comp.var`` globs).
    interval
        Recording interval in seconds (default: every step of each component).
    metadata
        Extra file metadata (e.g. the seed and the scenario).
    buffer_steps
        Base steps buffered before a flush.
    flush_seconds
        Simulated seconds between flushes: each flush writes one chunk to the file, so a
        run whose process dies loses at most this much of its recording (what has been
        flushed is recovered; see :func:`cosim.observers.recover.recover_mcap`).
    """

    #: simulated seconds between the chunks of the other channels (see :meth:`add_channel`)
    FOREIGN_SECONDS = 30.0

    def __init__(
        self,
        path: str | Path,
        patterns: Sequence[str] = (),
        interval: float | None = None,
        metadata: Mapping[str, str] | None = None,
        buffer_steps: int = 4096,
        flush_seconds: float = 5.0,
        continues: tuple[Path, int] | None = None,
    ) -> None:
        super().__init__(patterns, interval)
        #: (an earlier recording of this run, a time in ns): its messages before that time open
        #: this recording, which goes on from there (a run gone on from a checkpoint: one file)
        self.continues = continues
        #: the foreign channels' sequence numbers to go on from, by topic (a restored run)
        self._seq_start: dict[str, int] = {}
        self.path = Path(path)
        self.metadata = dict(metadata or {})
        self.capacity = buffer_steps
        self.flush_seconds = flush_seconds
        self._next_flush = 0.0
        self._stream: BinaryIO | None = None
        self._writer: BatchWriter | None = None
        #: messages of channels other than the components' (Foxglove's schemas), written
        #: with the next flush: channel -> its queue
        self._foreign: dict[int, _Queue] = {}
        self._foreign_due = 0.0
        #: wall seconds spent writing those channels' chunks
        self.foreign_seconds = 0.0
        self._hooks: list[
            Callable[[NDArray[np.int64], NDArray[np.float64], dict[str, NDArray[Any]]], None]
        ] = []

    def start(self, execution) -> None:  # type: ignore[no-untyped-def]
        """Open the file, write metadata, schemas and channels."""
        from .. import __version__

        self.execution = execution
        self.ports = select_ports(execution.structure, self.patterns, self.outputs)
        grid = execution.grid
        k = 1 if not self.interval else max(1, grid.ticks(self.interval))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        earlier = None
        if self.continues is not None:  # the earlier file is read as this one is written
            earlier = self.continues[0]
            if Path(earlier).resolve() == self.path.resolve():
                earlier = self.path.with_name(self.path.name + ".part")
                os.replace(self.path, earlier)
        self._stream = open(self.path, "wb")  # noqa: SIM115 (closed in finish)
        w = BatchWriter(self._stream)
        self._writer = w
        w.start("ros2", f"cosim {__version__}")
        self._write_metadata(w, execution)
        self._plan_channels(w, execution, k)
        self._vectors = {st: execution.signals.values[st] for st in ("Real", "Integer", "Boolean")}
        cap = self.capacity
        self._snap = {st: np.empty((cap, v.size), dtype=v.dtype) for st, v in self._vectors.items() if v.size}
        self._ticks = np.empty(cap, dtype=np.int64)
        self._times = np.empty(cap, dtype=np.float64)
        self._k = 0
        self._event_channels(w, execution)
        # a short run flushes more often: a twentieth of its duration, at most flush_seconds
        span = max(execution.stop_time - execution.start_time, 0.0)
        self._every = min(self.flush_seconds, span / 20) if span > 0 else self.flush_seconds
        self._next_flush = execution.start_time + self._every
        if self.continues is not None:
            assert earlier is not None
            self._copy_before(Path(earlier), self.continues[1])
            self._stream.flush()
            if Path(earlier).name.endswith(".part"):
                Path(earlier).unlink()
        self._stream.flush()  # the header, schemas and channels reach the file before any step

    def _write_metadata(self, w: BatchWriter, execution) -> None:  # type: ignore[no-untyped-def]
        """Write the run's metadata: the system and run, each FMU, the parameters it started with."""
        from .. import __version__

        grid = execution.grid
        s = execution.structure
        meta = {
            "system": s.name,
            "source": s.path.name,
            "cosim_version": __version__,
            "schema_version": SCHEMA_VERSION,
            "start_time": repr(execution.start_time),
            "stop_time": repr(execution.stop_time),
            "base_step": repr(grid.h0),
            "algorithm": execution.algorithm_name,
            "seed": "" if execution.options.seed is None else str(execution.options.seed),
            "components": ",".join(s.components),
        }
        meta.update(self.metadata)
        w.add_metadata("cosim", meta)
        for name, c in s.components.items():
            w.add_metadata(
                f"fmu:{name}",
                {
                    "component": name,
                    "fmu": Path(c.source).name,
                    "guid": c.model.guid,
                    "sha256": c.model.sha256,
                    "fmi_version": c.model.fmi_version,
                    "generation_tool": c.model.generation_tool or "",
                    "step_size": repr(grid.h0 * execution.decimations[name]),
                },
            )
        # the parameter values the run started with (after SSV, --param and --seed)
        ports = [
            s.port(f"{name}.{v.name}")
            for name, c in s.components.items()
            for v in c.model.variables
            if v.causality == "parameter" and v.signal_type in ("Real", "Integer", "Boolean", "Enumeration")
        ]
        if ports:
            values = execution.reader(ports)()
            w.add_metadata("parameters", {p.name: repr(float(x)) for p, x in zip(ports, values, strict=True)})

    def _plan_channels(self, w: BatchWriter, execution, k: int) -> None:  # type: ignore[no-untyped-def]
        """Make each component's schema and channel, and its plan (``k``: ticks between samples)."""
        signals = execution.signals
        self._plans: list[_ChannelPlan] = []
        for name, ports in self.ports.items():
            if not ports:
                continue
            order = sorted(range(len(ports)), key=lambda i: _KIND_ORDER[ports[i].variable.signal_type])
            ordered = [ports[i] for i in order]
            fields = field_names([p.variable.name for p in ordered])
            text = "float64 time\n" + "".join(
                f"{_ROS[p.variable.signal_type]} {f}\n" for p, f in zip(ordered, fields, strict=True)
            )
            schema = re.sub(r"[^A-Za-z0-9]", "", name.title()) or "Component"
            sid = w.add_schema(f"cosim_msgs/msg/{schema}", "ros2msg", text.encode())
            cid = w.add_channel(
                f"/{name}",
                "cdr",
                sid,
                {
                    "component": name,
                    "variables": json.dumps(
                        {f: p.variable.name for p, f in zip(ordered, fields, strict=True)}
                    ),
                    "units": json.dumps(
                        {f: p.variable.unit or "" for p, f in zip(ordered, fields, strict=True)}
                    ),
                    "causality": json.dumps(
                        {f: p.variable.causality for p, f in zip(ordered, fields, strict=True)}
                    ),
                },
            )
            dec = execution.decimations[name]
            period = max(dec, -(-k // dec) * dec)
            self._plans.append(_ChannelPlan(cid, ordered, signals, execution.reader, period))

    def _event_channels(self, w: BatchWriter, execution) -> None:  # type: ignore[no-untyped-def]
        """Make the channels of fault events and of the adaptive master's steps, when the run has them."""
        self._faults_cid: int | None = None
        self._faults_done = 0
        if getattr(execution, "manipulators", None):
            fault_schema: dict[str, Any] = {
                "type": "object",
                "title": "cosim fault event",
                "properties": {
                    k: {"type": t}
                    for k, t in (
                        ("time", "number"),
                        ("event", "integer"),
                        ("model", "string"),
                        ("variable", "string"),
                        ("action", "string"),
                        ("what", "string"),
                        ("scenario", "string"),
                    )
                },
            }
            sid = w.add_schema("cosim.FaultEvent", "jsonschema", json.dumps(fault_schema).encode())
            self._faults_cid = w.add_channel("/faults", "json", sid, {"kind": "fault events"})
        self._steps_cid: int | None = None
        self._steps_done = 0
        if getattr(execution, "stepper", None) is not None:
            step_schema = {
                "type": "object",
                "title": "cosim communication step",
                "properties": {k: {"type": "number"} for k in ("time", "step", "error", "rejected")},
            }
            sid = w.add_schema("cosim.Step", "jsonschema", json.dumps(step_schema).encode())
            self._steps_cid = w.add_channel("/cosim/steps", "json", sid, {"kind": "adaptive steps"})

    def _copy_before(self, old: Path, before_ns: int) -> None:
        """Write the messages of ``old`` logged before ``before_ns`` (its fault events: up to it)."""
        from mcap.reader import make_reader

        from .recover import recover_mcap

        recover_mcap(old)  # a recording cut by a crash: every chunk it had flushed
        w = self._writer
        assert w is not None
        ids = {c.topic: c.id for c in w.channels}
        parts: dict[int, tuple[list[bytes], list[int]]] = {}
        with open(old, "rb") as f:
            for schema, channel, m in make_reader(f).iter_messages(log_time_order=False):
                limit = before_ns + 1 if channel.topic == "/faults" else before_ns
                if m.log_time >= limit:
                    continue
                cid = ids.get(channel.topic)
                if cid is None:  # a channel made while the run went (the scene's): the same here
                    s = (schema.name, schema.encoding, bytes(schema.data)) if schema else ("", "", b"")
                    cid = ids[channel.topic] = self.add_channel(
                        channel.topic, s, channel.message_encoding, dict(channel.metadata)
                    )
                recs, times = parts.setdefault(cid, ([], []))
                head = _HEAD.pack(0x05, 22 + len(m.data), cid, m.sequence, m.log_time, m.publish_time)
                recs.append(head + m.data)
                times.append(m.log_time)
        out = []
        for cid, (recs, times) in parts.items():
            sizes = np.fromiter((len(r) for r in recs), dtype=np.int64, count=len(recs))
            offsets = np.zeros(len(sizes), dtype=np.int64)
            np.cumsum(sizes[:-1], out=offsets[1:])
            out.append((cid, b"".join(recs), np.array(times, dtype=np.int64), offsets))
        w.add_chunks(out)

    def sample(self, tick: int, time: float) -> None:
        """Buffer the state after this step."""
        if self._writer is None:
            return
        k = self._k
        self._ticks[k] = tick
        self._times[k] = time
        for st, buf in self._snap.items():
            buf[k] = self._vectors[st]
        for p in self._plans:
            if p.read_extra is not None and tick % p.period == 0:
                p.extra_rows.append(p.read_extra().copy())
        self._k = k + 1
        if self._k == self.capacity or time >= self._next_flush:
            self.flush()
            self._next_flush = time + self._every

    # -- rows written by the native loop (cosim.native_loop) ---------------------------------

    def rows_free(self) -> int | None:
        """Return how many steps' rows the native loop may write before a flush (None: it may not).

        It may not when a channel reads variables through its FMU (not in the signal vectors).
        """
        if self._writer is None or any(p.read_extra is not None for p in self._plans):
            return None
        return self.capacity - self._k

    @property
    def next_flush(self) -> float:
        """The simulated time from which the next sample flushes."""
        return self._next_flush

    def same_vectors(self, base: Mapping[str, NDArray[Any]]) -> bool:
        """Tell whether the snapshot copies the starts of these vectors (the kernel's)."""
        return all(v.ctypes.data == base[st].ctypes.data for st, v in self._vectors.items() if v.size)

    def row_pointers(self) -> tuple[int, int, list[tuple[int | None, int]]]:
        """Return where the next row goes: its tick, its time, and per signal vector (address, size)."""
        k = self._k
        out: list[tuple[int | None, int]] = []
        for st in ("Real", "Integer", "Boolean"):
            buf = self._snap.get(st)
            out.append((buf[k:].ctypes.data, buf.shape[1]) if buf is not None else (None, 0))
        return self._ticks[k:].ctypes.data, self._times[k:].ctypes.data, out

    def took(self, rows: int) -> None:
        """Count ``rows`` rows the native loop wrote (none of them but the last at a flush)."""
        if rows <= 0:
            return
        self._k += rows
        time = float(self._times[self._k - 1])
        if self._k == self.capacity or time >= self._next_flush:
            self.flush()
            self._next_flush = time + self._every

    def add_flush_hook(
        self, hook: Callable[[NDArray[np.int64], NDArray[np.float64], dict[str, NDArray[Any]]], None]
    ) -> None:
        """Call ``hook(ticks, times, snapshot)`` with the buffered steps at each flush.

        ``snapshot[signal type]`` holds the signal vectors after each step, one row per step
        (columns as the algorithm's slots, :attr:`cosim.signals.SignalTable.slots`). An observer that
        derives messages from the signals (a 3-D scene) reads them from here instead of
        copying its own row every step, and the messages it logs in the hook are written
        with this flush.
        """
        self._hooks.append(hook)

    def flush(self) -> None:
        """Turn the buffered samples into one chunk per channel."""
        w, n = self._writer, self._k
        if w is None or n == 0:
            return
        ticks, times = self._ticks[:n], self._times[:n]
        if self._hooks:
            snap = {st: buf[:n] for st, buf in self._snap.items()}
            for hook in self._hooks:
                hook(ticks, times, snap)
        parts = []
        logs = np.rint(times * 1e9).astype(np.int64)
        for p in self._plans:
            # the steps this channel samples: all of them (a slice, no copies), or every period-th
            rows: slice | NDArray[np.intp] = slice(0, n)
            m = n
            if p.period != 1:
                rows = np.flatnonzero(ticks % p.period == 0)
                m = len(rows)
            if m == 0:
                continue
            rec = p.records(m)
            log = logs[rows]
            rec["seq"] = ticks[rows]
            rec["log"] = log
            rec["pub"] = log
            rec["time"] = times[rows]
            extra = np.array(p.extra_rows, dtype=np.float64).reshape(m, -1) if p.read_extra else None
            pos = 0
            for kind in ("Real", "Integer", "Boolean"):
                if not p.n[kind]:
                    continue
                out = rec[kind]
                cols, slots = p.direct[kind]
                vectors = self._snap[kind]
                if len(cols):
                    got = vectors[rows, slots] if isinstance(rows, slice) else vectors[rows][:, slots]
                    if p.all_direct[kind]:
                        out[...] = got
                    else:
                        out[:, cols] = got
                ecols = p.extra_cols[kind]
                if ecols:
                    assert extra is not None
                    out[:, ecols] = extra[:, pos : pos + len(ecols)]
                    pos += len(ecols)
            p.extra_rows.clear()
            parts.append((p.cid, rec.tobytes(), log, p.dtype.itemsize))
        w.add_chunks(parts + self._fault_parts() + self._step_parts())
        # the other channels' messages (a 3-D scene: small protobuf messages, whose doubles
        # compress poorly) go in chunks of their own, larger, at the same level (zstd's level 6
        # made them 1.7 % smaller in 4 times the time): at most FOREIGN_SECONDS of them are
        # lost with a process that dies
        pending = sum(q.count for q in self._foreign.values())
        if pending >= 500 or (pending and times[-1] >= self._foreign_due):
            t0 = _time.perf_counter()
            w.add_chunks(self._foreign_parts())
            self.foreign_seconds += _time.perf_counter() - t0
            self._foreign_due = float(times[-1]) + self.FOREIGN_SECONDS
        self._k = 0

    def add_channel(
        self, topic: str, schema: tuple[str, str, bytes], message_encoding: str, metadata: Mapping[str, str]
    ) -> int:
        """Add a channel of another kind (``schema`` = name, encoding, data); return its id.

        Call it from an observer's ``start``, after this recorder's; messages are given to
        :meth:`log` and written with the component channels' next chunk.
        """
        if self._writer is None:
            raise RuntimeError("the recorder has not started")
        for c in self._writer.channels:  # already made (a recording that goes on): the same channel
            if c.topic == topic:
                if c.id not in self._foreign:
                    self._foreign[c.id] = _Queue(c.id)
                    self._foreign[c.id].seq = self._seq_start.get(topic, 0)
                return c.id
        sid = self._writer.add_schema(*schema)
        cid = self._writer.add_channel(topic, message_encoding, sid, dict(metadata))
        self._foreign[cid] = _Queue(cid)
        self._foreign[cid].seq = self._seq_start.get(topic, 0)
        return cid

    # -- checkpoints -------------------------------------------------------------------------

    def checkpoint(self) -> dict[str, Any]:
        """Write everything so far to the file (a crash now loses nothing); return the position."""
        assert self._writer is not None and self._stream is not None
        self.flush()
        self._writer.add_chunks(self._foreign_parts())
        self._stream.flush()
        topics = {c.id: c.topic for c in self._writer.channels}
        return {
            "next_flush": self._next_flush,
            "foreign_due": self._foreign_due,
            "faults_done": self._faults_done,
            "seq": {topics[cid]: q.seq for cid, q in self._foreign.items()},
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Go on from a checkpoint's position (after :meth:`start`)."""
        self._next_flush = float(state["next_flush"])
        self._foreign_due = float(state["foreign_due"])
        self._faults_done = int(state["faults_done"])
        self._seq_start = dict(state["seq"])
        assert self._writer is not None
        for c in self._writer.channels:
            q = self._foreign.get(c.id)
            if q is not None:
                q.seq = self._seq_start.get(c.topic, q.seq)

    def log(self, channel: int, log_time_ns: int, data: bytes) -> None:
        """Queue one message of a channel made by :meth:`add_channel`."""
        self._foreign[channel].log(log_time_ns, data)

    def log_many(
        self,
        channel: int,
        log_times_ns: NDArray[np.int64],
        data: bytes | NDArray[np.uint8],
        sizes: NDArray[np.int64],
    ) -> None:
        """Queue messages of a channel made by :meth:`add_channel`, already encoded.

        ``data`` is the messages one after the other, ``sizes`` their lengths and
        ``log_times_ns`` their log times; their records are made with numpy, not one by one.
        """
        self._foreign[channel].log_many(log_times_ns, data, sizes)

    def _foreign_parts(self) -> list[tuple[int, bytes, NDArray[np.int64], Any]]:
        return [part for q in self._foreign.values() if (part := q.take()) is not None]

    def _fault_parts(self) -> list[tuple[int, bytes, NDArray[np.int64], Any]]:
        """Return the fault events applied since the last flush, as JSON messages on ``/faults``."""
        if self._faults_cid is None:
            return []
        events = self.execution.fault_log[self._faults_done :]
        out = []
        for k, e in enumerate(events):
            data = json.dumps(e).encode()
            log = round(e["time"] * 1e9)
            head = _HEAD.pack(0x05, 22 + len(data), self._faults_cid, self._faults_done + k, log, log)
            out.append(
                (self._faults_cid, head + data, np.array([log], dtype=np.int64), len(head) + len(data))
            )
        self._faults_done += len(events)
        return out

    def _step_parts(self) -> list[tuple[int, bytes, NDArray[np.int64], Any]]:
        """Return the adaptive master's steps since the last flush, as JSON messages on ``/cosim/steps``."""
        if self._steps_cid is None:
            return []
        steps = self.execution.step_log[self._steps_done :]
        out = []
        for k, e in enumerate(steps):
            data = json.dumps(e).encode()
            log = round(e["time"] * 1e9)
            head = _HEAD.pack(0x05, 22 + len(data), self._steps_cid, self._steps_done + k, log, log)
            out.append((self._steps_cid, head + data, np.array([log], dtype=np.int64), len(head) + len(data)))
        self._steps_done += len(steps)
        return out

    def finish(self, result) -> None:  # type: ignore[no-untyped-def]
        """Write the rest and the outcome; close the file, valid also after a failure."""
        if self._writer is None or self._stream is None:
            return
        try:
            self.flush()
            self._writer.add_chunks(self._foreign_parts())  # the rest
            if self._steps_cid is not None:
                self._writer.add_chunks(self._step_parts())
            if self._faults_cid is not None:
                self._writer.add_chunks(self._fault_parts())
                self._writer.add_metadata("faults", {"events": json.dumps(self.execution.fault_log)})
            self._writer.add_metadata(
                "result",
                {
                    "success": str(result.success).lower(),
                    "stop_reason": result.stop_reason,
                    "end_time": repr(result.end_time),
                    "failure": result.failure or "",
                },
            )
            self._writer.finish()
        finally:
            self._stream.close()
            self._writer = None
            self._stream = None


_KIND_ORDER = {"Real": 0, "Integer": 1, "Boolean": 2}
_HEAD = struct.Struct("<BQHIQQ")  # a Message record's opcode, length, channel, sequence, log and publish time
_HEAD_DTYPE = np.dtype(
    [("op", "u1"), ("len", "<u8"), ("chan", "<u2"), ("seq", "<u4"), ("log", "<u8"), ("pub", "<u8")]
)


class _Queue:
    """The Message records of one channel waiting for the next chunk, in the order they came."""

    def __init__(self, cid: int) -> None:
        self.cid = cid
        self.seq = 0
        self.count = 0
        self._times: list[int] = []  # the single messages since the last block
        self._recs: list[bytes] = []
        self._blocks: list[tuple[NDArray[np.int64], bytes, NDArray[np.int64]]] = []

    def log(self, log_time_ns: int, data: bytes) -> None:
        self._recs.append(
            _HEAD.pack(0x05, 22 + len(data), self.cid, self.seq, log_time_ns, log_time_ns) + data
        )
        self._times.append(log_time_ns)
        self.seq += 1
        self.count += 1

    def log_many(
        self, times: NDArray[np.int64], data: bytes | NDArray[np.uint8], sizes: NDArray[np.int64]
    ) -> None:
        n = len(sizes)
        if n == 0:
            return
        self._close_singles()
        sizes = np.asarray(sizes, dtype=np.int64)
        payload = np.frombuffer(data, dtype=np.uint8) if isinstance(data, bytes) else data.ravel()
        if payload.size != int(sizes.sum()):
            raise ValueError(f"{payload.size} bytes of data for messages of {int(sizes.sum())} bytes in all")
        head = np.empty(n, dtype=_HEAD_DTYPE)
        head["op"] = 0x05
        head["len"] = 22 + sizes
        head["chan"] = self.cid
        head["seq"] = self.seq + np.arange(n)
        head["log"] = times
        head["pub"] = times
        lengths = sizes + _HEAD.size
        offsets = np.zeros(n, dtype=np.int64)
        np.cumsum(lengths[:-1], out=offsets[1:])
        out = np.empty(int(lengths.sum()), dtype=np.uint8)
        is_head = np.zeros(out.size, dtype=bool)
        at = (offsets[:, None] + np.arange(_HEAD.size)).ravel()
        is_head[at] = True
        out[at] = head.view(np.uint8)
        out[~is_head] = payload
        self._blocks.append((np.asarray(times, dtype=np.int64), out.tobytes(), offsets))
        self.seq += n
        self.count += n

    def _close_singles(self) -> None:
        if not self._recs:
            return
        sizes = np.fromiter((len(r) for r in self._recs), dtype=np.int64, count=len(self._recs))
        offsets = np.zeros(len(sizes), dtype=np.int64)
        np.cumsum(sizes[:-1], out=offsets[1:])
        self._blocks.append((np.array(self._times, dtype=np.int64), b"".join(self._recs), offsets))
        self._times.clear()
        self._recs.clear()

    def take(self) -> tuple[int, bytes, NDArray[np.int64], NDArray[np.int64]] | None:
        """Return this channel's part of the next chunk (and empty the queue), or None."""
        self._close_singles()
        blocks, self._blocks = self._blocks, []
        self.count = 0
        if not blocks:
            return None
        if len(blocks) == 1:
            t, data, off = blocks[0]
            return (self.cid, data, t, off)
        starts = np.cumsum([0] + [len(b[1]) for b in blocks[:-1]])
        return (
            self.cid,
            b"".join(b[1] for b in blocks),
            np.concatenate([b[0] for b in blocks]),
            np.concatenate([b[2] + s for b, s in zip(blocks, starts, strict=True)]),
        )
