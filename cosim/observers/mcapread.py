"""Reading a recording of :class:`~cosim.observers.mcap.McapRecorder` back into arrays.

Its chunks are read whole (one zstd block each) and split into each channel's fixed-size
records with numpy; a recording whose messages are not all in indexed chunks (another
writer's) is read record by record.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from numpy.typing import NDArray

__all__ = ["Channel", "Recording", "read_mcap"]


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
                return self.channels[comp].values[dotted[len(comp) + 1 :]]
        raise KeyError(dotted)


def _parse_schema(text: str) -> list[tuple[str, str]]:
    return [tuple(line.split()) for line in text.splitlines() if line.strip()]  # type: ignore[misc]


def read_mcap(path: str | Path) -> Recording:
    """Read a recording written by :class:`McapRecorder` back into arrays."""
    rec = Recording()
    rows: dict[int, list[NDArray[np.uint8]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for m in reader.iter_metadata():
            rec.metadata[m.name] = dict(m.metadata)
        summary = reader.get_summary()
        assert summary is not None
        if _all_in_chunks(summary):
            _read_indexed_chunks(f, summary.chunk_indexes, rows)
        else:
            f.seek(0)
            _read_rows(f, rows)
        for cid, channel in summary.channels.items():
            schema = summary.schemas[channel.schema_id]
            if channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
                continue  # not a component's channel (fault events, Foxglove's schemas)
            fields = _parse_schema(schema.data.decode())
            names = json.loads(channel.metadata.get("variables", "{}"))
            units = json.loads(channel.metadata.get("units", "{}"))
            dt = np.dtype([(n, {"float64": "<f8", "int64": "<i8", "bool": "u1"}[t]) for t, n in fields])
            blocks = [b for b in rows.get(cid, []) if b.shape[1] == dt.itemsize]
            raw = np.concatenate(blocks) if blocks else np.zeros((0, dt.itemsize), np.uint8)
            arr = np.ascontiguousarray(raw).view(dt).ravel()
            comp = channel.metadata.get("component", channel.topic.lstrip("/"))
            values = {}
            for t, n in fields[1:]:
                col = arr[n]
                values[names.get(n, n)] = col.astype(bool) if t == "bool" else col
            rec.channels[comp] = Channel(
                comp, arr["time"].astype(float), values, {names.get(k, k): v for k, v in units.items()}
            )
    return rec


def _all_in_chunks(summary: Any) -> bool:
    """Whether the summary's chunk indexes account for every message (none outside a chunk)."""
    if not summary.chunk_indexes:
        return False
    st = summary.statistics
    return st is None or st.chunk_count == len(summary.chunk_indexes)


def _read_indexed_chunks(f: Any, chunk_indexes: list[Any], rows: dict[int, list[NDArray[np.uint8]]]) -> None:
    """Read the chunks the summary indexes, straight from their offsets (no record walk)."""
    import zstandard

    dctx = zstandard.ZstdDecompressor()
    for ci in sorted(chunk_indexes, key=lambda c: c.chunk_start_offset):
        f.seek(ci.chunk_start_offset)
        raw = f.read(9 + ci.chunk_length)
        # Chunk: op, length, start time, end time, uncompressed size, crc, compression, records
        pos = 9 + 8 + 8 + 8 + 4
        (n,) = struct.unpack_from("<I", raw, pos)
        compression = raw[pos + 4 : pos + 4 + n].decode()
        pos += 4 + n
        (size,) = struct.unpack_from("<Q", raw, pos)
        data = raw[pos + 8 : pos + 8 + size]
        if compression == "zstd":
            data = dctx.decompress(data, max_output_size=ci.uncompressed_size)
        elif compression != "":
            raise ValueError(f"unsupported MCAP chunk compression '{compression}'")
        _split_chunk(data, rows)


def _split_chunk(data: bytes, rows: dict[int, list[NDArray[np.uint8]]]) -> None:
    """Append one chunk's Message records to ``rows``, a run of same-channel records at a time."""
    head = struct.Struct("<BQ")
    view = memoryview(data)
    pos, end = 0, len(data)
    while pos < end:
        op, length = head.unpack_from(view, pos)
        if op != 0x05 or length < 26:  # not a Message (or one with no CDR payload)
            pos += 9 + length
            continue
        (cid,) = struct.unpack_from("<H", view, pos + 9)
        size = 9 + length
        n_max = (end - pos) // size
        hdr = np.ndarray(
            (n_max,),
            dtype=np.dtype({"names": ["op", "len", "chan"], "formats": ["u1", "<u8", "<u2"],
                            "offsets": [0, 1, 9], "itemsize": size}),
            buffer=data,
            offset=pos,
        )  # fmt: skip
        same = (hdr["op"] == 0x05) & (hdr["len"] == length) & (hdr["chan"] == cid)
        k = n_max if same.all() else int(np.argmin(same))
        block = np.frombuffer(data, dtype=np.uint8, count=k * size, offset=pos).reshape(k, size)
        rows.setdefault(cid, []).append(block[:, 9 + 22 + 4 :])
        pos += k * size


def _read_rows(f: Any, rows: dict[int, list[NDArray[np.uint8]]]) -> None:
    """Collect every message's payload (after the CDR header) by channel id, as uint8 rows.

    The mcap reader's per-message objects cost ~20 us each, and a recording of a long
    mission holds a million messages; but a recorder's chunk holds runs of same-channel,
    same-size records, so each run is taken whole with numpy: one step per run, not per
    message (any other layout is still read, a record at a time).
    """
    import zstandard
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader

    dctx = zstandard.ZstdDecompressor()
    for record in StreamReader(f, emit_chunks=True).records:
        if isinstance(record, Message):
            payload = np.frombuffer(record.data[4:], dtype=np.uint8)
            rows.setdefault(record.channel_id, []).append(payload.reshape(1, -1))
            continue
        if not isinstance(record, Chunk):
            continue
        if record.compression == "zstd":
            data = dctx.decompress(record.data, max_output_size=record.uncompressed_size)
        elif record.compression == "":
            data = record.data
        else:
            raise ValueError(f"unsupported MCAP chunk compression '{record.compression}'")
        _split_chunk(data, rows)
