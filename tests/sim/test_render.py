"""The renderer: spot centres where the camera model projects them, colours vision can threshold,
occlusion, lifted robots, frame sizes."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from schemas.messages import Ball, GroundTruth, Robot
from services.sim.render import PLATE_SPOTS, RenderOptions, Renderer, plate_spots_m, render
from services.sim.scenes import random_truth
from venus.pitch import PLATE_HEIGHT_M, load_pitch, read_original, BUNDLED

IDS = [("yellow", "green"), ("yellow", "pink"), ("blue", "green"), ("blue", "pink")]
CLEAN = RenderOptions(noise_sigma=0.0, blur=False)


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.fixture(scope="module")
def thresholds():
    return read_original(BUNDLED, 0).colors


def blob_centre(image: np.ndarray, ranges, px: float, py: float, win: int = 9) -> tuple[float, float] | None:
    """Centroid of the pixels inside the HSV ranges, in a window around (px, py)."""
    x0, y0 = int(px) - win, int(py) - win
    roi = image[max(0, y0):y0 + 2 * win + 1, max(0, x0):x0 + 2 * win + 1]
    hsv = cv2.cvtColor(roi, cv2.COLOR_BGR2HSV)
    mask = np.zeros(hsv.shape[:2], np.uint8)
    for lo, hi in ranges:
        mask |= cv2.inRange(hsv, np.array(lo), np.array(hi))
    m = cv2.moments(mask, binaryImage=True)
    if m["m00"] < 5:
        return None
    return max(0, x0) + m["m10"] / m["m00"], max(0, y0) + m["m01"] / m["m00"]


@pytest.mark.parametrize("seed", range(6))
def test_spot_centres_land_where_the_camera_model_projects_them(pitch, thresholds, seed):
    rng = np.random.default_rng(seed)
    truth = random_truth(rng)
    frame = Renderer(pitch, options=CLEAN).render(truth, rng)
    assert frame.image.shape == (480, 640, 3) and frame.image.dtype == np.uint8
    robot_spots = [s for s in frame.spots if s.role != "ball"]
    assert len(robot_spots) == 4 * len(PLATE_SPOTS)
    for s in robot_spots:
        expected = pitch.pitch_to_pixel([[s.x_m, s.y_m]], PLATE_HEIGHT_M)[0]
        assert np.allclose((s.px, s.py), expected, atol=1e-6)
        found = blob_centre(frame.image, thresholds[s.colour], s.px, s.py, win=5)
        assert found is not None, f"{s.colour} spot of {s.robot_id} not found by the original thresholds"
        assert math.dist(found, (s.px, s.py)) < 0.5, (s, found)


def test_spots_follow_the_plate_layout(pitch):
    truth = GroundTruth(robots=[Robot(team="blue", marker="pink", x=0.3, y=-0.2, heading=0.7)])
    frame = render(truth, pitch, np.random.default_rng(0), CLEAN)
    spots = [s for s in frame.spots if s.robot_id == "blue-pink"]
    assert [s.colour for s in spots] == ["blue", "green", "pink", "pink", "pink"]
    centre, lone = spots[0], spots[1]
    heading = math.atan2(lone.y_m - centre.y_m, lone.x_m - centre.x_m) - math.pi / 4
    assert abs((heading - 0.7 + math.pi) % (2 * math.pi) - math.pi) < 1e-9
    assert plate_spots_m(0.3, -0.2, 0.7, "blue", "pink")[2][1] == "pink"


def test_noisy_blurred_frames_keep_spots_findable(pitch, thresholds):
    rng = np.random.default_rng(11)
    truth = random_truth(rng)
    for r in truth.robots:
        r.vx, r.vy = 0.4, -0.2
    frame = render(truth, pitch, rng)  # default options: noise, gradient and blur on
    for s in frame.spots:
        if s.role == "ball":
            continue
        found = blob_centre(frame.image, thresholds[s.colour], s.px, s.py, win=5)
        assert found is not None and math.dist(found, (s.px, s.py)) < 1.5


def test_ball_is_red_and_hidden_under_a_robot(pitch, thresholds):
    opts = CLEAN
    truth = GroundTruth(ball=Ball(x=0.5, y=0.2), robots=[Robot(team="yellow", marker="green", x=-0.5, y=0.0)])
    frame = render(truth, pitch, np.random.default_rng(0), opts)
    ball = frame.spots[0]
    assert ball.role == "ball" and ball.visible
    assert blob_centre(frame.image, thresholds["red"], ball.px, ball.py) is not None
    truth.robots[0].x, truth.robots[0].y = 0.52, 0.21
    frame = render(truth, pitch, np.random.default_rng(0), opts)
    ball = frame.spots[0]
    assert not ball.visible
    assert blob_centre(frame.image, thresholds["red"], ball.px, ball.py, win=12) is None


def test_a_ghost_robot_is_not_drawn(pitch, thresholds):
    robot = Robot(team="yellow", marker="green", x=0.2, y=0.2, heading=0.0)
    truth = GroundTruth(robots=[robot])
    px = pitch.pitch_to_pixel([[0.2, 0.2]], PLATE_HEIGHT_M)[0]
    frame = render(truth, pitch, np.random.default_rng(0), CLEAN)
    assert blob_centre(frame.image, thresholds["yellow"], *px) is not None
    robot.ghost = True
    frame = render(truth, pitch, np.random.default_rng(0), CLEAN)
    assert blob_centre(frame.image, thresholds["yellow"], *px, win=20) is None
    assert blob_centre(frame.image, thresholds["green"], *px, win=20) is None
    assert not [s for s in frame.spots if s.robot_id]


def test_pitch_lines_are_where_the_calibration_puts_them(pitch):
    frame = render(GroundTruth(ball=Ball(x=5, y=5)), pitch, np.random.default_rng(0), CLEAN)
    grey = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
    # the halfway line and the line along x cross at the centre spot; the carpet is darker
    for x, y in ((0.0, 0.0), (0.0, 0.6), (-0.7, 0.0), (0.9, 0.0)):
        u, v = np.round(pitch.pitch_to_pixel([[x, y]], 0.0)[0]).astype(int)
        assert grey[v, u] > 170, (x, y)
    for x, y in ((0.3, 0.3), (-0.3, -0.5)):
        u, v = np.round(pitch.pitch_to_pixel([[x, y]], 0.0)[0]).astype(int)
        assert grey[v, u] < 140, (x, y)


def test_other_resolutions(pitch):
    big = pitch.for_resolution(1280, 720)
    truth = random_truth(np.random.default_rng(3))
    frame = render(truth, big, np.random.default_rng(0), CLEAN)
    assert frame.image.shape == (720, 1280, 3)
    s = frame.spots[1]
    assert np.allclose((s.px, s.py), big.pitch_to_pixel([[s.x_m, s.y_m]], PLATE_HEIGHT_M)[0])


def test_motion_blur_smears_a_fast_ball_along_its_path(pitch):
    opts = RenderOptions(noise_sigma=0.0, blur=True)

    def red_extent(vx: float) -> tuple[int, int]:
        truth = GroundTruth(ball=Ball(x=0.3, y=0.2, vx=vx, vy=0.0))
        frame = render(truth, pitch, np.random.default_rng(0), opts)
        b = frame.spots[0]
        roi = frame.image[int(b.py) - 25:int(b.py) + 26, int(b.px) - 25:int(b.px) + 26].astype(int)
        reddish = (roi[..., 2] - roi[..., :2].max(axis=2)) > 40
        ys, xs = np.nonzero(reddish)
        return xs.max() - xs.min() + 1, ys.max() - ys.min() + 1

    still_w, still_h = red_extent(0.0)
    fast_w, fast_h = red_extent(3.0)  # 5 cm over a 1/60 s exposure
    assert abs(still_w - still_h) <= 2
    assert fast_w >= still_w + 5 and abs(fast_h - still_h) <= 2


def test_a_ball_too_fast_for_the_blur_kernel_is_drawn(pitch):
    """At the physics' top ball speed the smear is longer than the blur kernel: cut to it, not
    an index out of its bounds (a headless match with vision in the loop ran into it)."""
    opts = RenderOptions(noise_sigma=0.0, blur=True)
    for vx, vy in ((6.0, 0.0), (-4.0, 4.5), (0.0, -6.0)):
        frame = render(GroundTruth(ball=Ball(x=0.1, y=-0.2, vx=vx, vy=vy)), pitch, np.random.default_rng(0), opts)
        assert frame.image.shape == (480, 640, 3)


def test_the_background_does_not_depend_on_its_band_height(pitch, monkeypatch):
    """Built in bands of rows to keep its temporaries small, with the same random draws as in
    one piece: any band height gives the same image, lighting and noise bank."""
    from services.sim import render as rmod

    small = pitch.for_resolution(160, 120)
    field = rmod.Field.from_pitch(pitch)
    opts = RenderOptions(seed=11)
    monkeypatch.setattr(rmod, "_BAND_ROWS", 1000)  # one band
    whole = rmod._make_background(small, field, opts)
    monkeypatch.setattr(rmod, "_BAND_ROWS", 7)
    banded = rmod._make_background(small, field, opts)
    for name in ("image", "gain", "noise_pos", "noise_neg"):
        assert np.array_equal(getattr(whole, name), getattr(banded, name)), name
    assert whole.noise_pos.dtype == np.uint8 and whole.noise_pos.shape == (4, 120 + 48, 160, 3)
    assert 0.5 < whole.noise_pos.std() < 4 and whole.image.std() > 5


def red_width(img: np.ndarray, row: int) -> int:
    """Pixels of the row clearly redder than its background."""
    px = img[row].astype(int)
    redness = px[:, 2] - np.maximum(px[:, 0], px[:, 1])
    return int((redness > max(0, int(np.median(redness))) + 15).sum())


@pytest.mark.parametrize("x,y,vx,vy", [(1.0, 0.5, 3.3, 1.0), (1.1, -0.6, 6.0, 0.0), (0.9, 0.75, 4.5, -1.0), (-1.2, -0.7, -3.0, -2.0)])
def test_a_fast_ball_near_the_edge_is_smeared_by_what_it_moves_over_the_exposure(x, y, vx, vy, pitch):
    """The smear was the image of the point a whole second ahead: metres outside the lens
    model's field, where its distortion folds back, so hundreds of pixels the wrong way (the
    IndexError, then a smear cut to the kernel's 62 px). It is now the image of the distance
    moved over the exposure: ~11-18 px for these balls (issue #18: a ball squeezed out at
    3.3 m/s crashed the simulator in render._motion_blur)."""
    opts = RenderOptions(noise_sigma=0.0, blur=True)
    still = render(GroundTruth(ball=Ball(x=x, y=y)), pitch, np.random.default_rng(0), opts)
    moving = render(GroundTruth(ball=Ball(x=x, y=y, vx=vx, vy=vy)), pitch, np.random.default_rng(0), opts)
    (u, v), = pitch.pitch_to_pixel([[x, y]], 0.025)
    ahead = pitch.pitch_to_pixel([[x + vx * opts.exposure_s, y + vy * opts.exposure_s]], 0.025)[0]
    smear_u = abs(ahead[0] - u)
    grown = red_width(moving.image, int(round(v))) - red_width(still.image, int(round(v)))
    assert smear_u > 5 and 0.4 * smear_u <= grown <= 1.3 * smear_u + 2, (grown, smear_u)
