"""The down-looking camera and its starfish detector.

A pybullet TinyRenderer view of the seabed and the starfish, lit by the vehicle's spot
light through attenuating, backscattering water.

Rendering gives the scene's albedo (flat ambient lighting) and the depth buffer; the
underwater image is then formed per pixel (Jaffe-McGlamery style, single scattering,
light co-located with the camera):

    signal_k   = albedo_k * cone(alpha) * cos(alpha) * (R_ref / R)^2 * exp(-2 c_k R)
    backscat_k = beta_k * cone(alpha) * (1 - exp(-2 c_k R))
    sensor_k   = wb_k * (signal_k + backscat_k) + noise
    pixel_k    = gain * sensor_k   (8 bits)

with R the range along the pixel's ray, alpha its angle off the optical axis (the light's
axis too), c_k the Beer-Lambert attenuation per channel (red is absorbed fastest),
cone(alpha) the spot light's soft-edged cone, and wb_k = exp(2 c_k R_ref) the white
balance a pilot sets at the working range. Noise is read noise plus shot noise, from a
seeded generator; auto exposure then brings the frame's 90th percentile to
``exposure_target`` within ``min_gain`` to ``max_gain`` (a far seabed cannot be
brightened without limit), and the result is quantized to 8 bits. The incidence on the
surface is taken as cos(alpha) (camera axis roughly normal to the seabed).

Detection is colour segmentation against the frame itself: pixels whose red chromaticity
r / (r + g + b) exceeds the frame's median by a margin and that are lit, labelled into
connected blobs (scipy.ndimage); the largest blob of at least ``min_area_px`` is the
starfish. Its centroid's ray, levelled with the vehicle's roll and pitch, meets the
seabed at the DVL altitude (less the camera's height on the vehicle): that is the
position in the vehicle frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ._pybullet import pb
from .frames import rotation

__all__ = ["CameraParams", "Camera", "Detection", "FramePart"]


def _sum3(rgb: NDArray[np.float32]) -> NDArray[np.float32]:
    """Return the sum over the last axis of three, (r + g) + b: ``rgb.sum(axis=2)``'s order, its bits."""
    total = rgb[..., 0] + rgb[..., 1]
    total += rgb[..., 2]
    return total


def _median(x: NDArray[np.float32]) -> float:
    """Return ``float(np.median(x))`` from one partition (the mean of the middle two, in x's type)."""
    flat = x.ravel()
    k = flat.size // 2
    if flat.size % 2:
        return float(np.partition(flat, k)[k])
    part = np.partition(flat, (k - 1, k))
    return float((part[k - 1] + part[k]) / flat.dtype.type(2))


#: the exposure meter's pixels: every fourth row and column of the frame
_METER = (slice(None, None, 4), slice(None, None, 4))


@dataclass(frozen=True)
class CameraParams:
    """Camera, light, water and detector (PHYSICS.md: HFOV ~55 deg, c ~0.2-0.5 /m)."""

    width: int = 128
    height: int = 96
    hfov_deg: float = 55.0
    mount: tuple[float, float, float] = (0.30, 0.0, 0.35)  # body frame, under the hull
    near: float = 0.05
    far: float = 30.0
    light_half_angle_deg: float = 30.0
    light_edge_deg: float = 8.0
    attenuation: tuple[float, float, float] = (0.45, 0.12, 0.09)  # c for R, G, B (1/m)
    backscatter: tuple[float, float, float] = (0.01, 0.04, 0.06)  # beta for R, G, B
    reference_range: float = 2.0
    read_noise: float = 0.01  # standard deviation, a fraction of full scale
    exposure_target: float = 0.7  # auto exposure: the frame's 90th percentile, of full scale
    min_gain: float = 1e-3  # exposure spans 1/10000 s to 1/10 s
    max_gain: float = 4.0
    shot_noise: float = 0.02
    seabed_rgb: tuple[float, float, float] = (0.45, 0.40, 0.33)
    target_rgb: tuple[float, float, float] = (0.95, 0.45, 0.12)
    target_radius: float = 0.10
    target_thickness: float = 0.02
    seafloor_depth: float = 6000.0
    chroma_margin: float = 0.10
    min_signal: float = 0.12  # mean over the channels, of full scale, for a pixel to count as lit
    min_area_px: int = 6
    tile_rendering: bool = True  # TinyRenderer draws only where the starfish can be

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        return (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)


@dataclass
class FramePart:
    """The part of a frame the detector needs: the starfish's tile and the exposure meter's pixels.

    ``tile`` is at full resolution with its top-left pixel at ``origin`` (row, column) of
    the frame; ``meter`` holds every fourth row and column of the frame (8-bit RGB both).
    """

    tile: NDArray[np.uint8]
    origin: tuple[int, int]
    meter: NDArray[np.uint8]


@dataclass
class Detection:
    """What the detector reports for one frame."""

    detected: bool = False
    position: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))  # vehicle frame
    pixel: tuple[float, float] = (0.0, 0.0)  # centroid (u right, v down)
    confidence: float = 0.0
    area_px: int = 0


class Camera:
    """One camera's own pybullet scene (DIRECT client): the seabed and the starfish."""

    def __init__(self, params: CameraParams | None = None, seed: int = 0) -> None:
        self.params = p = params or CameraParams()
        self.rng = np.random.default_rng(seed)
        self.cid = pb.connect(pb.DIRECT)
        c = self.cid
        bed = pb.createVisualShape(
            pb.GEOM_BOX, halfExtents=[200, 200, 0.5], rgbaColor=[*p.seabed_rgb, 1], physicsClientId=c
        )
        self.seabed = pb.createMultiBody(
            0, -1, bed, basePosition=[0.0, 0.0, self._bed_depth()], physicsClientId=c
        )
        self._bed_centre = np.zeros(2)
        self.target = self._starfish()
        self.set_target(np.array([0.0, 0.0, p.seafloor_depth - p.target_thickness / 2]))
        w, h, f = p.width, p.height, p.focal_px
        vfov = 2 * math.degrees(math.atan((h / 2) / f))
        self._proj = pb.computeProjectionMatrixFOV(vfov, w / h, p.near, p.far)
        # per-pixel geometry: the ray (x right, y down, z along the axis) and its angle
        u = np.arange(w) + 0.5 - w / 2
        v = np.arange(h) + 0.5 - h / 2
        uu, vv = np.meshgrid(u / f, v / f)
        self._ray_len = np.sqrt(1 + uu**2 + vv**2)
        cos_a = 1 / self._ray_len
        alpha = np.degrees(np.arccos(cos_a))
        edge = np.clip((p.light_half_angle_deg + p.light_edge_deg / 2 - alpha) / p.light_edge_deg, 0, 1)
        cone = edge * edge * (3 - 2 * edge)  # smoothstep across the cone's edge
        f32 = np.float32
        self._ray_len = self._ray_len.astype(f32)
        c_k = np.array(p.attenuation)
        self._minus_2c = (-2 * c_k).astype(f32)
        self._incidence = (cone * cos_a * p.reference_range**2)[..., None].astype(f32)
        self._beta_cone = (cone[..., None] * np.array(p.backscatter)).astype(f32)
        self._wb = np.exp(2 * c_k * p.reference_range).astype(f32)
        n = (h // 4 + (h % 4 > 0)) * (w // 4 + (w % 4 > 0))
        self._p90 = max(1, round(0.1 * n))
        self.gain = 1.0
        self.in_view = False
        self.image = np.zeros((h, w, 3), dtype=np.uint8)
        self._rays_body = np.stack([-vv, uu, np.ones_like(uu)], axis=-1).astype(np.float32)
        # TinyRenderer's colour of the seabed: the 8-bit value of its rgba
        self._seabed_albedo = (np.floor(np.array(p.seabed_rgb) * 255) / 255).astype(np.float32)
        # the meter's pixels of the per-pixel geometry, contiguous (read every frame; the
        # same numbers, so the same bits, without the strided reads)
        self._meter = {
            "rays": np.ascontiguousarray(self._rays_body[_METER]),
            "ray_len": np.ascontiguousarray(self._ray_len[_METER]),
            "incidence": np.ascontiguousarray(self._incidence[_METER]),
            "beta_cone": np.ascontiguousarray(self._beta_cone[_METER]),
        }
        self._meter["albedo"] = np.broadcast_to(self._seabed_albedo, self._meter["rays"].shape).copy()

    #: how far below its place the seabed's box waits while TinyRenderer draws the starfish alone
    PARKED = 1e7

    def _bed_depth(self, parked: bool | None = None) -> float:
        """Return the depth of the seabed box's centre: at the seabed, or parked out of every view.

        With tile rendering TinyRenderer draws the starfish alone (the box parked), over the
        closed-form seabed: rasterizing the 400 m box cost about four times a tile's starfish
        (1.7 ms against 0.4 ms for a 68 x 68 tile). ``parked``: None for the camera's mode.
        """
        p = self.params
        if parked is None:
            parked = p.tile_rendering
        return p.seafloor_depth + 0.5 + (self.PARKED if parked else 0.0)

    def _starfish(self) -> int:
        """Build a five-armed starfish: a central disc and five arms, flat on its face."""
        p, c = self.params, self.cid
        r = p.target_radius
        frames, orns = [[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0, 1.0]]
        for k in range(5):
            a = 2 * math.pi * k / 5
            frames.append([0.5 * r * math.cos(a), 0.5 * r * math.sin(a), 0.0])
            orns.append(list(pb.getQuaternionFromEuler([0, 0, a])))
        shape = pb.createVisualShapeArray(
            [pb.GEOM_CYLINDER] + [pb.GEOM_BOX] * 5,
            radii=[0.3 * r] + [0.0] * 5,
            lengths=[p.target_thickness] + [0.0] * 5,
            halfExtents=[[0, 0, 0]] + [[0.5 * r, 0.16 * r, p.target_thickness / 2]] * 5,
            rgbaColors=[[*p.target_rgb, 1]] * 6,
            visualFramePositions=frames,
            visualFrameOrientations=orns,
            physicsClientId=c,
        )
        return pb.createMultiBody(0, -1, shape, physicsClientId=c)

    # -- its state: what changes while it runs (a checkpoint; a change of its optics) ------

    #: what changes while the camera runs; the rest follows from its parameters
    DYNAMIC = ("rng", "gain", "in_view", "image", "_tile", "_bed_centre")

    def __getstate__(self) -> dict[str, Any]:
        """Return the camera's state: its parameters, what changes, and where its bodies are."""
        state = {k: getattr(self, k) for k in self.DYNAMIC if hasattr(self, k)}
        state["params"] = self.params
        state["target_pose"] = pb.getBasePositionAndOrientation(self.target, physicsClientId=self.cid)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Build the scene again from the parameters, then put back what had changed."""
        Camera.__init__(self, state["params"])
        self._load(state)

    def _load(self, state: dict[str, Any]) -> None:
        for k in self.DYNAMIC:
            if k in state:
                setattr(self, k, state[k])
        pos, orn = state["target_pose"]
        pb.resetBasePositionAndOrientation(self.target, list(pos), list(orn), physicsClientId=self.cid)
        bed = [*map(float, self._bed_centre), self._bed_depth()]
        pb.resetBasePositionAndOrientation(self.seabed, bed, [0, 0, 0, 1], physicsClientId=self.cid)

    def with_params(self, params: CameraParams) -> Camera:
        """Return this camera with other optics (light, water), going on from its state; close this one."""
        state = self.__getstate__()
        state["params"] = params
        new = Camera.__new__(Camera)
        new.__setstate__(state)
        self.close()
        return new

    def close(self) -> None:
        """Disconnect the renderer's client."""
        if self.cid >= 0:
            try:
                pb.disconnect(self.cid)
            finally:
                self.cid = -1

    def set_target(self, position: NDArray[np.float64], yaw: float = 0.0) -> None:
        """Put the starfish (its centre, world NED) where the arm or the scenario says."""
        q = pb.getQuaternionFromEuler([0, 0, yaw])
        pb.resetBasePositionAndOrientation(
            self.target, list(map(float, position)), q, physicsClientId=self.cid
        )
        if np.max(np.abs(position[:2] - self._bed_centre)) > 100.0:
            # the seabed's 400 m square follows the starfish (the vehicle may land km away)
            self._bed_centre = np.array(position[:2], dtype=float)
            bed = [*map(float, self._bed_centre), self._bed_depth()]
            pb.resetBasePositionAndOrientation(self.seabed, bed, [0, 0, 0, 1], physicsClientId=self.cid)

    def sees_seabed(self, pose: NDArray[np.float64]) -> bool:
        """Whether any of the scene (seabed, starfish) can lie within the far plane.

        The seabed is the nearest geometry (the starfish lies on it or is held above it by
        the arm, never further than the seabed), so beyond ``far`` from it the frame holds
        nothing but backscatter and noise, and the detector cannot fire: the camera FMU
        then skips rendering (its quiescent mode, as during the descent).
        """
        # the camera's depth: the vehicle's plus the mount's down component, R[2, :] @ mount
        phi, theta = float(pose[3]), float(pose[4])
        mx, my, mz = self.params.mount
        ct = math.cos(theta)
        z = float(pose[2]) - math.sin(theta) * mx + ct * math.sin(phi) * my + ct * math.cos(phi) * mz
        return bool(self.params.seafloor_depth - z <= self.params.far)

    def camera_pose(self, pose: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position of the camera and the body-to-world rotation, from the vehicle pose."""
        r = rotation(*pose[3:6])
        return np.asarray(pose[:3]) + r @ np.array(self.params.mount), r

    def _view(
        self, pose: NDArray[np.float64]
    ) -> tuple[list[float], NDArray[np.float64], NDArray[np.float64]]:
        eye, r = self.camera_pose(pose)
        axis, up = r[:, 2], r[:, 0]  # looking along body z (down), image top towards body x
        return pb.computeViewMatrix(eye.tolist(), (eye + axis).tolist(), up.tolist()), eye, r

    def _tiny(self, width: int, height: int, view: list[float], proj: list[float]) -> tuple[NDArray, NDArray]:
        """Albedo (flat ambient light) and distance along the axis, from TinyRenderer."""
        albedo, z, _ = self._tiny_drawn(width, height, view, proj, mask=False)
        return albedo, z

    def _tiny_drawn(
        self, width: int, height: int, view: list[float], proj: list[float], mask: bool = True
    ) -> tuple[NDArray, NDArray, NDArray[np.bool_] | None]:
        """Albedo and distance from TinyRenderer, and (``mask``) where it drew a body (its segmentation)."""
        p = self.params
        _, _, rgba, depth, seg = pb.getCameraImage(
            width,
            height,
            view,
            proj,
            renderer=pb.ER_TINY_RENDERER,
            lightAmbientCoeff=1.0,
            lightDiffuseCoeff=0.0,
            lightSpecularCoeff=0.0,
            shadow=0,
            flags=0 if mask else pb.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.cid,
        )
        f32 = np.float32
        albedo = np.asarray(rgba).reshape(height, width, 4)[..., :3].astype(f32) * f32(1 / 255)
        d = np.asarray(depth, dtype=f32).reshape(height, width)
        drawn = np.asarray(seg).reshape(height, width) >= 0 if mask else None
        return albedo, f32(p.far * p.near) / (f32(p.far) - f32(p.far - p.near) * d), drawn

    def render_albedo(self, pose: NDArray[np.float64]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Render the whole frame with TinyRenderer, the seabed's box too: albedo (H, W, 3), distance."""
        p = self.params
        view, _, _ = self._view(pose)
        if not p.tile_rendering:
            return self._tiny(p.width, p.height, view, self._proj)
        bed = [*map(float, self._bed_centre)]
        pb.resetBasePositionAndOrientation(self.seabed, [*bed, self._bed_depth(False)], [0, 0, 0, 1],
                                           physicsClientId=self.cid)  # fmt: skip
        try:
            return self._tiny(p.width, p.height, view, self._proj)
        finally:
            pb.resetBasePositionAndOrientation(self.seabed, [*bed, self._bed_depth()], [0, 0, 0, 1],
                                               physicsClientId=self.cid)  # fmt: skip

    def _over_seabed(
        self,
        width: int,
        height: int,
        view: list[float],
        proj: list[float],
        eye: NDArray[np.float64],
        down_row: NDArray[np.float32],
        sl: tuple[slice, slice],
    ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Return the starfish as TinyRenderer draws it (the box parked) over the seabed of ``sl``."""
        albedo, z, drawn = self._tiny_drawn(width, height, view, proj)
        assert drawn is not None
        bed_albedo, bed_z = self._seabed(eye, down_row, sl)
        bed_albedo[drawn] = albedo[drawn]
        bed_z[drawn] = z[drawn]
        return bed_albedo, bed_z

    def _render_near(self, pose: NDArray[np.float64]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Render the whole frame, the starfish across the near plane: TinyRenderer's over the seabed."""
        p = self.params
        view, eye, r = self._view(pose)
        full = (slice(None), slice(None))
        return self._over_seabed(p.width, p.height, view, self._proj, eye, r[2, :].astype(np.float32), full)

    def _seabed(
        self, eye: NDArray[np.float64], down_row: NDArray[np.float32], sl: tuple[slice, slice]
    ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Return the bare seabed on the pixels ``sl``: albedo and distance along the axis, in closed form.

        A ray meets the plane z = seafloor_depth; a ray that does not within the far plane
        sees nothing (black).
        """
        p = self.params
        meter = self._meter if sl is _METER else None
        rays = meter["rays"] if meter is not None else self._rays_body[sl]
        down = rays @ down_row  # world-down component of each ray
        # (where down <= 1e-6 the quotient is not used: its divisor only kept away from 0)
        reach = (p.seafloor_depth - eye[2]) / np.maximum(down, 1e-6)
        z = np.where(down > 1e-6, reach, p.far).astype(np.float32)
        np.minimum(z, np.float32(p.far), out=z)
        if meter is not None:
            albedo = meter["albedo"].copy()
        else:
            albedo = np.empty((*z.shape, 3), dtype=np.float32)
            albedo[...] = self._seabed_albedo
        albedo[z >= p.far] = 0.0
        return albedo, z

    def _starfish_tile(
        self, view: list[float], eye: NDArray[np.float64], r: NDArray[np.float64]
    ) -> tuple[int, int, int, int] | str | None:
        """Return where the starfish can be in the frame.

        Its tile (v0, v1, u0, u1), None (out of the frame), or ``"near"`` (it crosses the
        near plane: the whole frame is rendered).
        """
        p = self.params
        centre = np.array(pb.getBasePositionAndOrientation(self.target, physicsClientId=self.cid)[0])
        rel = r.T @ (centre - eye)  # body frame: x forward, y starboard, z along the axis
        depth_c = rel[2]
        radius = 1.1 * p.target_radius + p.target_thickness
        if depth_c - radius <= p.near:
            return None if depth_c + radius <= p.near else "near"  # behind the camera, or too close
        f = p.focal_px
        u = f * rel[1] / depth_c + p.width / 2
        v = -f * rel[0] / depth_c + p.height / 2
        rad = f * radius / (depth_c - radius) + 2
        u0, u1 = max(0, int(u - rad)), min(p.width, int(u + rad) + 1)
        v0, v1 = max(0, int(v - rad)), min(p.height, int(v + rad) + 1)
        if u0 >= u1 or v0 >= v1:
            return None
        return (v0, v1, u0, u1)

    def _tile_albedo(
        self,
        view: list[float],
        tile: tuple[int, int, int, int],
        eye: NDArray[np.float64],
        down_row: NDArray[np.float32],
    ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Return the tile's albedo and distance: TinyRenderer's starfish over the closed-form seabed."""
        v0, v1, u0, u1 = tile
        sl = (slice(v0, v1), slice(u0, u1))
        return self._over_seabed(u1 - u0, v1 - v0, view, self._tile_proj(tile), eye, down_row, sl)

    def _tile_proj(self, tile: tuple[int, int, int, int]) -> list[float]:
        """Return the projection of the tile: an off-axis frustum of this camera."""
        p = self.params
        v0, v1, u0, u1 = tile
        f, n, fa = p.focal_px, p.near, p.far
        left, right = (u0 - p.width / 2) / f * n, (u1 - p.width / 2) / f * n
        top, bottom = (p.height / 2 - v0) / f * n, (p.height / 2 - v1) / f * n
        proj = [
            2 * n / (right - left),
            0,
            0,
            0,
            0,
            2 * n / (top - bottom),
            0,
            0,
            (right + left) / (right - left),
            (top + bottom) / (top - bottom),
            -(fa + n) / (fa - n),
            -1,
            0,
            0,
            -2 * fa * n / (fa - n),
            0,
        ]
        return proj

    def _render_tiled(self, pose: NDArray[np.float64]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """Render the same frame, TinyRenderer drawing only the starfish, on the tile it can cover.

        The seabed is flat and uniform, its albedo and distance exact in closed form (the ray
        meets the plane z = seafloor_depth); the starfish comes from TinyRenderer through an
        off-axis frustum of the same camera, drawn over it. ``in_view`` tells afterwards
        whether the starfish's tile was in the frame.
        """
        p = self.params
        view, eye, r = self._view(pose)
        full = (slice(None), slice(None))
        down_row = r[2, :].astype(np.float32)
        albedo, z = self._seabed(eye, down_row, full)
        tile = self._starfish_tile(view, eye, r)
        self.in_view = tile is not None
        self._tile = (0, p.height, 0, p.width)
        if tile == "near":
            return self._render_near(pose)
        if tile is None or isinstance(tile, str):
            return albedo, z
        self._tile = tile
        v0, v1, u0, u1 = tile
        albedo[v0:v1, u0:u1], z[v0:v1, u0:u1] = self._tile_albedo(view, tile, eye, down_row)
        return albedo, z

    def _render_part(self, pose: NDArray[np.float64]) -> FramePart | None:
        """Form only what the detector and the exposure meter read (no frame is saved).

        The meter's pixels (every fourth row and column) set the gain; if the starfish is in
        view, its tile (2 px more each side, the detector's filter support) is formed at full
        resolution. None: the frame is bare seabed, in which the detector finds nothing. The
        pixels are those of the whole frame (:meth:`_render_tiled`), formed where read.
        """
        p = self.params
        view, eye, r = self._view(pose)
        tile = self._starfish_tile(view, eye, r)
        meter = _METER
        down_row = r[2, :].astype(np.float32)
        if tile == "near":  # the starfish across the near plane: the whole frame, as rendered
            albedo, z = self._render_near(pose)
            self.in_view, self._tile = True, (0, p.height, 0, p.width)
            metered = self._sensor(albedo[meter], z[meter], meter)
            v0, v1, u0, u1 = self._tile
            sl = (slice(0, p.height), slice(0, p.width))
            a, zz = albedo, z
        else:
            m_albedo, m_z = self._seabed(eye, down_row, meter)
            self.in_view = isinstance(tile, tuple)
            if isinstance(tile, tuple):  # the starfish over the seabed of its tile and 2 px around
                self._tile = tile
                v0, v1, u0, u1 = tile
                w0, w1, x0, x1 = max(0, v0 - 2), min(p.height, v1 + 2), max(0, u0 - 2), min(p.width, u1 + 2)
                sl = (slice(w0, w1), slice(x0, x1))
                a, zz = self._seabed(eye, down_row, sl)
                t_albedo, t_z, drawn = self._tiny_drawn(u1 - u0, v1 - v0, view, self._tile_proj(tile))
                assert drawn is not None
                inner = (slice(v0 - w0, v1 - w0), slice(u0 - x0, u1 - x0))
                a_in, z_in = a[inner], zz[inner]
                a_in[drawn], z_in[drawn] = t_albedo[drawn], t_z[drawn]
                # the tile's pixels among the meter's
                rows, cols = slice(-(-v0 // 4), -(-v1 // 4)), slice(-(-u0 // 4), -(-u1 // 4))
                m_albedo[rows, cols] = a_in[(-v0) % 4 :: 4, (-u0) % 4 :: 4]
                m_z[rows, cols] = z_in[(-v0) % 4 :: 4, (-u0) % 4 :: 4]
            metered = self._sensor(m_albedo, m_z, meter)
        self._expose(metered)
        if not self.in_view:
            return None
        origin = (sl[0].start or 0, sl[1].start or 0)
        return FramePart(self._quantize(self._sensor(a, zz, sl)), origin, self._quantize(metered))

    def _sensor(
        self, albedo: NDArray[np.float32], z: NDArray[np.float32], sl: tuple[slice, slice]
    ) -> NDArray[np.float32]:
        """Return the noisy, white-balanced sensor signal of the pixels ``sl`` of the frame."""
        p, f32 = self.params, np.float32
        if sl is _METER:
            m = self._meter
            ray_len, incidence, beta_cone = m["ray_len"], m["incidence"], m["beta_cone"]
        else:
            ray_len, incidence, beta_cone = self._ray_len[sl], self._incidence[sl], self._beta_cone[sl]
        rng = (z * ray_len)[..., None]
        ext = np.exp(self._minus_2c * rng)
        # sensor units: the white-balanced signal and backscatter, noise added there
        sensor = albedo * (incidence / (rng * rng)) * ext + beta_cone * (1 - ext)
        sensor *= self._wb
        sigma = np.sqrt(f32(p.read_noise**2) + f32(p.shot_noise**2) * sensor)
        sensor += sigma * self.rng.standard_normal(sensor.shape, dtype=f32)
        return sensor

    def _expose(self, metered: NDArray[np.float32]) -> None:
        """Auto exposure: bring the metered pixels' 90th percentile to mid-scale, within the gain range."""
        p = self.params
        level = float(np.partition(metered.ravel(), -self._p90)[-self._p90])
        self.gain = min(p.max_gain, max(p.min_gain, p.exposure_target / max(level, 1e-6)))

    def render(self, pose: NDArray[np.float64], need_image: bool = True) -> NDArray[np.uint8] | None:
        """Render the noisy 8-bit RGB image seen from the vehicle pose (x, y, z, phi, theta, psi).

        With ``need_image`` false and the starfish out of the frame (the frame is then the
        bare seabed, in which the detector finds nothing), only the pixels the exposure
        meter reads (every fourth row and column) are formed: the gain follows as for the
        full frame, the image is not made and None is returned.
        """
        p = self.params
        if not need_image and p.tile_rendering:
            return self._render_part(pose)
        albedo, z = self.render_albedo(pose) if not p.tile_rendering else self._render_tiled(pose)
        full = (slice(None), slice(None))
        sensor = self._sensor(albedo, z, full)
        self._expose(sensor[::4, ::4])
        self.image = self._quantize(sensor)
        return self.image

    def _quantize(self, sensor: NDArray[np.float32]) -> NDArray[np.uint8]:
        """Apply the gain and quantize to 8 bits."""
        f32 = np.float32
        sensor = sensor * f32(self.gain * 255)
        np.maximum(sensor, f32(0), out=sensor)
        np.minimum(sensor, f32(255), out=sensor)
        sensor += f32(0.5)
        return sensor.astype(np.uint8)

    def detect(
        self, image: NDArray[np.uint8] | FramePart | None, altitude: float, roll: float, pitch: float
    ) -> Detection:
        """Find the starfish in ``image``; place it with the altitude and the attitude.

        ``altitude`` is the vehicle origin's height above the seabed (the DVL's), ``roll``
        and ``pitch`` the vehicle's (estimated) attitude. No image (a bare-seabed frame
        :meth:`render` did not form) is no detection; a :class:`FramePart` is searched in
        its tile, against the background of its meter pixels.
        """
        p = self.params
        if image is None:
            return Detection()
        v_off = u_off = 0
        part = isinstance(image, FramePart)
        if isinstance(image, FramePart):
            v_off, u_off = image.origin
            meter = image.meter.astype(np.float32) * np.float32(1 / 255)
            background = _median(meter[..., 0] / np.maximum(_sum3(meter), 1e-6))
            image = image.tile
        img = image.astype(np.float32) * np.float32(1 / 255)
        total = _sum3(img)
        # red chromaticity, averaged over 3 x 3 pixels against single-pixel noise
        chroma = ndimage.uniform_filter(img[..., 0] / np.maximum(total, 1e-6), 3, mode="nearest")
        if not part:
            background = _median(chroma[::4, ::4])
        mask = (chroma > background + p.chroma_margin) & (total > 3 * p.min_signal)
        labels, n = ndimage.label(mask)
        if n == 0:
            return Detection()
        areas = np.bincount(labels.ravel())[1:]
        best = int(np.argmax(areas)) + 1
        area = int(areas[best - 1])
        if area < p.min_area_px:
            return Detection()
        blob = labels == best
        vs, us = np.nonzero(blob)
        v_lo, v_hi = int(vs.min()) + v_off, int(vs.max()) + v_off
        u_lo, u_hi = int(us.min()) + u_off, int(us.max()) + u_off
        if v_lo == 0 or u_lo == 0 or v_hi == p.height - 1 or u_hi == p.width - 1:
            return Detection()  # cut by the frame's edge: its centroid would be biased
        # the mean of whole numbers: their sum is exact, so this is numpy's mean
        u, v = (int(us.sum()) + area * u_off) / area + 0.5, (int(vs.sum()) + area * v_off) / area + 0.5
        f = p.focal_px
        ray_cam = np.array([(u - p.width / 2) / f, (v - p.height / 2) / f, 1.0])  # right, down, axis
        ray_body = np.array([-ray_cam[1], ray_cam[0], 1.0])  # image up is forward, right is starboard
        r_level = rotation(roll, pitch, 0.0)
        level = r_level @ ray_body
        # the camera's height above the starfish centre, from the vehicle origin's altitude
        height = altitude - float(r_level[2] @ np.array(p.mount)) - p.target_thickness / 2
        position = (
            np.array(p.mount) + ray_body * (height / level[2]) if level[2] > 1e-6 and height > 0 else None
        )
        if position is None:
            return Detection()
        expected = math.pi * (0.8 * p.target_radius * f / max(height, 1e-3)) ** 2  # the star fills ~64 %
        contrast = float(chroma[blob].mean() - background)
        confidence = min(1.0, area / expected) * min(1.0, contrast / (2 * p.chroma_margin))
        return Detection(True, position, (u, v), confidence, area)

    def save_png(self, path: str | Path) -> None:
        """Write the last image as a PNG (Pillow)."""
        from PIL import Image

        Image.fromarray(self.image).save(path)
