"""The mission in Foxglove's 3-D panel: frames, bodies, tracks, the camera's view and phase log.

The scene of every mission scenario (``<cosim:Master scene="scenarios.observers.scene:MissionScene"/>``),
run by :class:`cosim.observers.foxglove.SceneObserver` into the recording and to
``cosim run --live``. Topics:

``/tf`` (``foxglove.FrameTransforms``), one message every base step
    ``ned`` -> ``vehicle`` (the truth pose from the hydrodynamics) in every message (made
    for a whole run of steps at once, :func:`cosim.observers.foxglove.frame_transforms_batch`);
    ``ned`` -> ``vehicle_ins`` (the INS estimate, a ghost of the vehicle) once a second;
    ``vehicle`` -> ``cup`` (the arm FMU's end effector), the arm's link frames and ``ned`` ->
    ``starfish`` every half second while they move; the fixed frames (``display`` -> ``ned``,
    ``vehicle`` -> ``arm_base``, ``vehicle`` -> ``camera``) every 10 s. Foxglove interpolates
    between a frame's samples. ``display`` is Foxglove's z-up root (a half turn of NED about
    north), so the vehicle (FRD) is upright and north is +x. (Every frame at every step would
    make the recording a third larger: the rates keep the scene under a tenth of it.)
``/scene`` (``foxglove.SceneUpdate``)
    the hull and thrusters, the arm links and cup, the starfish, the basket, the seabed
    patch, the descent weight (deleted when it is dropped), the camera frustum and light
    cone, a label with the mission phase: at the start, every 60 s and on a phase change;
    the truth and INS tracks (a point every 2 s) and the commanded waypoints as line-strip
    segments every 30 s.
``/camera/image`` (``foxglove.CompressedImage``) and ``/camera/annotations``
    the camera FMU's frames (PNG) while it saves them (``camera.record_images``, which
    ``cosim run --images`` sets: every camera step; or ``camera.save_frames``, every
    ``camera.save_every``-th), with the detection drawn as a circle.
``/log`` (``foxglove.Log``)
    one line per phase transition and on a failure.
"""

from __future__ import annotations

import math
import os
import time as _time
from pathlib import Path
from typing import Any

import foxglove.messages as fm
import numpy as np
from numpy.typing import NDArray

from components.arm_control import ArmGeometry
from components.mission import FAILURES, Phase
from components.thrusters import DEFAULT_GEOMETRY
from cosim.observers.foxglove import (
    DISPLAY_TO_NED,
    frame_transform,
    frame_transforms,
    frame_transforms_batch,
    timestamp_field,
)

__all__ = ["MissionScene", "euler_quaternion_array"]


def euler_quaternion_array(phi: Any, theta: Any, psi: Any) -> NDArray[np.float64]:
    """Return the quaternions (n, 4: x, y, z, w) of arrays of ZYX Euler angles."""
    cf, sf = np.cos(phi / 2), np.sin(phi / 2)
    ct, st = np.cos(theta / 2), np.sin(theta / 2)
    cp, sp = np.cos(psi / 2), np.sin(psi / 2)
    return np.stack(
        [
            sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp,
            cf * ct * cp + sf * st * sp,
        ],
        axis=1,
    )


def _q(x: float, y: float, z: float, w: float) -> fm.Quaternion:
    return fm.Quaternion(x=x, y=y, z=z, w=w)


def _v(x: float, y: float, z: float) -> fm.Vector3:
    return fm.Vector3(x=float(x), y=float(y), z=float(z))


def _p(x: float, y: float, z: float) -> fm.Point3:
    return fm.Point3(x=float(x), y=float(y), z=float(z))


def _c(r: float, g: float, b: float, a: float = 1.0) -> fm.Color:
    return fm.Color(r=r, g=g, b=b, a=a)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, q: tuple[float, ...] = (0, 0, 0, 1)) -> fm.Pose:
    return fm.Pose(position=_v(x, y, z), orientation=_q(*q))


def _ts(t: float) -> fm.Timestamp:
    ns = round(t * 1e9)
    return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _about_y(a: float) -> tuple[float, float, float, float]:
    return (0.0, math.sin(a / 2), 0.0, math.cos(a / 2))


def _yaw_pitch(yaw: float, pitch: float) -> tuple[float, float, float, float]:
    """Return the quaternion of a turn about z by ``yaw`` followed by one about y by ``pitch``."""
    c1, s1 = math.cos(yaw / 2), math.sin(yaw / 2)
    cy, sy = math.cos(pitch / 2), math.sin(pitch / 2)
    return (-s1 * sy, c1 * sy, s1 * cy, c1 * cy)


def _z_to(d: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """Return the quaternion turning +z onto the unit vector ``d``."""
    z = d[2]
    axis = np.cross((0.0, 0.0, 1.0), d)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return (0, 0, 0, 1) if z > 0 else (1, 0, 0, 0)
    ang = math.atan2(s, z)
    ax = axis / s * math.sin(ang / 2)
    return (float(ax[0]), float(ax[1]), float(ax[2]), math.cos(ang / 2))


class MissionScene:
    """The mission's Foxglove scene, made from the signals of a running execution."""

    #: the rates (s) of what is not sent every step; the vehicle's truth pose is. Foxglove
    #: interpolates transforms between their samples, so the arm and the INS ghost move
    #: smoothly at these rates, and the recording grows by less than a tenth
    MOVING_EVERY = 0.5  # the arm and the starfish while they move
    INS_EVERY = 1.0  # the INS estimate (a ghost of the vehicle)
    FIXED_EVERY = 10.0  # the fixed frames
    STATIC_EVERY = 60.0  # the bodies again (for a viewer that joins late, or a seek)
    TRACK_EVERY = 30.0  # a segment of the tracks
    TRACK_POINT_EVERY = 2.0  # a point of the tracks

    topics = {
        "/tf": fm.FrameTransforms,
        "/scene": fm.SceneUpdate,
        "/camera/image": fm.CompressedImage,
        "/camera/annotations": fm.ImageAnnotations,
        "/log": fm.Log,
    }

    def __init__(self, execution: Any) -> None:
        self.ex = execution
        s = execution.structure
        self.has = {
            c: c in s.components for c in ("hydrodynamics", "ins", "arm", "mission", "camera", "ocean")
        }
        names: list[str] = []

        def want(comp: str, *vars_: str) -> None:
            if self.has.get(comp):
                names.extend(f"{comp}.{v}" for v in vars_)

        want("hydrodynamics", "eta.x", "eta.y", "eta.z", "eta.phi", "eta.theta", "eta.psi")
        want("ins", "eta_hat.x", "eta_hat.y", "eta_hat.z", "eta_hat.phi", "eta_hat.theta", "eta_hat.psi")
        want("arm", "q[1]", "q[2]", "q[3]", "ee_body.x", "ee_body.y", "ee_body.z")
        want("arm", "object.x", "object.y", "object.z", "grasped", "in_basket")
        want("mission", "phase", "failure", "release_weight", "wp.x", "wp.y", "wp.z")
        want("camera", "detected", "pixel.u", "pixel.v", "area_px")
        #: the signals the scene is made of (SceneObserver buffers them, a row per step)
        self.signals = names
        self.index = {n: i for i, n in enumerate(names)}
        six = ("x", "y", "z", "phi", "theta", "psi")
        self._eta_names = [f"hydrodynamics.eta.{k}" for k in six]
        self._i_est = [self.index.get(f"ins.eta_hat.{k}", 0) for k in six]
        self._i_eta = [self.index.get(f"hydrodynamics.eta.{k}", 0) for k in six]
        self._mission_prev: NDArray[np.float64] | None = None
        self._next_other = -math.inf
        arm = ("q[1]", "q[2]", "q[3]", "ee_body.x", "ee_body.y", "ee_body.z")
        self._i_arm = [self.index.get(f"arm.{k}", 0) for k in arm]
        self._i_obj = [self.index.get(f"arm.object.{k}", 0) for k in "xyz"]
        self._i_wp = [self.index.get(f"mission.wp.{k}", 0) for k in "xyz"]
        self._grid: dict[str, int] = {}

        def param(name: str, default: float) -> float:
            comp = name.split(".")[0]
            if not self.has.get(comp):
                return default
            try:
                return float(execution.reader([s.port(name)])()[0])
            except Exception:
                return default

        self.geometry = ArmGeometry()
        self.arm_base = (param("arm.base.x", 0.45), param("arm.base.y", 0.0), param("arm.base.z", 0.3))
        self.basket = (param("arm.basket.x", 1.25), param("arm.basket.y", 0.3), param("arm.basket.z", 0.55))
        self.mount = (
            param("camera.mount.x", 0.3),
            param("camera.mount.y", 0.0),
            param("camera.mount.z", 0.35),
        )
        self.hfov = math.radians(param("camera.hfov", 55.0))
        self.light = math.radians(param("camera.light_half_angle", 30.0))
        self.aspect = param("camera.height", 96.0) / max(param("camera.width", 128.0), 1.0)
        self.seafloor = param("ocean.seafloor_depth", 6000.0)
        self.frames = self._frame_source()
        self._last: dict[str, tuple[float, ...]] = {}
        self._next_static = -math.inf
        self._shapes: list[tuple[str, str, dict[str, Any]]] | None = None
        self._next_fixed = -math.inf
        self._next_track = execution.start_time + self.TRACK_EVERY
        self._track: dict[str, list[tuple[float, ...]]] = {"truth": [], "ins": [], "wp": []}
        self._segment = 0
        self._phase: int | None = None
        self._failure = 0
        self._weight = True
        self._site: tuple[float, float] | None = None

    # -- checkpoints ----------------------------------------------------------------------

    #: made again from the parameters by a scene that goes on (the static shapes: SDK objects)
    _REMADE = frozenset({"ex", "_shapes", "_weight_shape"})

    def checkpoint(self) -> dict[str, Any]:
        """Return what the scene has kept of the run so far (tracks, what was last sent)."""
        return {k: v for k, v in vars(self).items() if k not in self._REMADE}

    def restore(self, state: dict[str, Any]) -> None:
        """Go on from :meth:`checkpoint`'s state (the execution is this run's)."""
        vars(self).update(state)

    # -- where the camera's frames are --------------------------------------------------

    def _frame_source(self) -> tuple[Path, str, int] | None:
        """Find the camera's PNG frames if it saves them: (folder, name prefix, every)."""
        if not self.has.get("camera"):
            return None
        s = self.ex.structure
        try:
            record, save, every = self.ex.reader(
                [s.port("camera.record_images"), s.port("camera.save_frames"), s.port("camera.save_every")]
            )()
            if not (record or save):
                return None
            every = 1 if record else int(every)
            v = s.port("camera.frame_dir").variable
            folder = self.ex.slaves["camera"].get_values("String", [v.value_reference])[0]
        except Exception:
            return None
        # the camera saves its k-th frame (k = 0, 1, ... one per camera step) when k % every
        # == 0 and it sees the seabed; files older than this run are not its frames
        self._last_frame = -1
        self._h_camera = self.ex.grid.h0 * self.ex.decimations["camera"]
        self._wall0 = _time.time() - 1.0
        return Path(folder), "camera", max(every, 1)

    # -- the messages --------------------------------------------------------------------

    def rows(self, times: NDArray[np.float64], values: NDArray[np.float64]) -> list[tuple[str, int, Any]]:
        """Return the messages of a run of steps: ``values[i]`` holds :attr:`signals` at ``times[i]``.

        Each message is (topic, log time in ns, message or encoded bytes), in time order.
        """
        out: list[tuple[str, int, Any]] = []
        n = len(times)
        if not n:
            return out
        ix = self.index
        log_ns = np.rint(times * 1e9).astype(np.int64)
        # the vehicle's pose is sent every step, made for the whole run of steps at once
        # (frame_transforms_batch); a step that carries anything else goes through _row:
        # one that something is due at, or where the mission's phase or failure changes
        special = np.zeros(n, dtype=bool)
        if self.has["mission"]:
            m = values[:, [ix["mission.phase"], ix["mission.failure"], ix["mission.release_weight"]]]
            prev = self._mission_prev if self._mission_prev is not None else m[0] + 1.0
            special |= np.any(np.diff(m, axis=0, prepend=prev[None, :]) != 0.0, axis=1)
            self._mission_prev = m[-1].copy()
        if self.frames is not None:
            special[:] = True
        specials = np.flatnonzero(special)
        extra: dict[int, bytes] = {}
        # what is due on a fixed grid of times is made for the whole run at once: the INS
        # ghost's transform and the points of the tracks
        if self.has["ins"]:
            r = np.flatnonzero(self._on_grid("ins", times, self.INS_EVERY))
            est = values[r][:, self._i_est]
            ghost = frame_transforms_batch(
                log_ns[r], b"ned", b"vehicle_ins", est[:, :3], euler_quaternion_array(*est[:, 3:].T)
            )
            extra = dict(zip(r.tolist(), (m for _, m in ghost.messages()), strict=True))
        track_rows = (
            np.flatnonzero(self._on_grid("track", times, self.TRACK_POINT_EVERY))
            if self.has["hydrodynamics"]
            else np.zeros(0, dtype=np.intp)
        )
        tracked = 0  # the track rows taken so far
        # the arm's check, every MOVING_EVERY on the grid, where it (or the starfish) may
        # have moved: a check that finds them where they were sends nothing and changes
        # nothing, so skipping the checks of a run of steps that holds still gives the same
        # messages whatever the runs of steps are
        moving = self._on_grid("moving", times, self.MOVING_EVERY)
        if self._still_all(values):
            moving[:] = False
        checks = np.flatnonzero(moving)
        i = 0
        while i < n:
            due = int(np.searchsorted(times, self._next_other - 1e-9, side="left"))
            k = int(np.searchsorted(specials, i, side="left"))
            m = int(np.searchsorted(checks, i, side="left"))
            i = max(
                i,
                min(
                    due,
                    int(specials[k]) if k < len(specials) else n,
                    int(checks[m]) if m < len(checks) else n,
                ),
            )
            if i >= n:
                break
            t = float(times[i])
            v = values[i].tolist()
            if not special[i] and t < self._next_other - 1e-9 and self._still(v):
                pass  # only the arm's check was due, and nothing moved
            else:
                upto = int(np.searchsorted(track_rows, i, side="right"))
                self._add_track_points(values[track_rows[tracked:upto]])
                tracked = upto
                ns = int(log_ns[i])
                tfs, msgs = self._row(t, ns, v, bool(moving[i]))
                out += [(topic, ns, msg) for topic, msg in msgs]
                if tfs:
                    extra[i] = extra.get(i, b"") + frame_transforms(tfs)
                self._next_other = min(self._next_fixed, self._next_static, self._next_track)
            i += 1
        self._add_track_points(values[track_rows[tracked:]])
        if self.has["hydrodynamics"]:
            e = values[:, self._i_eta]
            quats = euler_quaternion_array(e[:, 3], e[:, 4], e[:, 5])
            out.append(
                (
                    "/tf",
                    int(log_ns[0]),
                    frame_transforms_batch(log_ns, b"ned", b"vehicle", e[:, :3], quats, extra),
                )
            )
        else:
            out += [("/tf", int(log_ns[i]), extra[i]) for i in sorted(extra)]
        return out

    def _on_grid(self, key: str, times: NDArray[np.float64], every: float) -> NDArray[np.bool_]:
        """Return which steps start a new interval of ``every`` seconds since the run's start."""
        k = np.floor((times - self.ex.start_time) / every + 1e-9).astype(np.int64)
        fire = np.diff(k, prepend=self._grid.get(key, -1)) != 0
        self._grid[key] = int(k[-1])
        return fire

    def _add_track_points(self, rows: NDArray[np.float64]) -> None:
        """Add the tracks' points at these rows of the signals."""
        if not len(rows):
            return
        self._track["truth"] += map(tuple, rows[:, self._i_eta[:3]].tolist())
        if self.has["ins"]:
            self._track["ins"] += map(tuple, rows[:, self._i_est[:3]].tolist())
        if self.has["mission"]:
            wps = self._track["wp"]
            for wp in map(tuple, rows[:, self._i_wp].tolist()):
                if not wps or max(abs(a - b) for a, b in zip(wp, wps[-1], strict=True)) > 0.05:
                    wps.append(wp)

    def _still_all(self, values: NDArray[np.float64]) -> bool:
        """Whether the arm and the starfish stay where they were last sent at every one of these steps."""
        if not self.has["arm"]:
            return True
        for key, idx in (("arm", self._i_arm), ("starfish", self._i_obj)):
            old = self._last.get(key)
            if old is None or float(np.abs(values[:, idx] - np.asarray(old)).max()) >= 1e-6:
                return False
        return True

    def _still(self, v: list[float]) -> bool:
        """Whether the arm and the starfish are where they were last sent (or there is no arm)."""
        if not self.has["arm"]:
            return True
        for key, idx in (("arm", self._i_arm), ("starfish", self._i_obj)):
            old = self._last.get(key)
            if old is None or max(abs(a - v[j]) for a, j in zip(old, idx, strict=True)) >= 1e-6:
                return False
        return True

    def _row(
        self, time: float, ns: int, v: list[float], moving: bool
    ) -> tuple[list[bytes], list[tuple[str, Any]]]:
        """Return a step's transforms other than the vehicle's (encoded) and its other messages.

        ``moving``: the arm's check is due (send the arm's and the starfish's frames if they moved).
        """
        fixed = time >= self._next_fixed - 1e-9
        ix = self.index
        g = lambda n: v[ix[n]]  # noqa: E731
        stamp = timestamp_field(ns)
        out: list[tuple[str, Any]] = []
        tfs: list[bytes] = []

        def tf(parent: bytes, child: bytes, t: tuple[float, ...], q: tuple[float, ...]) -> None:
            tfs.append(frame_transform(stamp, parent, child, t, q))

        if fixed:
            self._next_fixed = time + self.FIXED_EVERY
            tf(b"display", b"ned", (0.0, 0.0, 0.0), DISPLAY_TO_NED)
        if self.has["hydrodynamics"]:  # the vehicle's own transform is made for every step in rows()
            eta = [v[ix[n]] for n in self._eta_names]
            if self._site is None:
                self._site = (eta[0], eta[1])
            if fixed:
                tf(b"vehicle", b"camera", self.mount, (0, 0, 0, 1))
        if self.has["arm"] and (moving or fixed):
            q = (g("arm.q[1]"), g("arm.q[2]"), g("arm.q[3]"))
            ee = (g("arm.ee_body.x"), g("arm.ee_body.y"), g("arm.ee_body.z"))
            if fixed:
                tf(b"vehicle", b"arm_base", self.arm_base, (0, 0, 0, 1))
            if (moving and self._changed("arm", q + ee)) or fixed:
                # the upper arm: the shoulder's yaw, then its pitch (z then y)
                tf(b"arm_base", b"arm_upper", (0.0, 0.0, 0.0), _yaw_pitch(q[0], -q[1]))
                tf(b"arm_upper", b"arm_forearm", (self.geometry.l1, 0.0, 0.0), _about_y(-q[2]))
                # the cup where the arm FMU says it is, oriented with the forearm
                tf(b"vehicle", b"cup", ee, _yaw_pitch(q[0], -(q[1] + q[2])))
            obj = (g("arm.object.x"), g("arm.object.y"), g("arm.object.z"))
            if (moving and self._changed("starfish", obj)) or fixed:
                tf(b"ned", b"starfish", obj, (0, 0, 0, 1))
        if self.has["mission"]:
            out += self._mission(time, g)
        out += self._scene(time, g)
        if self.frames is not None:
            out += self._images(time, _ts(time), g)
        return tfs, out

    def _changed(self, key: str, value: tuple[float, ...]) -> bool:
        old = self._last.get(key)
        if old is not None and max(abs(a - b) for a, b in zip(old, value, strict=True)) < 1e-6:
            return False
        self._last[key] = value
        return True

    def _mission(self, time: float, g: Any) -> list[tuple[str, Any]]:
        phase = round(g("mission.phase"))
        failure = round(g("mission.failure"))
        weight = g("mission.release_weight") > 0.5
        if (
            phase == self._phase
            and (not failure or failure == self._failure)
            and not (self._weight and weight)
        ):
            return []
        out: list[tuple[str, Any]] = []
        ts = _ts(time)
        if phase != self._phase:
            prev = Phase.NAMES.get(self._phase, "start") if self._phase is not None else "start"
            name = Phase.NAMES.get(phase, str(phase))
            msg = f"phase {name} (after {prev}) at t = {time:.1f} s"
            out.append(("/log", fm.Log(timestamp=ts, level=fm.LogLevel.Info, message=msg, name="mission")))
            self._phase = phase
            out.append(("/scene", fm.SceneUpdate(entities=[self._label(ts)])))
        if failure and failure != self._failure:
            reason = FAILURES.get(failure) or f"timeout of phase {Phase.NAMES.get(failure, failure)}"
            msg = f"mission failed: {reason} (code {failure}) at t = {time:.1f} s"
            out.append(("/log", fm.Log(timestamp=ts, level=fm.LogLevel.Error, message=msg, name="mission")))
            self._failure = failure
            out.append(("/scene", fm.SceneUpdate(entities=[self._label(ts)])))
        if self._weight and weight:
            self._weight = False
            out.append(
                (
                    "/log",
                    fm.Log(
                        timestamp=ts, level=fm.LogLevel.Info, message="descent weight dropped", name="mission"
                    ),
                )
            )
            dele = fm.SceneEntityDeletion(
                timestamp=ts, type=fm.SceneEntityDeletionType.MatchingId, id="weight"
            )
            out.append(("/scene", fm.SceneUpdate(deletions=[dele])))
        return out

    def _scene(self, time: float, g: Any) -> list[tuple[str, Any]]:
        out: list[tuple[str, Any]] = []
        entities: list[fm.SceneEntity] = []
        if time >= self._next_static:
            self._next_static = time + self.STATIC_EVERY
            entities += self._bodies(_ts(time))
        # the tracks (their points are added in rows()): a segment every TRACK_EVERY s
        if time >= self._next_track:
            self._next_track = time + self.TRACK_EVERY
            entities += self._segments(_ts(time))
        if entities:
            out.append(("/scene", fm.SceneUpdate(entities=entities)))
        return out

    def _segments(self, ts: fm.Timestamp) -> list[fm.SceneEntity]:
        colours = {"truth": _c(0.1, 0.8, 0.2), "ins": _c(1.0, 0.5, 0.0), "wp": _c(0.3, 0.5, 1.0, 0.8)}
        out = []
        k = self._segment
        self._segment += 1
        for name, pts in self._track.items():
            if len(pts) < 2:
                continue
            line = fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineStrip,
                pose=_pose(),
                thickness=0.05 if name != "wp" else 0.03,
                points=[_p(*p) for p in pts],
                color=colours[name],
            )
            out.append(fm.SceneEntity(timestamp=ts, frame_id="ned", id=f"track_{name}_{k}", lines=[line]))
            self._track[name] = pts[-1:]  # the next segment starts where this one ends
        return out

    def _bodies(self, ts: fm.Timestamp) -> list[fm.SceneEntity]:
        """Return every body of the scene, stamped ``ts`` (the shapes are made once)."""
        if self._shapes is None:
            self._shapes = self._make_shapes()
        ent = [
            fm.SceneEntity(timestamp=ts, frame_id=frame, id=name, **prims)
            for frame, name, prims in self._shapes
        ]
        ent.append(self._label(ts))
        if self._weight and self.has["mission"]:
            ent.append(
                fm.SceneEntity(timestamp=ts, frame_id="vehicle", id="weight", spheres=[self._weight_shape])
            )
        if self._site is not None:
            x, y = self._site
            bed = fm.CubePrimitive(
                pose=_pose(x, y, self.seafloor + 0.05),
                size=_v(400.0, 400.0, 0.1),
                color=_c(0.45, 0.38, 0.3, 1.0),
            )
            ent.append(fm.SceneEntity(timestamp=ts, frame_id="ned", id="seabed", cubes=[bed]))
        return ent

    def _make_shapes(self) -> list[tuple[str, str, dict[str, Any]]]:
        """Return the bodies that do not change: (frame, entity id, its primitives)."""
        hull = fm.CubePrimitive(
            pose=_pose(0.0, 0.0, 0.05), size=_v(1.6, 0.8, 0.5), color=_c(1.0, 0.8, 0.1, 0.9)
        )
        thr = [
            _cylinder(_pose(*pos, q=_z_to(d)), 0.12, 0.18, _c(0.2, 0.2, 0.2)) for pos, d in DEFAULT_GEOMETRY
        ]
        out: list[tuple[str, str, dict[str, Any]]] = [
            ("vehicle", "hull", {"cubes": [hull], "cylinders": thr})
        ]
        self._weight_shape = fm.SpherePrimitive(
            pose=_pose(0.0, 0.0, 0.6), size=_v(0.3, 0.3, 0.3), color=_c(0.4, 0.4, 0.45)
        )
        if self.has["arm"]:
            geo = self.geometry
            grey = _c(0.25, 0.35, 0.6)
            along_x = _z_to((1.0, 0.0, 0.0))  # a link lies along its frame's x axis
            up = _cylinder(_pose(geo.l1 / 2, q=along_x), 0.06, geo.l1, grey)
            fore = _cylinder(_pose(geo.l2 / 2, q=along_x), 0.05, geo.l2, grey)
            cup = _cylinder(_pose(), 0.06, 0.04, _c(0.1, 0.4, 0.9), top_scale=0.6)
            basket = fm.CubePrimitive(
                pose=_pose(*self.basket), size=_v(0.3, 0.3, 0.2), color=_c(0.6, 0.4, 0.2, 0.5)
            )
            out += [
                ("arm_upper", "arm_upper", {"cylinders": [up]}),
                ("arm_forearm", "arm_forearm", {"cylinders": [fore]}),
                ("cup", "cup", {"cylinders": [cup]}),
                ("starfish", "starfish", {"triangles": [_star()]}),
                ("vehicle", "basket", {"cubes": [basket]}),
            ]
        if self.has["camera"]:
            out.append(("camera", "camera_view", {"lines": self._view()}))
        return out

    def _label(self, ts: fm.Timestamp) -> fm.SceneEntity:
        """Label the hull with the mission phase (and failure)."""
        phase = Phase.NAMES.get(self._phase, "") if self._phase is not None else ""
        label = phase + (f" - FAILED: {FAILURES.get(self._failure, self._failure)}" if self._failure else "")
        text = fm.TextPrimitive(
            pose=_pose(0.0, 0.0, -1.0),
            billboard=True,
            font_size=14.0,
            scale_invariant=True,
            color=_c(1, 1, 1),
            text=label,
        )
        return fm.SceneEntity(timestamp=ts, frame_id="vehicle", id="label", texts=[text])

    def _view(self) -> list[fm.LinePrimitive]:
        d = 3.0  # m: drawn to the survey altitude
        hx = math.tan(self.hfov / 2) * d
        hy = hx * self.aspect
        corners = [(hx, hy, d), (hx, -hy, d), (-hx, -hy, d), (-hx, hy, d)]
        pts: list[fm.Point3] = []
        for c in corners:
            pts += [_p(0, 0, 0), _p(*c)]
        for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
            pts += [_p(*a), _p(*b)]
        frustum = fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineList,
            pose=_pose(),
            thickness=0.02,
            points=pts,
            color=_c(0.9, 0.9, 0.9, 0.8),
        )
        r = math.tan(self.light) * d
        ring = [_p(r * math.cos(a), r * math.sin(a), d) for a in np.linspace(0, 2 * math.pi, 25)]
        cone = fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            pose=_pose(),
            thickness=0.02,
            points=ring,
            color=_c(1.0, 1.0, 0.6, 0.7),
        )
        return [frustum, cone]

    def _images(self, time: float, ts: fm.Timestamp, g: Any) -> list[tuple[str, Any]]:
        if self.frames is None:
            return []
        folder, prefix, every = self.frames
        c = round((time - self.ex.start_time) / self._h_camera) - 1  # the frame of the step just done
        path = None
        for k in (c, c - 1):
            if k > self._last_frame and k % every == 0:
                cand = folder / f"{prefix}_{k:06d}.png"
                try:
                    if os.stat(cand).st_mtime >= self._wall0:
                        path, self._last_frame = cand, k
                        break
                except OSError:
                    continue
        if path is None:
            return []
        img = fm.CompressedImage(timestamp=ts, frame_id="camera", data=path.read_bytes(), format="png")
        out: list[tuple[str, Any]] = [("/camera/image", img)]
        if g("camera.detected") > 0.5:
            d = 2.0 * math.sqrt(max(g("camera.area_px"), 1.0) / math.pi)
            circle = fm.CircleAnnotation(
                timestamp=ts,
                position=fm.Point2(x=g("camera.pixel.u"), y=g("camera.pixel.v")),
                diameter=d,
                thickness=1.5,
                fill_color=_c(0, 0, 0, 0),
                outline_color=_c(0.1, 1.0, 0.2),
            )
            out.append(("/camera/annotations", fm.ImageAnnotations(circles=[circle])))
        else:
            out.append(("/camera/annotations", fm.ImageAnnotations()))
        return out


def _cylinder(
    pose: fm.Pose, diameter: float, length: float, color: fm.Color, top_scale: float = 1.0
) -> fm.CylinderPrimitive:
    """Return a cylinder along its z axis."""
    return fm.CylinderPrimitive(
        pose=pose, size=_v(diameter, diameter, length), bottom_scale=1.0, top_scale=top_scale, color=color
    )


def _star(radius: float = 0.1, inner: float = 0.035, arms: int = 5) -> fm.TriangleListPrimitive:
    """Return a flat five-armed star (the starfish), in its own frame, as triangles."""
    pts = []
    for k in range(arms):
        a0 = 2 * math.pi * k / arms
        a1 = a0 + math.pi / arms
        a_1 = a0 - math.pi / arms
        tip = _p(radius * math.cos(a0), radius * math.sin(a0), 0.0)
        left = _p(inner * math.cos(a_1), inner * math.sin(a_1), 0.0)
        right = _p(inner * math.cos(a1), inner * math.sin(a1), 0.0)
        pts += [_p(0, 0, 0), left, tip, _p(0, 0, 0), tip, right]
    return fm.TriangleListPrimitive(pose=_pose(), points=pts, color=_c(1.0, 0.45, 0.2))
