"""Camera: wall time per frame, rendering (pybullet TinyRenderer, the floor we build on),
image formation and detection, at the detector's resolution and around it; and the camera
FMU through cosim at 10 Hz. Target (issue 6): under 3 ms per frame.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from vehicle import timed  # noqa: E402

import cosim  # noqa: E402
from components.camera import Camera, CameraParams  # noqa: E402


def per_frame(width: int, height: int, tiled: bool = True, n: int = 100) -> tuple[float, float, float]:
    cam = Camera(CameraParams(width=width, height=height, tile_rendering=tiled), seed=1)
    try:
        pose = np.array([0.0, 0.0, cam.params.seafloor_depth - 2.35, 0.0, 0.0, 0.3])
        cam.set_target(np.array([0.4, 0.1, cam.params.seafloor_depth - 0.01]))
        image = cam.render(pose)
        t0 = time.perf_counter()
        for _ in range(n):
            image = cam.render(pose)
        t1 = time.perf_counter()
        for _ in range(n):
            cam.detect(image, 2.0, 0.0, 0.0)
        t2 = time.perf_counter()
        import pybullet as pb

        view = pb.computeViewMatrix([0, 0, 5998.0], [0, 0, 5999.0], [1, 0, 0])
        t3 = time.perf_counter()
        for _ in range(n):
            pb.getCameraImage(
                width,
                height,
                view,
                cam._proj,
                renderer=pb.ER_TINY_RENDERER,
                flags=pb.ER_NO_SEGMENTATION_MASK,
                physicsClientId=cam.cid,
            )
        t4 = time.perf_counter()
        return (t1 - t0) / n * 1e3, (t2 - t1) / n * 1e3, (t4 - t3) / n * 1e3
    finally:
        cam.close()


def main() -> None:
    print("camera, wall ms per frame (starfish in view at 2 m)")
    print("  size       TinyRenderer   render+form   detect    total   vs full-frame TinyRenderer")
    for w, h in ((64, 48), (128, 96), (160, 120)):
        for tiled in (False, True):
            render, detect, raw = per_frame(w, h, tiled)
            total = render + detect
            mode = "tiled" if tiled else "full frame"
            tag = " (default)" if tiled and (w, h) == (128, 96) else ""
            print(
                f"  {w:3d} x {h:3d}  {raw:8.3f}   {mode:>11} {render:7.3f} {detect:8.3f} {total:8.3f}"
                f"   {total / raw:5.2f}x{tag}"
            )
    system = cosim.load(REPO / "build" / "fmus" / "camera.fmu")
    stop = 30.0
    params = {"camera.eta.z": 6000.0 - 2.35, "camera.target.x": 0.4, "camera.altitude": 2.0}
    ms = timed(system, stop, 0.1, params=params) / (stop * 10) * 1e3
    print(f"  camera FMU through cosim, 128 x 96: {ms:.3f} ms per frame")
    print("Target (issue 6): under 3 ms per frame at the detector's resolution.")


if __name__ == "__main__":
    main()
