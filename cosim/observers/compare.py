"""Comparing two recordings message by message: are they the same bits, and from when not.

Two runs are the same when every channel holds the same messages (log time and bytes) in
the same order; how the messages are grouped into chunks does not matter. A run that went
on from a checkpoint is compared from the checkpoint's time on (``since``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ChannelDiff", "compare_recordings"]


@dataclass(frozen=True)
class ChannelDiff:
    """How one topic differs: its message counts, and the first log time (s) where it differs."""

    topic: str
    count_a: int
    count_b: int
    first_difference_s: float | None

    @property
    def same(self) -> bool:
        """Whether the topic holds the same messages in both."""
        return self.count_a == self.count_b and self.first_difference_s is None


def _messages(path: Path, since_ns: int | None) -> dict[str, list[tuple[int, bytes]]]:
    from mcap.reader import make_reader

    out: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as f:
        for _, channel, m in make_reader(f).iter_messages(log_time_order=False):
            if since_ns is not None and m.log_time < since_ns:
                continue
            out.setdefault(channel.topic, []).append((m.log_time, hashlib.sha256(m.data).digest()))
    for msgs in out.values():
        msgs.sort(key=lambda x: x[0])  # stable: messages of one time keep their order
    return out


def compare_recordings(a: str | Path, b: str | Path, since: float | None = None) -> list[ChannelDiff]:
    """Return, per topic of either recording, how ``b`` differs from ``a`` (from ``since`` s on)."""
    since_ns = None if since is None else round(since * 1e9)
    ma, mb = _messages(Path(a), since_ns), _messages(Path(b), since_ns)
    out = []
    for topic in sorted(set(ma) | set(mb)):
        xa, xb = ma.get(topic, []), mb.get(topic, [])
        first = None
        for (ta, da), (tb, db) in zip(xa, xb, strict=False):
            if ta != tb or da != db:
                first = min(ta, tb) / 1e9
                break
        else:
            if len(xa) != len(xb):
                longer = xa if len(xa) > len(xb) else xb
                first = longer[min(len(xa), len(xb))][0] / 1e9
        out.append(ChannelDiff(topic, len(xa), len(xb), first))
    return out
