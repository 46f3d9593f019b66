"""Frames read at reduced size keep their pixels where they are: pixel centres sit at whole
coordinates, so shrinking by s moves u to (u + 0.5) * s - 0.5 (libjpeg's reduced decoding and
INTER_AREA average the pixels whose centres these are). `Camera.for_resolution` once scaled the
matrix alone, and vision at half size (its default) saw everything a quarter of its pixel off."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.sim.render import RenderOptions, Renderer
from services.sim.scenes import random_truth
from services.vision.pipeline import Vision, VisionConfig
from venus.pitch import PLATE_HEIGHT_M, load_pitch, rescale_px


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


def test_a_camera_for_half_size_frames_sees_each_point_where_the_shrunk_pixels_put_it(pitch):
    half = pitch.camera.for_resolution(320, 240)
    pts = np.array([[0.0, 0.0], [1.1, -0.7], [-1.2, 0.8]])
    full_px = pitch.camera.pitch_to_pixel(pts, PLATE_HEIGHT_M)
    np.testing.assert_allclose(half.pitch_to_pixel(pts, PLATE_HEIGHT_M), rescale_px(full_px, 0.5), atol=1e-9)
    assert half.matrix[0, 2] == pytest.approx((pitch.camera.matrix[0, 2] + 0.5) / 2 - 0.5)
    # and back: the same metres from the half-size pixels
    np.testing.assert_allclose(half.pixel_to_pitch(rescale_px(full_px, 0.5), PLATE_HEIGHT_M), pts, atol=1e-9)


def test_a_dot_shrunk_by_area_averaging_lands_where_rescale_px_says():
    img = np.zeros((48, 64), np.float32)
    img[20:22, 30:32] = 1.0  # a 2x2 block centred at (30.5, 20.5)
    small = cv2.resize(img, (32, 24), interpolation=cv2.INTER_AREA)
    m = cv2.moments(small)
    assert (m["m10"] / m["m00"], m["m01"] / m["m00"]) == pytest.approx((rescale_px(30.5, 0.5), rescale_px(20.5, 0.5)))


def test_vision_at_half_size_has_no_systematic_pixel_offset(pitch):
    """Robots' plate centres from frames shrunk to half size, against the renderer's exact
    pixels: no bias beyond a tenth of a (full-size) pixel either way (it was -0.5 px)."""
    renderer = Renderer(pitch, options=RenderOptions(noise_sigma=0.0, blur=False))
    rng = np.random.default_rng(5)
    dx, dy = [], []
    for i in range(12):
        truth = random_truth(rng)
        image = renderer.render(truth, rng).image
        small = cv2.resize(image, (320, 240), interpolation=cv2.INTER_AREA)
        world = Vision(VisionConfig.from_pitch(pitch)).process(small, (i + 1) * 33_000_000, 2)
        exact = {(r.team, r.marker): pitch.pitch_to_pixel([[r.x, r.y]], PLATE_HEIGHT_M)[0] for r in truth.robots}
        for r in world.robots:
            if r.visible:
                u, v = exact[(r.team, r.marker)]
                dx.append(r.px - u)
                dy.append(r.py - v)
    assert len(dx) >= 30
    assert abs(np.mean(dx)) < 0.1 and abs(np.mean(dy)) < 0.1, (np.mean(dx), np.mean(dy))
