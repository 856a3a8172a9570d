"""A clip of a recording's Foxglove scene: ``cosim plot RUN.mcap --animate``.

Reads the recording's ``foxglove.FrameTransforms`` and ``foxglove.SceneUpdate`` channels
(decoded with protobuf from the schemas in the file, as any MCAP reader would), poses every
entity by its frame at each frame time (the latest transform at or before it, up the frame
tree to the world frame ``ned``) and draws them with matplotlib's 3-D axes around a followed
frame (default ``vehicle``), NED shown with down pointing down. Written as a GIF (Pillow).
Cubes are drawn as wire boxes, cylinders as thick segments along their axis, spheres as
dots, line primitives as lines, triangle lists as filled triangles, a text primitive as the
title.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InputError

__all__ = ["animate"]

_WORLD = "ned"


def _decoders(summary: Any) -> dict[int, Any]:
    """Make a protobuf message class for every channel in one of Foxglove's schemas."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    out = {}
    pools: dict[int, Any] = {}
    for cid, ch in summary.channels.items():
        schema = summary.schemas.get(ch.schema_id)
        if schema is None or schema.encoding != "protobuf" or ch.message_encoding != "protobuf":
            continue
        pool = pools.get(ch.schema_id)
        if pool is None:
            pool = descriptor_pool.DescriptorPool()
            for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
                with contextlib.suppress(TypeError):  # already there
                    pool.Add(fd)
            pools[ch.schema_id] = pool
        out[cid] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return out


def _rot(q: Any) -> NDArray[np.float64]:
    x, y, z, w = q.x, q.y, q.z, q.w
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class _Frames:
    """Every transform of the recording, by child frame, in time order."""

    def __init__(self) -> None:
        self.samples: dict[str, list[tuple[float, str, NDArray[np.float64], NDArray[np.float64]]]] = {}

    def add(self, t: float, tf: Any) -> None:
        tr = tf.translation
        self.samples.setdefault(tf.child_frame_id, []).append(
            (t, tf.parent_frame_id, np.array([tr.x, tr.y, tr.z]), _rot(tf.rotation))
        )

    def freeze(self) -> None:
        self.times = {k: np.array([s[0] for s in v]) for k, v in self.samples.items()}

    def pose(
        self, frame: str, t: float, depth: int = 0
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """Position and rotation of ``frame`` in the world frame at time ``t`` (None: unknown)."""
        if frame == _WORLD:
            return np.zeros(3), np.eye(3)
        if frame not in self.samples or depth > 32:
            return None
        i = int(np.searchsorted(self.times[frame], t, side="right")) - 1
        if i < 0:
            i = 0
        _, parent, p, r = self.samples[frame][i]
        up = self.pose(parent, t, depth + 1)
        if up is None:
            return None
        P, R = up
        return P + R @ p, R @ r


def _local(pose: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    p = pose.position
    return np.array([p.x, p.y, p.z]), _rot(pose.orientation)


def _colour(c: Any) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a if c.a > 0 else 1.0)


def _box(size: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    h = size / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
    return [np.array([corners[a], corners[b]]) for a, b in edges]


def _draw(
    ax: Any,
    entity: Any,
    P: NDArray[np.float64],
    R: NDArray[np.float64],
    origin: NDArray[np.float64],
    extent: float,
) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    def world(points: NDArray[np.float64], pose: Any) -> NDArray[np.float64]:
        lp, lr = _local(pose)
        w = (P + (R @ (lp + (lr @ points.T).T).T).T) - origin
        w[np.any(np.abs(w) > 1.02 * extent, axis=1)] = np.nan  # matplotlib does not clip in 3-D
        return w

    for cube in entity.cubes:
        s = np.array([cube.size.x, cube.size.y, cube.size.z])
        if max(s[0], s[1]) > 4 * extent:  # a ground plane (the seabed): its top face in view
            lp, _ = _local(cube.pose)
            z = float((P + R @ lp)[2] - origin[2] - s[2] / 2)
            if abs(z) <= extent:
                e = extent
                quad = np.array([[-e, -e, z], [e, -e, z], [e, e, z], [-e, e, z]])
                ax.add_collection3d(Poly3DCollection([quad], facecolor=_colour(cube.color), alpha=0.6))
            continue
        for seg in _box(s):
            w = world(seg, cube.pose)
            ax.plot(w[:, 0], w[:, 1], w[:, 2], color=_colour(cube.color), lw=1.0)
    for cyl in entity.cylinders:
        h = cyl.size.z
        w = world(np.array([[0.0, 0.0, -h / 2], [0.0, 0.0, h / 2]]), cyl.pose)
        ax.plot(w[:, 0], w[:, 1], w[:, 2], color=_colour(cyl.color), lw=max(2.0, 60 * cyl.size.x))
    for sph in entity.spheres:
        w = world(np.zeros((1, 3)), sph.pose)
        ax.scatter(w[:, 0], w[:, 1], w[:, 2], color=_colour(sph.color), s=200 * sph.size.x)
    for line in entity.lines:
        pts = np.array([[p.x, p.y, p.z] for p in line.points])
        if len(pts) < 2:
            continue
        w = world(pts, line.pose)
        col = _colour(line.color)
        if line.type == 1:  # LINE_LOOP
            w = np.vstack([w, w[:1]])
        if line.type == 2:  # LINE_LIST
            for a in range(0, len(w) - 1, 2):
                ax.plot(w[a : a + 2, 0], w[a : a + 2, 1], w[a : a + 2, 2], color=col, lw=0.8)
        else:
            ax.plot(w[:, 0], w[:, 1], w[:, 2], color=col, lw=1.2)
    for tri in entity.triangles:
        pts = np.array([[p.x, p.y, p.z] for p in tri.points])
        if len(pts) < 3:
            continue
        w = world(pts, tri.pose)
        polys = [w[k : k + 3] for k in range(0, len(w) - 2, 3) if np.isfinite(w[k : k + 3]).all()]
        ax.add_collection3d(Poly3DCollection(polys, facecolor=_colour(tri.color), edgecolor="none"))


def animate(
    recording: str | Path,
    out: str | Path,
    *,
    start: float | None = None,
    stop: float | None = None,
    fps: float = 10.0,
    frames: int = 120,
    follow: str = "vehicle",
    extent: float = 1.6,
    dpi: int = 72,
) -> Path:
    """Render the recording's Foxglove scene from ``start`` to ``stop`` (s) into a GIF ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    from mcap.reader import make_reader

    recording, out = Path(recording), Path(out)
    tfs = _Frames()
    updates: list[tuple[float, Any]] = []
    with open(recording, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        decoders = _decoders(summary) if summary is not None else {}
        wanted = {cid for cid, cls in decoders.items() if cls.DESCRIPTOR.full_name in (
            "foxglove.FrameTransforms", "foxglove.FrameTransform", "foxglove.SceneUpdate")}  # fmt: skip
        if not wanted:
            raise InputError(
                f"The recording '{recording}' has no Foxglove scene (foxglove.FrameTransforms and "
                "foxglove.SceneUpdate channels) to animate; run the system with its scene (a cosim:Master "
                "scene attribute) and without --no-scene."
            )
        for _, channel, message in reader.iter_messages():
            if channel.id not in wanted:
                continue
            msg = decoders[channel.id].FromString(message.data)
            t = message.log_time * 1e-9
            name = msg.DESCRIPTOR.full_name
            if name == "foxglove.FrameTransforms":
                for tf in msg.transforms:
                    tfs.add(t, tf)
            elif name == "foxglove.FrameTransform":
                tfs.add(t, msg)
            else:
                updates.append((t, msg))
    tfs.freeze()
    if follow not in tfs.samples:
        raise InputError(f"The recording '{recording}' has no frame '{follow}' to follow; its frames are "
                         f"{', '.join(sorted(tfs.samples))}.")  # fmt: skip
    t_all = tfs.times[follow]
    t0 = float(t_all[0]) if start is None else start
    t1 = float(t_all[-1]) if stop is None else stop
    if not t1 > t0:
        raise InputError(f"--from {t0:g} must be before --to {t1:g} (the recording spans "
                         f"{t_all[0]:g}-{t_all[-1]:g} s).")  # fmt: skip
    times = np.linspace(t0, t1, max(2, frames))
    entities: dict[str, Any] = {}
    k = 0

    def advance(t: float) -> None:
        nonlocal k
        while k < len(updates) and updates[k][0] <= t + 1e-9:
            _, u = updates[k]
            for d in u.deletions:
                if d.type == 1:  # ALL
                    entities.clear()
                else:
                    entities.pop(d.id, None)
            for e in u.entities:
                entities[e.id] = e
            k += 1

    fig = plt.figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot(projection="3d", computed_zorder=False)  # drawn in order: ground first

    def draw(j: int) -> Iterable[Any]:
        t = float(times[j])
        advance(t)
        ax.cla()
        me = tfs.pose(follow, t)
        origin = me[0] if me is not None else np.zeros(3)
        label = ""

        def ground_first(e: Any) -> int:
            return 0 if any(max(c.size.x, c.size.y) > 4 * extent for c in e.cubes) else 1

        for e in sorted(entities.values(), key=ground_first):
            pose = tfs.pose(e.frame_id, t)
            if pose is None:
                continue
            _draw(ax, e, pose[0], pose[1], origin, extent)
            for txt in e.texts:
                label = txt.text or label
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_zlim(extent, -extent)  # NED: down is down
        ax.set_xlabel("north (m)")
        ax.set_ylabel("east (m)")
        ax.set_zlabel("down (m)")
        ax.set_title(f"t = {t:6.1f} s   {label}", fontsize=10, family="monospace")
        return []

    anim = FuncAnimation(fig, draw, frames=len(times), blit=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim.save(out, writer=PillowWriter(fps=max(1, round(fps))), dpi=dpi)
    plt.close(fig)
    return out
