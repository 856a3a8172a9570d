"""The camera: Beer-Lambert and inverse-square image formation against the analytic pixel,
detection within 5 cm at 0.4-3 m altitude, none beyond the light or on an empty seabed."""

import math

import numpy as np
import pytest
from PIL import Image

from components.camera import Camera, CameraParams
from components.frames import rotation

P = CameraParams()


@pytest.fixture
def camera():
    cam = Camera(P, seed=3)
    yield cam
    cam.close()


def vehicle_pose(rng, altitude):
    """A pose with the camera ``altitude`` above the seabed, random heading and slight tilt."""
    return np.array(
        [
            rng.uniform(-5, 5),
            rng.uniform(-5, 5),
            P.seafloor_depth - altitude - P.mount[2],
            rng.normal(0, 0.03),
            rng.normal(0, 0.03),
            rng.uniform(-math.pi, math.pi),
        ]
    )


def starfish_in_view(cam, rng, pose, altitude):
    """Put the starfish wholly inside the image and the light cone; return its vehicle-frame centre."""
    r = rotation(*pose[3:])
    eye = pose[:3] + r @ np.array(P.mount)
    reach = altitude * math.tan(math.radians(P.light_half_angle_deg - 6)) - P.target_radius
    half_h = altitude * (P.height / 2) / P.focal_px - P.target_radius
    a = rng.uniform(0, 2 * math.pi)
    d = rng.uniform(0, min(reach, half_h))
    world = np.array(
        [eye[0] + d * math.cos(a), eye[1] + d * math.sin(a), P.seafloor_depth - P.target_thickness / 2]
    )
    cam.set_target(world, rng.uniform(0, 2 * math.pi))
    return r.T @ (world - pose[:3])


def test_on_axis_pixel_follows_beer_lambert_and_inverse_square():
    # fixed exposure, no noise, no backscatter: the centre pixel of a flat seabed at range R is
    # albedo * wb * (R_ref / R)^2 * exp(-2 c R), per channel
    p = CameraParams(
        read_noise=0.0, shot_noise=0.0, backscatter=(0, 0, 0), min_gain=1.0, max_gain=1.0, width=64, height=48
    )
    cam = Camera(p)
    try:
        cam.set_target(np.array([1e3, 1e3, p.seafloor_depth]))
        for rng in (1.5, 2.0, 3.0, 4.0):
            img = cam.render(np.array([0, 0, p.seafloor_depth - rng - p.mount[2], 0, 0, 0]))
            centre = img[23:25, 31:33].reshape(-1, 3).mean(axis=0) / 255
            c = np.array(p.attenuation)
            expected = (
                np.array(p.seabed_rgb) * np.exp(2 * c * p.reference_range) * (p.reference_range / rng) ** 2
            )
            expected *= (
                np.exp(-2 * c * rng) / np.sqrt(1 + 2 * (0.5 / p.focal_px) ** 2) ** 3
            )  # pixel-centre ray
            np.testing.assert_allclose(centre, np.clip(expected, 0, 1), atol=1.5 / 255)
    finally:
        cam.close()


@pytest.mark.parametrize("altitude", [0.4, 1.0, 2.0, 3.0])
def test_starfish_detected_within_5_cm_at_working_altitude(camera, altitude):
    rng = np.random.default_rng(int(altitude * 10))
    hits, n = 0, 30
    for _ in range(n):
        pose = vehicle_pose(rng, altitude)
        truth = starfish_in_view(camera, rng, pose, altitude)
        d = camera.detect(camera.render(pose), altitude + P.mount[2], pose[3], pose[4])
        if d.detected:
            hits += 1
            assert np.linalg.norm(d.position - truth) < 0.05
            assert 0 < d.confidence <= 1
    assert hits >= 0.9 * n


def test_not_detected_beyond_the_light(camera):
    rng = np.random.default_rng(10)
    for _ in range(30):
        pose = vehicle_pose(rng, 10.0)
        starfish_in_view(camera, rng, pose, 10.0)
        assert not camera.detect(camera.render(pose), 10.0 + P.mount[2], pose[3], pose[4]).detected


def test_no_false_detection_on_an_empty_seabed(camera):
    rng = np.random.default_rng(11)
    camera.set_target(np.array([1e3, 1e3, P.seafloor_depth]))
    for altitude in (0.3, 0.5, 0.8, 1.5, 2.5, 4.0, 6.0, 10.0, 20.0):
        for _ in range(60):
            pose = vehicle_pose(rng, altitude)
            assert not camera.detect(camera.render(pose), altitude + P.mount[2], pose[3], pose[4]).detected


def test_frames_are_deterministic_per_seed_and_instances_independent(tmp_path):
    pose = np.array([0, 0, P.seafloor_depth - 2.35, 0, 0, 0])
    a, b, c = Camera(P, seed=1), Camera(P, seed=1), Camera(P, seed=2)
    try:
        for cam in (a, c):
            cam.set_target(np.array([1e3, 1e3, P.seafloor_depth]))
        b.set_target(np.array([0.3, 0.0, P.seafloor_depth - 0.01]))  # only b sees the starfish
        img_a, img_b, img_c = a.render(pose), b.render(pose), c.render(pose)
        assert not a.detect(img_a, 2.35, 0, 0).detected
        assert b.detect(img_b, 2.35, 0, 0).detected
        assert img_a.tobytes() != img_c.tobytes()  # another seed, other noise
        b.set_target(np.array([0.0, 0.0, P.seafloor_depth - 0.01]))
        a.set_target(np.array([0.0, 0.0, P.seafloor_depth - 0.01]))
        a2 = Camera(P, seed=1)
        a2.set_target(np.array([0.0, 0.0, P.seafloor_depth - 0.01]))
        a2.render(pose)  # the same history as a
        assert a.render(pose).tobytes() == a2.render(pose).tobytes()
        a2.close()
        a.save_png(tmp_path / "frame.png")
        assert np.array_equal(np.asarray(Image.open(tmp_path / "frame.png")), a.image)
    finally:
        for cam in (a, b, c):
            cam.close()


def test_tiled_rendering_equals_the_full_tinyrenderer_frame():
    # the closed-form flat seabed, TinyRenderer's starfish drawn over it on a tile around it
    # (the seabed's box parked out of its view), is the frame TinyRenderer draws whole with the
    # box: same albedo, same distance up to its depth-buffer precision
    from dataclasses import replace

    full, tiled = Camera(replace(P, tile_rendering=False)), Camera(P)
    rng = np.random.default_rng(5)
    try:
        for _ in range(40):
            altitude = rng.uniform(0.8, 5.0)
            pose = vehicle_pose(rng, altitude)
            world = np.array(
                [pose[0] + rng.uniform(-1, 1), pose[1] + rng.uniform(-1, 1), P.seafloor_depth - 0.01]
            )
            for cam in (full, tiled):
                cam.set_target(world, 0.7)
            a_full, z_full = full.render_albedo(pose)
            a_tile, z_tile = tiled._render_tiled(pose)
            np.testing.assert_allclose(a_tile, a_full, atol=1e-6)
            np.testing.assert_allclose(z_tile, z_full, rtol=2e-3)
        # the starfish held across the near plane (lifted to the basket): the whole frame is
        # TinyRenderer's starfish over the closed-form seabed, as the frame drawn whole
        for _ in range(10):
            pose = vehicle_pose(rng, rng.uniform(1.0, 2.0))
            eye, r = tiled.camera_pose(pose)
            world = eye + r @ np.array(
                [rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0.06, 0.15)]
            )
            for cam in (full, tiled):
                cam.set_target(world, 0.7)
            view, eye, r = tiled._view(pose)
            assert tiled._starfish_tile(view, eye, r) == "near"
            a_full, z_full = full.render_albedo(pose)
            a_tile, z_tile = tiled._render_tiled(pose)
            np.testing.assert_allclose(a_tile, a_full, atol=1e-6)
            np.testing.assert_allclose(z_tile, z_full, rtol=2e-3)
    finally:
        full.close()
        tiled.close()


def test_the_tile_and_meter_path_detects_as_the_full_frame():
    # the FMU forms only the starfish's tile and the exposure meter's pixels when no frame is
    # saved: over a descent onto the starfish, it detects in the same frames, places the
    # starfish as well (against the truth) and exposes the same (statistically: other draws)
    results = {}
    for full in (True, False):
        cam = Camera(seed=3)
        cam.set_target(np.array([0.4, 0.1, 6000.0 - 0.01]))
        rows = []
        try:
            for k in range(120):
                alt = 3.0 - 0.015 * k
                pose = np.array([0.0, 0.0, 6000.0 - alt, 0.01, -0.02, 0.3])
                d = cam.detect(cam.render(pose, need_image=full), alt, 0.01, -0.02)
                truth = rotation(0.01, -0.02, 0.3).T @ np.array([0.4, 0.1, alt])
                rows.append((d.detected, d.position.copy(), cam.gain, truth))
        finally:
            cam.close()
        results[full] = rows
    a, b = results[True], results[False]
    assert [r[0] for r in a] == [r[0] for r in b] and sum(r[0] for r in a) > 100
    for rows in (a, b):
        err = [np.hypot(*(r[1][:2] - r[3][:2])) for r in rows if r[0]]
        assert np.mean(err) < 0.02, np.mean(err)
    diff = [np.hypot(*(ra[1][:2] - rb[1][:2])) for ra, rb in zip(a, b, strict=True) if ra[0]]
    assert np.mean(diff) < 0.01
    gains = np.array([[ra[2], rb[2]] for ra, rb in zip(a, b, strict=True)])
    np.testing.assert_allclose(gains[:, 0], gains[:, 1], rtol=0.03)


def test_the_bare_seabed_never_yields_a_detection():
    # the reason the FMU skips forming frames without the starfish: the full-frame detector
    # finds nothing in bare seabed over a range of altitudes and attitudes
    cam = Camera(seed=5)
    cam.set_target(np.array([500.0, 500.0, 6000.0 - 0.01]))  # far out of view
    try:
        rng = np.random.default_rng(0)
        for k in range(200):
            alt = 0.8 + 0.1 * (k % 40)
            pose = np.array([0.0, 0.0, 6000.0 - alt, *rng.normal(0, 0.03, 2), rng.uniform(-3, 3)])
            assert not cam.detect(cam.render(pose, need_image=True), alt, pose[3], pose[4]).detected
    finally:
        cam.close()
