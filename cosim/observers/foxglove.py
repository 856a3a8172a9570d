"""Foxglove's own schemas beside cosim's channels: 3-D scenes, images and logs, recorded and live.

A scenario names a *scene* in its SSD (``<cosim:Master scene="package.module:Class"/>``):
a class made with the running :class:`~cosim.execution.Execution` that says which topics it
publishes (``topics``: topic -> a ``foxglove.messages`` class), which signals it is made of
(``signals``: ``comp.var`` names) and, for a run of steps (``rows(times, values)``, one row of
the signals per base step), which messages (``(topic, log time in ns, message)``; a message
is a ``foxglove.messages`` object, its encoded bytes, or an :class:`Encoded` batch of many).
:class:`SceneObserver` encodes them with the official ``foxglove-sdk`` (protobuf, Foxglove's
schemas) and hands them to its sinks: the run's MCAP recording (:class:`McapSink`, the same
file as the components' channels) and Foxglove's WebSocket server (:class:`LiveSink`,
``cosim run --live``), which never makes the run wait: a slow viewer loses messages, not the
run time. When the recording is its only sink, the scene reads its rows from the recorder's
own per-step snapshot of the signals when the recorder flushes, and costs the steps nothing.

Frames: cosim's world frame is NED and bodies are FRD. Foxglove displays a right-handed
frame with z up, so every scene publishes the fixed transform ``display`` -> ``ned``
(a half turn about north: x north, y west, z up on screen), and the vehicle is upright.
"""

from __future__ import annotations

import functools
import importlib
import logging
import struct
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = [
    "Scene",
    "SceneObserver",
    "McapSink",
    "LiveSink",
    "Encoded",
    "load_scene",
    "DISPLAY_TO_NED",
    "frame_transform",
    "frame_transforms",
    "frame_transforms_batch",
    "timestamp_field",
    "varint",
]

log = logging.getLogger(__name__)

#: the fixed rotation from Foxglove's display frame (z up) to NED (z down): a half turn about x
DISPLAY_TO_NED = (1.0, 0.0, 0.0, 0.0)  # quaternion x, y, z, w


@dataclass(frozen=True)
class Encoded:
    """Messages of one topic, already encoded: one after the other in ``data``."""

    #: their log times (ns)
    log_times: NDArray[np.int64]
    data: bytes | NDArray[np.uint8]
    #: their lengths (bytes)
    sizes: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.sizes)

    def messages(self) -> list[tuple[int, bytes]]:
        """Return the messages one by one: (log time, bytes)."""
        raw = bytes(self.data)
        ends = np.cumsum(self.sizes)
        starts = (ends - self.sizes).tolist()
        ends = ends.tolist()
        return [(int(t), raw[a:b]) for t, a, b in zip(self.log_times.tolist(), starts, ends, strict=True)]


class Scene(Protocol):
    """What a scenario's scene class provides."""

    topics: Mapping[str, Any]
    #: the ``comp.var`` signals it is made of
    signals: Sequence[str]

    def rows(self, times: Any, values: Any) -> list[tuple[str, int, Any]]:
        """Return the messages of a run of steps: (topic, log time in ns, message or bytes)."""
        ...


class Sink(Protocol):
    """Where encoded messages go."""

    def channel(self, topic: str, schema: tuple[str, str, bytes]) -> Any:
        """Open a channel; return its handle."""
        ...

    def log(self, handle: Any, log_time_ns: int, data: bytes) -> None:
        """Write one message."""
        ...

    def log_many(self, handle: Any, batch: Encoded) -> None:
        """Write a batch of messages."""
        ...

    def close(self) -> None:
        """Close the sink."""
        ...


def load_scene(spec: str) -> Callable[[Any], Scene]:
    """Import ``package.module:Class`` (the SSD's ``scene`` attribute)."""
    module, _, name = spec.partition(":")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as e:
        raise InputError(
            f"The scene '{spec}' named by the cosim:Master annotation cannot be loaded ({e}); install "
            "the package that holds it, or run with --no-scene."
        ) from e


class McapSink:
    """The run's MCAP recording (a :class:`~cosim.observers.mcap.McapRecorder`).

    Its channels are added when the first message comes (the recorder has started by then,
    whatever the order of the observers).
    """

    def __init__(self, recorder: Any) -> None:
        self.recorder = recorder
        self._pending: dict[int, tuple[str, tuple[str, str, bytes]]] = {}
        self._ids: dict[int, int] = {}

    def channel(self, topic: str, schema: tuple[str, str, bytes]) -> int:
        """Note a protobuf channel, added to the recording with its first message."""
        handle = len(self._pending)
        self._pending[handle] = (topic, schema)
        return handle

    def _cid(self, handle: int) -> int:
        cid = self._ids.get(handle)
        if cid is None:
            topic, schema = self._pending[handle]
            cid = self._ids[handle] = int(
                self.recorder.add_channel(topic, schema, "protobuf", {"kind": "foxglove"})
            )
        return cid

    def log(self, handle: Any, log_time_ns: int, data: bytes) -> None:
        """Queue a message for the recording's next chunk."""
        self.recorder.log(self._cid(handle), log_time_ns, data)

    def log_many(self, handle: Any, batch: Encoded) -> None:
        """Queue a batch of messages for the recording's next chunk (their records made at once)."""
        self.recorder.log_many(self._cid(handle), batch.log_times, batch.data, batch.sizes)

    def close(self) -> None:
        """Do nothing: the recorder closes its file."""


class LiveSink:
    """Foxglove's WebSocket server (foxglove-sdk), on ``host:port`` (loopback by default)."""

    def __init__(self, port: int = 8765, host: str = "127.0.0.1", name: str = "cosim") -> None:
        import foxglove

        self._foxglove = foxglove
        self.context = foxglove.Context()
        self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context)
        self.port = self.server.port

    def channel(self, topic: str, schema: tuple[str, str, bytes]) -> Any:
        """Advertise a protobuf channel on the server."""
        fg = self._foxglove
        name, encoding, data = schema
        return fg.Channel(
            topic,
            message_encoding="protobuf",
            schema=fg.Schema(name=name, encoding=encoding, data=data),
            context=self.context,
        )

    def log(self, handle: Any, log_time_ns: int, data: bytes) -> None:
        """Send a message to the subscribed viewers (dropped for a slow one, never waited for)."""
        handle.log(data, log_time=log_time_ns)

    def log_many(self, handle: Any, batch: Encoded) -> None:
        """Send a batch of messages, one by one."""
        for t, data in batch.messages():
            handle.log(data, log_time=t)

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()


class SceneObserver:
    """Run a scene and send its messages to the sinks.

    Every step it buffers the scene's signals (one row); every ``batch`` steps the scene
    turns the rows into messages, which are encoded once and given to every sink; with a
    live sink, also every thirtieth of a second of wall time (a viewer sees each step at
    ``--realtime`` pace, and about 30 updates a second when the run is faster). With the
    recording as its only sink it reads nothing itself: the recorder's flush hands it the steps since the
    last flush (:meth:`~cosim.observers.mcap.McapRecorder.add_flush_hook`), taken from the
    snapshot the recorder makes anyway, and the scene runs on ``batch`` of them at a time
    (a process that dies loses at most that many steps of the scene besides what the
    recorder loses). Put it before the recorder in the observers, so that its last rows
    reach the recording before the file closes.
    """

    def __init__(self, scene: str | Callable[[Any], Scene], sinks: Sequence[Any], batch: int = 500) -> None:
        self.factory = load_scene(scene) if isinstance(scene, str) else scene
        self.sinks = list(sinks)
        self.batch = max(1, batch)
        #: with a live viewer, the rows go out at least this often (wall seconds): ~30 frames a
        #: second, each step as it comes at --realtime pace, many steps a message run when faster
        self.live_period = 1 / 30 if any(isinstance(s, LiveSink) for s in self.sinks) else None
        self._due = 0.0
        self.scene: Scene | None = None
        self._handles: dict[str, list[Any]] = {}
        self.counts: dict[str, int] = {}
        self._recorder: Any = None
        #: wall seconds spent in the scene and its sinks (making, encoding, queueing messages)
        self.seconds = 0.0

    def start(self, execution: Any) -> None:
        """Make the scene, open its channels in every sink, and its buffer (or the recorder's hook)."""
        scene = self.factory(execution)
        for topic, cls in scene.topics.items():
            s = cls.get_schema()
            schema = (s.name, s.encoding, bytes(s.data))
            self._handles[topic] = [sink.channel(topic, schema) for sink in self.sinks]
            self.counts[topic] = 0
        s = execution.structure
        self._k = 0
        self.scene = scene
        slots = execution.signals.table.slots
        if (
            len(self.sinks) == 1
            and isinstance(self.sinks[0], McapSink)
            and hasattr(self.sinks[0].recorder, "add_flush_hook")
            and all(n in slots for n in scene.signals)
        ):
            # the recorder's snapshot holds every signal the scene needs, every step
            self._columns = [(st, np.asarray(ix, dtype=np.intp), np.asarray(cols, dtype=np.intp))
                             for st, ix, cols in _by_type([slots[n] for n in scene.signals])]  # fmt: skip
            self._width = len(scene.signals)
            self._recorder = self.sinks[0].recorder
            self._recorder.add_flush_hook(self._from_snapshot)
            self._held: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
            return
        self._read = execution.reader([s.port(n) for n in scene.signals])
        self._values = np.empty((self.batch, len(scene.signals)))
        self._times = np.empty(self.batch)

    @property
    def quiet_sample(self) -> bool:
        """Whether :meth:`sample` does nothing (the scene reads the recorder's snapshot, or has stopped)."""
        return self.scene is None or self._recorder is not None

    def sample(self, tick: int, t: float) -> None:
        """Buffer this step's row; hand a full buffer to the scene."""
        if self.scene is None or self._recorder is not None:
            return
        k = self._k
        self._values[k] = self._read()
        self._times[k] = t
        self._k = k + 1
        if self._k == self.batch:
            self._flush()
        elif self.live_period is not None and time.perf_counter() >= self._due:
            self._flush()
            self._due = time.perf_counter() + self.live_period

    def _from_snapshot(self, ticks: Any, times: NDArray[np.float64], snap: dict[str, NDArray[Any]]) -> None:
        """Turn the steps the recorder holds into the scene's rows (its flush hook)."""
        if self.scene is None:
            return
        t0 = time.perf_counter()
        values = np.empty((len(times), self._width))
        for st, ix, cols in self._columns:
            values[:, ix] = snap[st][:, cols]
        self._held.append((times.copy(), values))
        self.seconds += time.perf_counter() - t0
        if sum(len(t) for t, _ in self._held) >= self.batch:
            self._send_held()

    def _send_held(self) -> None:
        held, self._held = self._held, []
        if not held or self.scene is None:
            return
        times = np.concatenate([t for t, _ in held])
        try:
            self._send(times, np.concatenate([v for _, v in held]))
        except Exception:  # the run and its recording go on; the scene stops
            log.exception("the 3-D scene failed after t = %.6g s; the run goes on without it", times[0])
            self.scene = None

    def _flush(self) -> None:
        n, self._k = self._k, 0
        if n == 0 or self.scene is None or self._recorder is not None:
            return
        self._send(self._times[:n], self._values[:n])

    def _send(self, times: NDArray[np.float64], values: NDArray[np.float64]) -> None:
        assert self.scene is not None
        t0 = time.perf_counter()
        try:
            self._send_rows(times, values)
        finally:
            self.seconds += time.perf_counter() - t0

    def _send_rows(self, times: NDArray[np.float64], values: NDArray[np.float64]) -> None:
        assert self.scene is not None
        for topic, ns, msg in self.scene.rows(times, values):
            handles = zip(self.sinks, self._handles[topic], strict=True)
            if isinstance(msg, Encoded):
                for sink, handle in handles:
                    sink.log_many(handle, msg)
                self.counts[topic] += len(msg)
                continue
            data = msg if isinstance(msg, bytes) else msg.encode()
            for sink, handle in handles:
                sink.log(handle, ns, data)
            self.counts[topic] += 1

    def checkpoint(self) -> dict[str, Any]:
        """Send every row so far (the steps before the checkpoint's); return the scene's state."""
        if self._recorder is not None:
            self._recorder.flush()  # the steps it holds, through the hook
            self._send_held()
        else:
            self._flush()
        take = getattr(self.scene, "checkpoint", None)
        return {
            "counts": dict(self.counts),
            "failed": self.scene is None,
            "scene": take() if take is not None else None,
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Go on from a checkpoint's state (after :meth:`start`)."""
        self.counts.update(state["counts"])
        if state["failed"]:
            self.scene = None
            return
        restore = getattr(self.scene, "restore", None)
        if restore is not None and state["scene"] is not None:
            restore(state["scene"])

    def finish(self, result: Any) -> None:
        """Send the last rows, then close the sinks."""
        try:
            if self._recorder is not None:
                self._recorder.flush()  # the steps it holds, through the hook
                self._send_held()
            else:
                self._flush()
        except Exception:  # the recording matters more than the last scene messages
            log.exception("the scene failed on its last steps")
        self.scene = None
        for sink in self.sinks:
            try:
                sink.close()
            except Exception:
                log.exception("a scene sink failed to close")


def _by_type(slots: list[tuple[str, int]]) -> list[tuple[str, list[int], list[int]]]:
    """Group (signal type, slot) pairs by type: (type, positions in the list, slots)."""
    out: dict[str, tuple[list[int], list[int]]] = {}
    for i, (st, col) in enumerate(slots):
        ix, cols = out.setdefault(st, ([], []))
        ix.append(i)
        cols.append(col)
    return [(st, ix, cols) for st, (ix, cols) in out.items()]


# -- FrameTransforms encoded by hand (the schema's field numbers): every step's hot path --------


@functools.lru_cache(maxsize=8192)
def varint(n: int) -> bytes:
    """Return ``n`` (>= 0) as a protobuf varint (the times of a fixed step repeat: cached)."""
    if n < 0x80:
        return bytes((n,))
    out = bytearray()
    while n >= 0x80:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def timestamp_field(ns: int) -> bytes:
    """Return a FrameTransform's field 1, a google.protobuf.Timestamp, of ``ns`` nanoseconds."""
    sec, nsec = divmod(ns, 1_000_000_000)
    body = (b"\x08" + varint(sec) if sec else b"") + (b"\x10" + varint(nsec) if nsec else b"")
    return b"\x0a" + varint(len(body)) + body


_VECTOR3 = struct.Struct("<BdBdBd")
_QUATERNION = struct.Struct("<BdBdBdBd")


@functools.lru_cache(maxsize=64)
def _frame_ids(parent: bytes, child: bytes) -> bytes:
    """Return the parent and child frame id fields (2, 3) and the translation's tag and length."""
    return b"\x12" + varint(len(parent)) + parent + b"\x1a" + varint(len(child)) + child + b"\x22\x1b"


def frame_transform(
    stamp: bytes, parent: bytes, child: bytes, t: Sequence[float], q: Sequence[float]
) -> bytes:
    """Encode a foxglove.FrameTransform (``stamp`` from :func:`timestamp_field`).

    The same message the SDK's ``FrameTransform(...).encode()`` gives, but for zero
    doubles, which this writes explicitly (protobuf decoders read both the same); tested
    against the SDK's encoding through the standard decoder.
    """
    return b"".join(
        (
            stamp,
            _frame_ids(parent, child),
            _VECTOR3.pack(0x09, t[0], 0x11, t[1], 0x19, t[2]),
            b"\x2a\x24",
            _QUATERNION.pack(0x09, q[0], 0x11, q[1], 0x19, q[2], 0x21, q[3]),
        )
    )


def frame_transforms(transforms: Sequence[bytes]) -> bytes:
    """Return a foxglove.FrameTransforms message of encoded FrameTransform messages."""
    return b"".join([b"\x0a" + varint(len(x)) + x for x in transforms])


def _varints(v: NDArray[np.int64]) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    """Encode values 0 <= v < 2**63 as varints: a (n, 9) byte matrix and which bytes are used."""
    u = np.asarray(v, dtype=np.uint64)[:, None]
    shifts = np.arange(9, dtype=np.uint64) * np.uint64(7)
    more = (u >> (shifts + np.uint64(7))) != 0
    digits = ((u >> shifts) & np.uint64(0x7F)).astype(np.uint8) | (more.astype(np.uint8) << 7)
    used = np.ones_like(more)
    used[:, 1:] = more[:, :-1]
    return digits, used


def frame_transforms_batch(
    log_times: NDArray[np.int64],
    parent: bytes,
    child: bytes,
    translations: NDArray[np.float64],
    rotations: NDArray[np.float64],
    extra: Mapping[int, bytes] | None = None,
) -> Encoded:
    """Encode one foxglove.FrameTransforms message per row, stamped with ``log_times`` (ns).

    Row ``i`` holds the transform ``parent`` -> ``child`` of ``translations[i]`` (x, y, z)
    and ``rotations[i]`` (x, y, z, w), followed by ``extra[i]`` if given (more encoded
    FrameTransforms entries, as :func:`frame_transforms` makes: protobuf concatenates
    repeated fields). The bytes are those of :func:`frame_transform`, made for all the rows
    at once with numpy.
    """
    ns = np.asarray(log_times, dtype=np.int64)
    n = len(ns)
    if n < 16:  # a few rows (a live run sends each step as it comes): one by one is quicker
        ts, qs, ex = translations.tolist(), rotations.tolist(), extra or {}
        msgs = [
            frame_transforms([frame_transform(timestamp_field(t), parent, child, ts[i], qs[i])])
            + ex.get(i, b"")
            for i, t in enumerate(ns.tolist())
        ]
        return Encoded(ns, b"".join(msgs), np.fromiter(map(len, msgs), dtype=np.int64, count=n))
    sec, nsec = np.divmod(ns, 1_000_000_000)
    sec_d, sec_u = _varints(sec)
    nsec_d, nsec_u = _varints(nsec)
    sec_u &= (sec > 0)[:, None]
    nsec_u &= (nsec > 0)[:, None]
    ts_len = sec_u.sum(1) + (sec > 0) + nsec_u.sum(1) + (nsec > 0)
    ids = np.frombuffer(_frame_ids(parent, child), dtype=np.uint8)
    fixed = np.empty(n, dtype=[("tx", "u1"), ("x", "<f8"), ("ty", "u1"), ("y", "<f8"), ("tz", "u1"),
                               ("z", "<f8"), ("tag", "u1", (2,)), ("qx_", "u1"), ("qx", "<f8"),
                               ("qy_", "u1"), ("qy", "<f8"), ("qz_", "u1"), ("qz", "<f8"),
                               ("qw_", "u1"), ("qw", "<f8")])  # fmt: skip
    fixed["tx"], fixed["ty"], fixed["tz"] = 0x09, 0x11, 0x19
    fixed["x"], fixed["y"], fixed["z"] = translations[:, 0], translations[:, 1], translations[:, 2]
    fixed["tag"] = (0x2A, 0x24)
    fixed["qx_"], fixed["qy_"], fixed["qz_"], fixed["qw_"] = 0x09, 0x11, 0x19, 0x21
    fixed["qx"], fixed["qy"], fixed["qz"], fixed["qw"] = (rotations[:, k] for k in range(4))
    body_len = 2 + ts_len + ids.size + fixed.dtype.itemsize
    if int(body_len.max()) >= 0x80:
        raise ValueError("frame ids too long for a one-byte FrameTransform length")
    ones = np.ones((n, 1), dtype=bool)
    cols = [
        (np.full((n, 1), 0x0A, np.uint8), ones),
        (body_len.astype(np.uint8)[:, None], ones),
        (np.full((n, 1), 0x0A, np.uint8), ones),
        (ts_len.astype(np.uint8)[:, None], ones),
        (np.full((n, 1), 0x08, np.uint8), (sec > 0)[:, None]),
        (sec_d, sec_u),
        (np.full((n, 1), 0x10, np.uint8), (nsec > 0)[:, None]),
        (nsec_d, nsec_u),
        (np.broadcast_to(ids, (n, ids.size)), np.ones((n, ids.size), dtype=bool)),
        (fixed.view(np.uint8).reshape(n, -1), np.ones((n, fixed.dtype.itemsize), dtype=bool)),
    ]
    matrix = np.concatenate([c[0] for c in cols], axis=1)
    used = np.concatenate([c[1] for c in cols], axis=1)
    data = matrix[used]
    sizes = used.sum(1).astype(np.int64)
    if extra:
        rows = np.fromiter(sorted(extra), dtype=np.int64, count=len(extra))
        blobs = [extra[int(i)] for i in rows]
        lens = np.fromiter((len(b) for b in blobs), dtype=np.int64, count=len(blobs))
        ends = np.cumsum(sizes)[rows]
        data = np.insert(data, np.repeat(ends, lens), np.frombuffer(b"".join(blobs), dtype=np.uint8))
        sizes[rows] += lens
    return Encoded(ns, data, sizes)
