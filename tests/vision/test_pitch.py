"""The original files' importer and the pixel <-> pitch-metre model (venus/pitch.py)."""
from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import DATA
from venus import pitch as P


@pytest.mark.parametrize("n", [0, 1])
def test_importer_reads_the_original_files_as_they_are(n):
    f = P.read_original(DATA, n)
    assert set(f.colors) == {"blue", "pink", "green", "red", "yellow"}
    assert f.colors["red"] == [((0, 208, 47), (5, 255, 255)), ((175, 211, 30), (180, 255, 255))]
    assert f.colors["yellow"] == [((26, 154, 96), (38, 255, 255))]
    assert f.geometry["pitch"] == [(38, 23), (613, 18), (605, 454), (54, 457)]
    assert len(f.geometry["leftgoal"]) == 3 and len(f.geometry["rightdefend"]) == 4
    assert f.room == [17, 33, 38, 50]
    assert f.capture == {"brightness": 17, "contrast": 33, "hue": 38, "saturation": 50}
    assert f.camera_matrix.shape == (3, 3) and f.distortion.shape == (5,)
    assert f.camera_matrix[0, 0] == pytest.approx(413.0 if n == 0 else 384.2, abs=1.0)


def test_write_then_read_round_trips(tmp_path):
    f = P.read_original(DATA, 1)
    f.colors["blue"] = [((60, 100, 100), (95, 255, 255))]
    P.write_original(tmp_path, f)
    g = P.read_original(tmp_path, 1)
    assert g.colors == f.colors and g.geometry == f.geometry and g.room == f.room
    np.testing.assert_allclose(g.camera_matrix, f.camera_matrix)
    np.testing.assert_allclose(g.distortion, f.distortion)


@pytest.mark.parametrize("n", [0, 1])
def test_pitch_model_scale_orientation_and_round_trip(n):
    p = P.load_pitch(n, DATA)
    # about 300 cm over 640 px: a pitch of about 2.7 m x 2.1 m seen by a camera 1.5-1.8 m up
    assert 2.5 < p.length_m < 3.0 and 1.9 < p.width_m < 2.3
    assert 1.4 < p.camera.height_m < 2.0
    centre, right, top = p.pitch_to_pixel([[0, 0], [1.0, 0], [0, 0.8]], 0.0)
    assert right[0] > centre[0] + 150 and abs(right[1] - centre[1]) < 15  # +x to the right
    assert top[1] < centre[1] - 150 and abs(top[0] - centre[0]) < 15  # +y up the image
    # the outline's corners come back near the file's pixels
    np.testing.assert_allclose(p.pitch_to_pixel(p.outline_m), p.geometry_px["pitch"], atol=12)
    rng = np.random.default_rng(n)
    pts = rng.uniform([-1.4, -1.05], [1.4, 1.05], (500, 2))
    for h in (0.0, P.PLATE_HEIGHT_M):
        np.testing.assert_allclose(p.pixel_to_pitch(p.pitch_to_pixel(pts, h), h), pts, atol=1e-6)


def test_plate_height_is_corrected():
    p = P.load_pitch(0, DATA)
    px = p.pitch_to_pixel([[1.2, 0.9]], P.PLATE_HEIGHT_M)
    on_floor = p.pixel_to_pitch(px, 0.0)[0]
    corrected = p.pixel_to_pitch(px, P.PLATE_HEIGHT_M)[0]
    np.testing.assert_allclose(corrected, [1.2, 0.9], atol=1e-6)
    assert np.linalg.norm(on_floor - [1.2, 0.9]) > 0.05  # parallax of a 10 cm plate at the corner


def test_skipping_undistortion_moves_the_edges():
    p = P.load_pitch(0, DATA)
    px = p.pitch_to_pixel([[1.25, 0.9], [0.0, 0.0]], 0.0)
    raw = p.pixel_to_pitch(px, 0.0, undistort=False)
    assert np.linalg.norm(raw[0] - [1.25, 0.9]) > 0.05
    assert np.linalg.norm(raw[1]) < 0.01


def test_other_resolutions_see_the_same_pitch():
    p = P.load_pitch(0, DATA)
    q = p.for_resolution(1280, 720)
    pts = np.array([[0.0, 0.0], [1.3, -0.9], [-1.3, 1.0]])
    px = q.pitch_to_pixel(pts, 0.1)
    assert (px[:, 0] > 0).all() and (px[:, 0] < 1280).all() and (px[:, 1] > 0).all() and (px[:, 1] < 720).all()
    # pixel centres at whole coordinates: u -> (u + 0.5) * 1.5 - 0.5, then the 160 px margin
    np.testing.assert_allclose(px, (p.pitch_to_pixel(pts, 0.1) + 0.5) * 1.5 - 0.5 + [160, 0], atol=1e-6)
    np.testing.assert_allclose(q.pixel_to_pitch(px, 0.1), pts, atol=1e-6)


def test_module_functions_use_pitch_zero():
    px = P.pitch_to_pixel([[0.5, 0.2]], 0.1)
    np.testing.assert_allclose(P.pixel_to_pitch(px, 0.1), [[0.5, 0.2]], atol=1e-9)
