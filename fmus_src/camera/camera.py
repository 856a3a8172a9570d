"""Camera FMU: the down-looking view rendered with pybullet's TinyRenderer, the spot light,
water attenuation, backscatter and noise, and the starfish detector."""

import math
from pathlib import Path

import numpy as np

from components.camera import Camera, CameraParams
from fmus_src.common.runtime import ComponentFmu, Var

_P = CameraParams()
_ETA = (("x", "m"), ("y", "m"), ("z", "m"), ("phi", "rad"), ("theta", "rad"), ("psi", "rad"))


_ETA_NAMES = tuple(f"eta.{n}" for n, _ in _ETA)


class CameraFmu(ComponentFmu):
    """True vehicle pose, starfish position, altitude and attitude in; the detection out.

    The starfish pose is an input so the rendered starfish follows the arm once grasped.
    The detector places the starfish with the DVL altitude and the estimated roll and
    pitch, as the vehicle would. ``save_frames`` writes every ``save_every``-th frame as a
    PNG into ``frame_dir``; ``record_images`` every frame (for the recording's camera view).
    """

    STEP_SIZE = 0.1
    VARIABLES = (
        *(Var(f"eta.{n}", "input", start=0.0, unit=u, description="true vehicle pose, NED") for n, u in _ETA),
        *(
            Var(f"target.{a}", "input", start=s, unit="m", description="starfish centre, world NED")
            for a, s in zip("xyz", (0.0, 0.0, _P.seafloor_depth - _P.target_thickness / 2), strict=True)
        ),
        Var("target_yaw", "input", start=0.0, unit="rad"),
        Var("altitude", "input", start=2.35, unit="m", description="DVL altitude of the vehicle origin"),
        Var(
            "c",
            "input",
            start=1500.0,
            unit="m/s",
            description="sound speed (the sound-velocity sensor): corrects the DVL's altitude",
        ),
        Var(
            "dvl_sound_speed_assumed",
            "parameter",
            start=1500.0,
            unit="m/s",
            min=1000.0,
            description="the sound speed the DVL's altitude is computed with",
        ),
        Var("phi_hat", "input", start=0.0, unit="rad", description="estimated roll"),
        Var("theta_hat", "input", start=0.0, unit="rad", description="estimated pitch"),
        Var("detected", "output", type="Boolean", start=False),
        *(
            Var(
                f"target_body.{a}",
                "output",
                start=0.0,
                unit="m",
                description="detected starfish, vehicle frame",
            )
            for a in "xyz"
        ),
        Var("pixel.u", "output", start=0.0, unit="px", description="centroid column (right)"),
        Var("pixel.v", "output", start=0.0, unit="px", description="centroid row (down)"),
        Var("confidence", "output", start=0.0, unit="1", min=0.0, max=1.0),
        Var("area_px", "output", type="Integer", start=0),
        Var("gain", "output", start=1.0, unit="1", description="auto exposure gain"),
        Var("width", "parameter", type="Integer", start=_P.width, min=8),
        Var("height", "parameter", type="Integer", start=_P.height, min=8),
        Var("hfov", "parameter", start=_P.hfov_deg, unit="deg", min=1.0, max=170.0),
        *(
            Var(f"mount.{a}", "parameter", start=m, unit="m", description="camera, vehicle frame")
            for a, m in zip("xyz", _P.mount, strict=True)
        ),
        Var(
            "light_half_angle",
            "parameter",
            start=_P.light_half_angle_deg,
            unit="deg",
            min=1.0,
            max=89.0,
            variability="tunable",
        ),
        *(
            Var(
                f"c.{k}",
                "parameter",
                start=c,
                unit="1/m",
                min=0.0,
                variability="tunable",
                description="Beer-Lambert attenuation",
            )
            for k, c in zip("rgb", _P.attenuation, strict=True)
        ),
        Var(
            "read_noise",
            "parameter",
            start=_P.read_noise,
            unit="1",
            min=0.0,
            description="the sensor's read noise: standard deviation, a fraction of full scale",
        ),
        Var(
            "seafloor_depth",
            "input",
            start=_P.seafloor_depth,
            unit="m",
            min=0.0,
            description="the seabed's depth (the ocean's), read at initialization",
        ),
        Var(
            "seed",
            "parameter",
            type="Integer",
            start=0,
            variability="tunable",
            description="seed of the noise (set while stepping: new noise from here on)",
        ),
        Var(
            "record_images",
            "parameter",
            type="Boolean",
            start=False,
            description="save every frame into frame_dir (for the recording: cosim run --images)",
        ),
        Var("save_frames", "parameter", type="Boolean", start=False),
        Var("save_every", "parameter", type="Integer", start=10, min=1),
        Var("frame_dir", "parameter", type="String", start="frames"),
    )

    RESOURCES = ("camera",)

    def initialize(self):
        v = self.v
        old = getattr(self, "camera", None)
        if old is not None:  # initialize is idempotent: a fresh scene from the latest parameters
            old.close()
        self.camera = Camera(self._params(), seed=int(v["seed"]))
        self.frame = 0

    def retune(self, names):
        # the lamp and the water may change while stepping (a branch of a study)
        if names & {"light_half_angle", "c.r", "c.g", "c.b"}:
            self.camera = self.camera.with_params(self._params())
        super().retune(names)

    def slept(self, steps):
        self.frame += steps  # each skipped step was a frame with nothing in view

    def generators(self):
        return [self.camera.rng]

    def _params(self):
        v = self.v
        return CameraParams(
            width=int(v["width"]),
            height=int(v["height"]),
            hfov_deg=v["hfov"],
            mount=tuple(v[f"mount.{a}"] for a in "xyz"),
            light_half_angle_deg=v["light_half_angle"],
            attenuation=tuple(v[f"c.{k}"] for k in "rgb"),
            read_noise=v["read_noise"],
            seafloor_depth=v["seafloor_depth"],
        )

    def step(self, t, dt):
        v, cam = self.v, self.camera
        pose = [v[n] for n in _ETA_NAMES]
        if not cam.sees_seabed(pose):  # nothing within the far plane: no frame, no detection
            if v["detected"]:
                v["detected"], v["confidence"], v["area_px"] = False, 0.0, 0
            self.frame += 1
            # and none while the vehicle stays higher than the far plane and the mount's
            # length above the seabed, whatever its attitude (the guard skips those steps)
            p = cam.params
            self.sleep_while_below("eta.z", p.seafloor_depth - p.far - math.hypot(*p.mount) - 1e-6)
            return
        pose = np.array(pose)
        cam.set_target(np.array([v["target.x"], v["target.y"], v["target.z"]]), v["target_yaw"])
        save = bool(v["record_images"]) or (bool(v["save_frames"]) and self.frame % int(v["save_every"]) == 0)
        image = cam.render(pose, need_image=save)
        # the DVL's altitude is ranged with its assumed sound speed; the true one rescales it
        altitude = v["altitude"] * v["c"] / v["dvl_sound_speed_assumed"]
        d = cam.detect(image, altitude, v["phi_hat"], v["theta_hat"])
        v["detected"] = d.detected
        for i, a in enumerate("xyz"):
            v[f"target_body.{a}"] = float(d.position[i])
        v["pixel.u"], v["pixel.v"] = d.pixel
        v["confidence"] = d.confidence
        v["area_px"] = d.area_px
        v["gain"] = cam.gain
        if save:
            out = Path(v["frame_dir"])
            out.mkdir(parents=True, exist_ok=True)
            cam.save_png(out / f"{self.instance_name}_{self.frame:06d}.png")
        self.frame += 1

    def terminate(self):
        cam = getattr(self, "camera", None)
        if cam is not None:
            cam.close()
