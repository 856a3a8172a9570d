"""Foxglove's own schemas beside cosim's channels: 3-D scenes, images and logs, recorded and live.

A scenario names a *scene* in its SSD (``<cosim:Master scene="package.module:Class"/>``):
a class made with the running :class:`~cosim.execution.Execution` that says which topics it
publishes (``topics``: topic -> a ``foxglove.messages`` class) and, after every base step,
which messages (``step(tick, time)`` -> ``(topic, message)`` pairs). :class:`SceneObserver`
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
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Protocol

from ..errors import InputError

__all__ = ["Scene", "SceneObserver", "McapSink", "LiveSink", "load_scene", "DISPLAY_TO_NED"]

log = logging.getLogger(__name__)

#: the fixed rotation from Foxglove's display frame (z up) to NED (z down): a half turn about x
DISPLAY_TO_NED = (1.0, 0.0, 0.0, 0.0)  # quaternion x, y, z, w


class Scene(Protocol):
    """What a scenario's scene class provides."""

    topics: Mapping[str, Any]

    def step(self, tick: int, time: float) -> Iterable[tuple[str, Any]]:
        """Return the messages after this base step."""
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
    """The run's MCAP recording (a :class:`~cosim.observers.mcap.McapRecorder` started before)."""

    def __init__(self, recorder: Any) -> None:
        self.recorder = recorder

    def channel(self, topic: str, schema: tuple[str, str, bytes]) -> int:
        """Add a protobuf channel to the recording."""
        return int(self.recorder.add_channel(topic, schema, "protobuf", {"kind": "foxglove"}))

    def log(self, handle: Any, log_time_ns: int, data: bytes) -> None:
        """Queue a message for the recording's next chunk."""
        self.recorder.log(handle, log_time_ns, data)

    def close(self) -> None:
        """Do nothing: the recorder closes its file."""
        pass  # the recorder closes its file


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
    """Run a scene and send its messages to the sinks (an observer after the recorder)."""

    def __init__(self, scene: str | Callable[[Any], Scene], sinks: Sequence[Any]) -> None:
        self.factory = load_scene(scene) if isinstance(scene, str) else scene
        self.sinks = list(sinks)
        self.scene: Scene | None = None
        self._handles: dict[str, list[Any]] = {}
        self.counts: dict[str, int] = {}

    def start(self, execution: Any) -> None:
        """Make the scene and open its channels in every sink."""
        self.scene = self.factory(execution)
        for topic, cls in self.scene.topics.items():
            s = cls.get_schema()
            schema = (s.name, s.encoding, bytes(s.data))
            self._handles[topic] = [sink.channel(topic, schema) for sink in self.sinks]
            self.counts[topic] = 0

    def sample(self, tick: int, time: float) -> None:
        """Send the scene's messages after this step."""
        if self.scene is not None:
            self._emit(self.scene.step(tick, time), time)

    def _emit(self, messages: Iterable[tuple[str, Any]], time: float) -> None:
        ns = round(time * 1e9)
        for topic, msg in messages:
            data = msg if isinstance(msg, bytes) else msg.encode()
            for sink, handle in zip(self.sinks, self._handles[topic], strict=True):
                sink.log(handle, ns, data)
            self.counts[topic] += 1

    def finish(self, result: Any) -> None:
        """Close the sinks (the recorder may already be closed: a scene speaks in its steps)."""
        # (the recorder may already be closed: a scene says everything in its steps)
        self.scene = None
        for sink in self.sinks:
            try:
                sink.close()
            except Exception:
                log.exception("a scene sink failed to close")
