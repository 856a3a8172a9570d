"""The camera FMU: a valid model description, the detection through FMI against the
component, PNG frames written when asked."""

import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
from PIL import Image

from components.camera import Camera

START = {
    "eta.x": 0.3,
    "eta.z": 6000.0 - 2.0 - 0.35,
    "target.x": 0.5,
    "target.y": -0.1,
    "altitude": 2.35,
    "seed": 4,
}
OUT = ["detected", "target_body.x", "target_body.y", "target_body.z", "confidence"]


def test_model_description_is_valid(product_fmus):
    assert validate_fmu(str(product_fmus["camera"])) == []


def test_detection_through_fmi_equals_the_component(product_fmus):
    res = simulate_fmu(
        str(product_fmus["camera"]), stop_time=0.5, step_size=0.1, start_values=START, output=OUT
    )
    cam = Camera(seed=4)
    try:
        cam.set_target(np.array([0.5, -0.1, 6000.0 - 0.01]))
        for _ in range(5):
            # the FMU forms the frame's tile and meter pixels only (no frame is being saved)
            image = cam.render(np.array([0.3, 0, 6000.0 - 2.35, 0, 0, 0]), need_image=False)
            d = cam.detect(image, 2.35, 0, 0)
    finally:
        cam.close()
    assert res["detected"][-1] and d.detected
    got = [res[f"target_body.{a}"][-1] for a in "xyz"]
    np.testing.assert_allclose(got, d.position, atol=1e-12)
    np.testing.assert_allclose(got, [0.2, -0.1, 2.34], atol=0.05)  # the truth


def test_frames_are_saved_as_png(product_fmus, tmp_path):
    start = {**START, "save_frames": True, "save_every": 2, "frame_dir": str(tmp_path / "frames")}
    simulate_fmu(str(product_fmus["camera"]), stop_time=0.6, step_size=0.1, start_values=start, output=OUT)
    frames = sorted((tmp_path / "frames").glob("*.png"))
    assert len(frames) == 3  # frames 0, 2, 4 of 6
    assert np.asarray(Image.open(frames[0])).shape == (96, 128, 3)


def test_record_images_saves_every_frame(product_fmus, tmp_path):
    """``record_images`` (what ``cosim run --images`` sets) saves every frame, whatever ``save_every``."""
    start = {**START, "record_images": True, "save_every": 4, "frame_dir": str(tmp_path / "rec")}
    simulate_fmu(str(product_fmus["camera"]), stop_time=0.6, step_size=0.1, start_values=start, output=OUT)
    frames = sorted((tmp_path / "rec").glob("*.png"))
    assert [f.stem[-6:] for f in frames] == [f"{k:06d}" for k in range(6)]  # frames 0..5 of 6
