"""Make a valid MCAP file of a recording whose writer died before finishing it.

An MCAP file gets its summary and footer only when closed; a process killed by its FMU
(or by anything else) leaves the header, the schemas and channels, and every chunk
flushed so far, and then a cut. :func:`recover_mcap` reads the records up to the cut,
keeps every complete chunk and metadata record, and writes the file again with its
message indexes, summary and footer, plus a ``result`` metadata record saying why it
ended. What the writer had not yet flushed (at most ``McapRecorder.flush_seconds`` of
simulated time) is lost.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Header, Metadata, Schema
from mcap.stream_reader import StreamReader

from .mcapfile import BatchWriter

__all__ = ["recover_mcap"]


def recover_mcap(path: str | Path, result: dict[str, str] | None = None) -> dict[str, float]:
    """Rewrite the truncated MCAP ``path`` in place as a valid file; return what was kept.

    Returns ``{"chunks": n, "messages": m, "end_time": t}`` (``t`` the last log time kept, in
    seconds). A file that is already complete is left as it is (``chunks`` is -1).
    """
    p = Path(path)
    data = p.read_bytes() if p.exists() else b""
    if _complete(data):
        return {"chunks": -1, "messages": -1, "end_time": -1.0}
    header: Header | None = None
    schemas: list[Schema] = []
    channels: list[Channel] = []
    metadata: list[Metadata] = []
    chunks: list[Chunk] = []
    try:
        for record in StreamReader(io.BytesIO(data), skip_magic=False, emit_chunks=True).records:
            if isinstance(record, Header):
                header = record
            elif isinstance(record, Schema):
                schemas.append(record)
            elif isinstance(record, Channel):
                channels.append(record)
            elif isinstance(record, Metadata):
                metadata.append(record)
            elif isinstance(record, Chunk):
                chunks.append(record)
    except (McapError, EOFError, ValueError, KeyError, OSError, IndexError):
        pass  # the cut: everything before it is kept
    tmp = p.with_suffix(p.suffix + ".recovering")
    messages = 0
    end = 0
    with open(tmp, "wb") as f:
        w = BatchWriter(f)
        w.start(header.profile if header else "ros2", header.library if header else "cosim (recovered)")
        for s in schemas:
            w.add_schema(s.name, s.encoding, s.data)
        for c in channels:
            w.add_channel(c.topic, c.message_encoding, c.schema_id, dict(c.metadata))
        for m in metadata:
            if m.name != "result":
                w.add_metadata(m.name, dict(m.metadata))
        known = {c.id for c in channels}
        for ch in chunks:
            parts = _split(ch, known)
            w.add_chunks(parts)
            for _, _, times, _ in parts:
                messages += len(times)
                if len(times):
                    end = max(end, int(times.max()))
        info = {"success": "false", "recovered": "true", "end_time": repr(end / 1e9)}
        info.update(result or {})
        w.add_metadata("result", info)
        w.finish()
    os.replace(tmp, p)
    return {"chunks": len(chunks), "messages": messages, "end_time": end / 1e9}


def _complete(data: bytes) -> bool:
    from .mcapfile import MAGIC

    return len(data) > 16 and data.endswith(MAGIC) and data.startswith(MAGIC)


def _split(chunk: Chunk, known: set[int]):  # type: ignore[no-untyped-def]
    """Return the chunk's Message records, regrouped by channel for :meth:`BatchWriter.add_chunks`."""
    import struct

    import numpy as np
    import zstandard

    if chunk.compression == "zstd":
        raw = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "":
        raw = chunk.data
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")
    head = struct.Struct("<BQ")
    msg = struct.Struct("<HIQQ")
    by: dict[int, tuple[list[bytes], list[int]]] = {}
    pos, n = 0, len(raw)
    while pos + 9 <= n:
        op, length = head.unpack_from(raw, pos)
        if pos + 9 + length > n:
            break
        if op == 0x05:
            cid, _seq, log_time, _pub = msg.unpack_from(raw, pos + 9)
            if cid in known:
                b = by.setdefault(cid, ([], []))
                b[0].append(raw[pos : pos + 9 + length])
                b[1].append(log_time)
        pos += 9 + length
    parts = []
    for cid, (recs, times) in by.items():
        sizes = {len(r) for r in recs}
        size = sizes.pop() if len(sizes) == 1 else 0
        if size == 0:  # records of several sizes: one part each (rare: cosim writes fixed-size ones)
            for r, t in zip(recs, times, strict=True):
                parts.append((cid, r, np.array([t], dtype=np.int64), len(r)))
            continue
        parts.append((cid, b"".join(recs), np.array(times, dtype=np.int64), size))
    return parts
