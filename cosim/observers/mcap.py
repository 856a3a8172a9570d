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
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from numpy.typing import NDArray

from .selection import RecorderBase

__all__ = ["McapRecorder", "Recording", "Channel", "read_mcap", "SCHEMA_VERSION"]

SCHEMA_VERSION = "1"
_HEADER = b"\x00\x01\x00\x00"  # CDR, little endian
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


class McapRecorder(RecorderBase):
    """Records the run into an MCAP file.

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
    """

    def __init__(self, path: str | Path, patterns: Sequence[str] = (), interval: float | None = None,
                 metadata: Mapping[str, str] | None = None) -> None:
        super().__init__(patterns, interval)
        self.path = Path(path)
        self.metadata = dict(metadata or {})
        self._stream: BinaryIO | None = None
        self._writer: Writer | None = None

    def start(self, execution) -> None:  # type: ignore[no-untyped-def]
        """Open the file, write metadata, schemas and channels."""
        from .. import __version__

        self._setup(execution)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path, "wb")
        w = Writer(self._stream, compression=CompressionType.ZSTD, chunk_size=4 * 1024 * 1024)
        self._writer = w
        w.start(profile="ros2", library=f"cosim {__version__}")
        s = execution.structure
        meta = {
            "system": s.name,
            "source": s.path.name,
            "cosim_version": __version__,
            "schema_version": SCHEMA_VERSION,
            "start_time": repr(execution.start_time),
            "stop_time": repr(execution.stop_time),
            "base_step": repr(execution.grid.h0),
            "algorithm": execution.algorithm_name,
            "seed": "" if execution.options.seed is None else str(execution.options.seed),
            "components": ",".join(s.components),
        }
        meta.update(self.metadata)
        w.add_metadata("cosim", meta)
        self._channels: dict[str, tuple[int, NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]] = {}
        for name, c in s.components.items():
            w.add_metadata(f"fmu:{name}", {
                "component": name,
                "fmu": Path(c.source).name,
                "guid": c.model.guid,
                "sha256": c.model.sha256,
                "fmi_version": c.model.fmi_version,
                "generation_tool": c.model.generation_tool or "",
                "step_size": repr(execution.grid.h0 * execution.decimations[name]),
            })
        for name, ports in self.ports.items():
            if not ports:
                continue
            kinds = np.array([p.variable.signal_type for p in ports])
            order = np.concatenate([np.flatnonzero(kinds == k) for k in ("Real", "Integer", "Boolean")])
            ordered = [ports[i] for i in order]
            fields = field_names([p.variable.name for p in ordered])
            text = "float64 time\n" + "".join(
                f"{_ROS[p.variable.signal_type]} {f}\n" for p, f in zip(ordered, fields, strict=True)
            )
            schema = re.sub(r"[^A-Za-z0-9]", "", name.title()) or "Component"
            sid = w.register_schema(f"cosim_msgs/msg/{schema}", "ros2msg", text.encode())
            cid = w.register_channel(f"/{name}", "cdr", sid, {
                "component": name,
                "variables": json.dumps({f: p.variable.name for p, f in zip(ordered, fields, strict=True)}),
                "units": json.dumps({f: p.variable.unit or "" for p, f in zip(ordered, fields, strict=True)}),
                "causality": json.dumps({f: p.variable.causality for p, f in zip(ordered, fields, strict=True)}),
            })
            real = kinds[order] == "Real"
            integer = kinds[order] == "Integer"
            boolean = kinds[order] == "Boolean"
            self._channels[name] = (cid, order, real, integer | boolean)
            self._kinds_ordered = None
            self._channels_bool = getattr(self, "_channels_bool", {})
            self._channels_bool[name] = boolean[integer | boolean]

    def sample(self, tick: int, time: float) -> None:
        """Write one message per due component."""
        w = self._writer
        if w is None:
            return
        ns = int(round(time * 1e9))
        head = _HEADER + np.float64(time).tobytes()
        for name, (cid, order, real, discrete) in self._channels.items():
            if tick % self.periods[name]:
                continue
            row = self.readers[name]()[order]
            data = head + row[real].tobytes()
            if discrete.any():
                d = row[discrete]
                b = self._channels_bool[name]
                data += d[~b].astype("<i8").tobytes() + d[b].astype(np.uint8).tobytes()
            w.add_message(cid, ns, data, ns, sequence=tick)

    def finish(self, result) -> None:  # type: ignore[no-untyped-def]
        """Write the outcome and close the file so that it is valid (also after a failure)."""
        if self._writer is None or self._stream is None:
            return
        self._writer.add_metadata("result", {
            "success": str(result.success).lower(),
            "stop_reason": result.stop_reason,
            "end_time": repr(result.end_time),
            "failure": result.failure or "",
        })
        self._writer.finish()
        self._stream.close()
        self._writer = None
        self._stream = None


@dataclass
class Channel:
    """One component's recorded signals."""

    component: str
    time: NDArray[np.float64]
    values: dict[str, NDArray[Any]]
    units: dict[str, str]


@dataclass
class Recording:
    """An MCAP recording read back: file metadata and channels by component."""

    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    channels: dict[str, Channel] = field(default_factory=dict)

    def __getitem__(self, dotted: str) -> NDArray[Any]:
        """``rec["comp.var"]``: the recorded values of one variable."""
        for comp in sorted(self.channels, key=len, reverse=True):
            if dotted.startswith(comp + "."):
                return self.channels[comp].values[dotted[len(comp) + 1:]]
        raise KeyError(dotted)


def _parse_schema(text: str) -> list[tuple[str, str]]:
    return [tuple(line.split()) for line in text.splitlines() if line.strip()]  # type: ignore[misc]


def read_mcap(path: str | Path) -> Recording:
    """Read a recording written by :class:`McapRecorder` back into arrays."""
    rec = Recording()
    rows: dict[int, list[bytes]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for m in reader.iter_metadata():
            rec.metadata[m.name] = dict(m.metadata)
        summary = reader.get_summary()
        assert summary is not None
        for schema, channel, message in reader.iter_messages():
            rows.setdefault(channel.id, []).append(message.data)
        for cid, channel in summary.channels.items():
            schema = summary.schemas[channel.schema_id]
            fields = _parse_schema(schema.data.decode())
            names = json.loads(channel.metadata.get("variables", "{}"))
            units = json.loads(channel.metadata.get("units", "{}"))
            dt = np.dtype([(n, {"float64": "<f8", "int64": "<i8", "bool": "u1"}[t]) for t, n in fields])
            raw = b"".join(d[4:] for d in rows.get(cid, []))
            arr = np.frombuffer(raw, dtype=dt) if raw else np.zeros(0, dtype=dt)
            comp = channel.metadata.get("component", channel.topic.lstrip("/"))
            values = {}
            for t, n in fields[1:]:
                col = arr[n]
                values[names.get(n, n)] = col.astype(bool) if t == "bool" else col
            rec.channels[comp] = Channel(comp, arr["time"].astype(float), values,
                                         {names.get(k, k): v for k, v in units.items()})
    return rec
