"""Foxglove's own schemas beside cosim's channels: 3-D scenes, images and logs, recorded and live.

A scenario names a *scene* in its SSD (``<cosim:Master scene="package.module:Class"/>``):
a class made with the running :class:`~cosim.execution.Execution` that says which topics it
publishes (``topics``: topic -> a ``foxglove.messages`` class), which signals it is made of
(``signals``: ``comp.var`` names) and, for a run of steps (``rows(times, values)``, one row of
the signals per base step), which messages (``(topic, log time in ns, message)``). :class:`SceneObserver`
encodes them with the official ``foxglove-sdk`` (protobuf, Foxglove's schemas) and hands
them to its sinks: the run's MCAP recording (:class:`McapSink`, the same file as the
components' channels) and Foxglove's WebSocket server (:class:`LiveSink`, ``cosim run
--live``), which never makes the run wait: a slow viewer loses messages, not the run time.

Frames: cosim's world frame is NED and bodies are FRD. Foxglove displays a right-handed
frame with z up, so every scene publishes the fixed transform ``display`` -> ``ned``
(a half turn about north: x north, y west, z up on screen), and the vehicle is upright.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

from ..errors import InputError

__all__ = ["Scene", "SceneObserver", "McapSink", "LiveSink", "load_scene", "DISPLAY_TO_NED"]

log = logging.getLogger(__name__)

#: the fixed rotation from Foxglove's display frame (z up) to NED (z down): a half turn about x
DISPLAY_TO_NED = (1.0, 0.0, 0.0, 0.0)  # quaternion x, y, z, w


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

    def log(self, handle: Any, log_time_ns: int, data: bytes) -> None:
        """Queue a message for the recording's next chunk."""
        cid = self._ids.get(handle)
        if cid is None:
            topic, schema = self._pending[handle]
            cid = self._ids[handle] = int(
                self.recorder.add_channel(topic, schema, "protobuf", {"kind": "foxglove"})
            )
        self.recorder.log(cid, log_time_ns, data)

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

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()


class SceneObserver:
    """Run a scene and send its messages to the sinks.

    Every step it buffers the scene's signals (one row); every ``batch`` steps (1 with a
    live sink: the viewer sees each step as it happens) the scene turns the rows into
    messages, which are encoded once and given to every sink. Put it before the recorder
    in the observers, so that its last rows reach the recording before the file closes.
    """

    def __init__(self, scene: str | Callable[[Any], Scene], sinks: Sequence[Any], batch: int = 100) -> None:
        self.factory = load_scene(scene) if isinstance(scene, str) else scene
        self.sinks = list(sinks)
        self.batch = 1 if any(isinstance(s, LiveSink) for s in self.sinks) else max(1, batch)
        self.scene: Scene | None = None
        self._handles: dict[str, list[Any]] = {}
        self.counts: dict[str, int] = {}

    def start(self, execution: Any) -> None:
        """Make the scene, open its channels in every sink, and its buffer."""
        import numpy as np

        scene = self.factory(execution)
        for topic, cls in scene.topics.items():
            s = cls.get_schema()
            schema = (s.name, s.encoding, bytes(s.data))
            self._handles[topic] = [sink.channel(topic, schema) for sink in self.sinks]
            self.counts[topic] = 0
        s = execution.structure
        self._read = execution.reader([s.port(n) for n in scene.signals])
        self._values = np.empty((self.batch, len(scene.signals)))
        self._times = np.empty(self.batch)
        self._k = 0
        self.scene = scene

    def sample(self, tick: int, time: float) -> None:
        """Buffer this step's row; hand a full buffer to the scene."""
        if self.scene is None:
            return
        k = self._k
        self._values[k] = self._read()
        self._times[k] = time
        self._k = k + 1
        if self._k == self.batch:
            self._flush()

    def _flush(self) -> None:
        n, self._k = self._k, 0
        if n == 0 or self.scene is None:
            return
        for topic, ns, msg in self.scene.rows(self._times[:n], self._values[:n]):
            data = msg if isinstance(msg, bytes) else msg.encode()
            for sink, handle in zip(self.sinks, self._handles[topic], strict=True):
                sink.log(handle, ns, data)
            self.counts[topic] += 1

    def finish(self, result: Any) -> None:
        """Send the last rows, then close the sinks."""
        try:
            self._flush()
        except Exception:  # the recording matters more than the last scene messages
            log.exception("the scene failed on its last steps")
        self.scene = None
        for sink in self.sinks:
            try:
                sink.close()
            except Exception:
                log.exception("a scene sink failed to close")
