"""A minimal MCAP writer for batches of fixed-size messages.

The mcap package's Writer encodes one message per Python call (a few microseconds
each); a mission writes about a million. This writer takes a whole chunk of already
serialized Message records at once (built with numpy by the recorder) and writes the
chunk, its message index and, at the end, the summary section, using the mcap
package's public record classes for everything else. The files are standard MCAP
(indexed, zstd-compressed chunks, statistics, summary offsets) and the mcap reader
and Foxglove read them.
"""

from __future__ import annotations

import struct
import zlib
from typing import Any, BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from numpy.typing import NDArray

__all__ = ["BatchWriter", "MESSAGE_HEADER"]

MAGIC = struct.pack("<8B", 137, 77, 67, 65, 80, 48, 13, 10)
#: A Chunk record up to its records: opcode, length, start and end time, uncompressed size and
#: CRC, the compression (its length and "zstd"), the records' length; what the length counts of it.
_CHUNK_HEAD = struct.Struct("<BQQQQII4sQ")
_CHUNK_FIXED = _CHUNK_HEAD.size - 9
#: Bytes of a Message record before its data: opcode, length, channel, sequence, log, publish.
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8


class BatchWriter:
    """Writes an MCAP file; messages arrive as whole chunks of serialized records."""

    def __init__(self, stream: BinaryIO, compression_level: int = 1) -> None:
        self.stream = stream
        self.zstd = zstandard.ZstdCompressor(level=compression_level)
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunk_indexes: list[ChunkIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.counts: dict[int, int] = {}
        self.message_count = 0
        self.start_time: int | None = None
        self.end_time = 0
        self._offsets: dict[tuple[int, int], NDArray[np.uint64]] = {}

    def _write(self, record: object) -> tuple[int, int]:
        b = RecordBuilder()
        record.write(b)  # type: ignore[attr-defined]
        data = b.end()
        offset = self.stream.tell()
        self.stream.write(data)
        return offset, len(data)

    def start(self, profile: str, library: str) -> None:
        """Write the magic and the header."""
        self.stream.write(MAGIC)
        self._write(Header(profile=profile, library=library))

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema; return its id."""
        s = Schema(id=len(self.schemas) + 1, name=name, encoding=encoding, data=data)
        self.schemas.append(s)
        self._write(s)
        return s.id

    def add_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        """Register a channel; return its id."""
        c = Channel(
            id=len(self.channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=metadata,
        )
        self.channels.append(c)
        self.counts[c.id] = 0
        self._write(c)
        return c.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record (indexed in the summary)."""
        offset, length = self._write(Metadata(name=name, metadata=data))
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_chunk(
        self, channel_id: int, records: bytes, log_times: NDArray[np.int64], record_size: int
    ) -> None:
        """Write ``len(log_times)`` Message records of one channel, each ``record_size`` bytes."""
        self.add_chunks([(channel_id, records, log_times, record_size)])

    def add_chunks(
        self, parts: list[tuple[int, bytes, NDArray[np.int64], Any]], level: int | None = None
    ) -> None:
        """Write the Message records of several channels as one chunk, with an index per channel.

        ``parts`` holds (channel, serialized records, their log times, bytes per record): an
        int for records of one size, or an array of each record's offset in the bytes.
        """
        parts = [p for p in parts if len(p[2])]
        if not parts:
            return
        records = b"".join(p[1] for p in parts)
        zstd = self.zstd if level is None else zstandard.ZstdCompressor(level=level)
        compressed = zstd.compress(records)
        times = np.concatenate([p[2] for p in parts]) if len(parts) > 1 else parts[0][2]
        start, end = int(times.min()), int(times.max())
        # the Chunk record (as mcap's Chunk.write makes it), its data written without a copy
        head = _CHUNK_HEAD.pack(Opcode.CHUNK, _CHUNK_FIXED + len(compressed), start, end, len(records),
                                zlib.crc32(records), 4, b"zstd", len(compressed))  # fmt: skip
        chunk_offset = self.stream.tell()
        self.stream.write(head)
        self.stream.write(compressed)
        chunk_length = len(head) + len(compressed)
        # one message index per channel (parts of one channel are merged), written at once
        by: dict[int, list[NDArray[Any]]] = {}
        pos = 0
        for cid, recs, log_times, record_size in parts:
            n = len(log_times)
            index = np.empty((n, 2), dtype="<u8")
            index[:, 0] = log_times
            if isinstance(record_size, np.ndarray):
                index[:, 1] = record_size
            else:
                index[:, 1] = self._steps(n, record_size)
            index[:, 1] += np.uint64(pos)
            by.setdefault(cid, []).append(index)
            pos += len(recs)
            self.counts[cid] += n
            self.message_count += n
        offsets: dict[int, int] = {}
        first = self.stream.tell()
        out, at = [], first
        for cid, pieces in by.items():
            body = (pieces[0] if len(pieces) == 1 else np.concatenate(pieces)).tobytes()
            offsets[cid] = at
            out.append(struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(body), cid, len(body)))
            out.append(body)
            at += 15 + len(body)
        self.stream.write(b"".join(out))
        self.chunk_indexes.append(
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=chunk_offset,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=at - first,
                compression="zstd",
                compressed_size=len(compressed),
                uncompressed_size=len(records),
            )
        )
        self.start_time = start if self.start_time is None else min(self.start_time, start)
        self.end_time = max(self.end_time, end)
        self.stream.flush()

    def _steps(self, n: int, size: int) -> NDArray[np.uint64]:
        """Return the offsets 0, size, 2 size, ... of ``n`` records of one size (cached)."""
        key = (n, size)
        got = self._offsets.get(key)
        if got is None:
            if len(self._offsets) > 64:
                self._offsets.clear()
            got = self._offsets[key] = np.arange(n, dtype=np.uint64) * np.uint64(size)
        return got

    def finish(self) -> None:
        """Write the data end, the summary section and the footer."""
        self._write(DataEnd(data_section_crc=0))
        summary_start = self.stream.tell()
        b = RecordBuilder()
        offsets = []

        def group(opcode: int, records: list[object]) -> None:
            if not records:
                return
            start = b.count
            for r in records:
                r.write(b)  # type: ignore[attr-defined]
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode, group_start=summary_start + start, group_length=b.count - start
                )
            )

        stats = Statistics(
            message_count=self.message_count,
            schema_count=len(self.schemas),
            channel_count=len(self.channels),
            attachment_count=0,
            metadata_count=len(self.metadata_indexes),
            chunk_count=len(self.chunk_indexes),
            message_start_time=self.start_time or 0,
            message_end_time=self.end_time,
            channel_message_counts=dict(self.counts),
        )
        group(Opcode.SCHEMA, list(self.schemas))
        group(Opcode.CHANNEL, list(self.channels))
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, list(self.chunk_indexes))
        group(Opcode.METADATA_INDEX, list(self.metadata_indexes))
        offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        data = b.end()
        crc = zlib.crc32(data)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), crc)
        self.stream.write(data)
        rb = RecordBuilder()
        Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc).write(rb)
        self.stream.write(rb.end())
        self.stream.write(MAGIC)
