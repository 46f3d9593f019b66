"""The recording-like camera profile: truth as the renderer's, JPEG 4:2:0 at a low quality,
interlaced fields that comb moving plates, washed-out and far less saturated colours (the
original thresholds find no team centre), exposure varying across the pitch and over time, a
colour drift after calibration; and the simulator service publishing it."""
from __future__ import annotations

import math
import subprocess

import cv2
import numpy as np
import pytest

from schemas import keys
from schemas.messages import Ball, GroundTruth, Robot
from services.sim.camera_profile import ProfiledCamera, RecordingProfile
from services.sim.render import RenderOptions, Renderer
from services.sim.scenes import random_truth
from venus import bus
from venus.pitch import BUNDLED, load_pitch, read_original
from tests.conftest import wait_for


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.fixture(scope="module")
def camera(pitch):
    return ProfiledCamera(pitch, "recording", seed=0)


def hsv_at(img: np.ndarray, x: float, y: float, r: int = 1) -> np.ndarray:
    """HSV of the (2r+1)^2 pixels around (x, y), after the spot finder's 3x3 blur: the circular
    mean hue (OpenCV units, 0..180), the median S and V."""
    xi, yi = int(round(x)), int(round(y))
    patch = img[yi - r - 2:yi + r + 3, xi - r - 2:xi + r + 3]
    hsv = cv2.cvtColor(cv2.GaussianBlur(patch, (3, 3), 0), cv2.COLOR_BGR2HSV)[2:-2, 2:-2].reshape(-1, 3)
    ang = hsv[:, 0] * (np.pi / 90.0)
    hue = (math.degrees(math.atan2(np.sin(ang).sum(), np.cos(ang).sum())) / 2.0) % 180.0
    return np.array([hue, np.median(hsv[:, 1]), np.median(hsv[:, 2])])


def clear_places(camera: ProfiledCamera, t: float, n: int) -> list[tuple[float, float]]:
    """n places on the pitch at t, far from the hot spots and the dim corner (and 0.4 m apart)."""
    grid = [(x, y) for x in np.linspace(-1.0, 1.0, 9) for y in np.linspace(-0.75, 0.75, 7)]
    bad = [(x, y) for x, y, _ in camera.hot_spots_m(t)] + [camera.dim_centre_m]
    grid.sort(key=lambda p: -min(math.dist(p, b) for b in bad))
    out: list[tuple[float, float]] = []
    for p in grid:
        if all(math.dist(p, q) > 0.4 for q in out):
            out.append(p)
        if len(out) == n:
            return out
    raise AssertionError("no room")


def sof_sampling(jpeg: bytes) -> list[tuple[int, int, int]]:
    """(component id, horizontal, vertical sampling factor) from the JPEG's start-of-frame."""
    i = 2
    while i < len(jpeg):
        marker, length = jpeg[i + 1], int.from_bytes(jpeg[i + 2:i + 4], "big")
        if marker in (0xC0, 0xC1, 0xC2):
            n = jpeg[i + 9]
            comps = jpeg[i + 10:i + 10 + 3 * n]
            return [(comps[3 * k], comps[3 * k + 1] >> 4, comps[3 * k + 1] & 15) for k in range(n)]
        i += 2 + length
    raise AssertionError("no start of frame")


def quant_tables(jpeg: bytes) -> dict[int, np.ndarray]:
    out, i = {}, 2
    while i < len(jpeg) and jpeg[i + 1] != 0xDA:
        marker, length = jpeg[i + 1], int.from_bytes(jpeg[i + 2:i + 4], "big")
        if marker == 0xDB:
            body, k = jpeg[i + 4:i + 2 + length], 0
            while k < len(body):
                out[body[k] & 15] = np.frombuffer(body[k + 1:k + 65], np.uint8).astype(int)
                k += 65
        i += 2 + length
    return out


def test_truth_is_the_scene_at_the_frame_time(pitch, camera):
    rng = np.random.default_rng(5)
    truth = random_truth(rng)
    truth.robots[0].vx, truth.robots[0].vy, truth.robots[0].omega = 0.8, -0.4, 3.0
    truth.robots[1].vx, truth.robots[1].omega = -1.0, 0.0
    shot = camera.shoot(truth, 2.0)
    clean = Renderer(pitch, options=RenderOptions(noise_sigma=0.0, blur=False)).render(truth, rng)
    assert shot.truth is truth and len(shot.spots) == len(clean.spots) == 21
    for a, b in zip(shot.spots, clean.spots):
        assert (a.robot_id, a.colour, a.role, a.visible) == (b.robot_id, b.colour, b.role, b.visible)
        assert math.hypot(a.x_m - b.x_m, a.y_m - b.y_m) < 2e-4  # a spinning plate's chord, under 0.2 mm
        assert math.hypot(a.px - b.px, a.py - b.py) < 0.1


def test_jpeg_low_quality_with_chroma_subsampled(camera):
    shot = camera.shoot(random_truth(np.random.default_rng(1)), 0.5)
    assert sof_sampling(shot.jpeg) == [(1, 2, 2), (2, 1, 1), (3, 1, 1)]  # 4:2:0: 16x16 colour blocks
    q = quant_tables(shot.jpeg)
    ok, ref = cv2.imencode(".jpg", shot.image(), [cv2.IMWRITE_JPEG_QUALITY, 80])
    q80 = quant_tables(ref.tobytes())
    assert q[0].mean() > 2 * q80[0].mean() and q[1].mean() > 2 * q80[1].mean()
    assert q[1].mean() > 1.3 * q[0].mean()  # colour quantised harder than brightness
    assert shot.image().shape == (480, 640, 3)


def field_centroid(img: np.ndarray, x: float, y: float, parity: int, r: int = 7) -> float:
    """x of the bright (spot) pixels on the rows of one field (0 even, 1 odd) near (x, y)."""
    x0, y0 = int(x) - r, int(y) - r
    v = cv2.cvtColor(img[y0:y0 + 2 * r + 1, x0:x0 + 2 * r + 1], cv2.COLOR_BGR2GRAY).astype(float)
    w = np.clip(v - np.percentile(v, 30) - 20, 0, None)  # above the dark plate around the spot
    w[(np.arange(y0, y0 + 2 * r + 1) % 2) != parity] = 0
    return float((w * np.arange(x0, x0 + 2 * r + 1)[None, :]).sum() / w.sum())


def test_fields_comb_moving_plates_and_not_parked_ones(pitch, camera):
    p = camera.profile
    (xs, ys), (xm, ym) = clear_places(camera, 0.7, 2)
    still = Robot(team="yellow", marker="pink", x=xs, y=ys, heading=0.3)
    moving = Robot(team="yellow", marker="green", x=xm, y=ym, heading=0.3, vx=1.0)
    shot = camera.shoot(GroundTruth(ball=Ball(x=5, y=5), robots=[still, moving]), 0.7)
    img = shot.image()
    apart_px = 1.0 * p.field_dt_s / pitch.camera.metres_per_pixel(0.1)  # the fields' offset at 1 m/s
    assert 3.0 < apart_px < 5.5
    comb = {}
    for robot in (moving, still):
        centre = next(s for s in shot.spots if s.robot_id == robot.robot_id and s.role == "team")
        comb[robot.robot_id] = field_centroid(img, centre.px, centre.py, 1) - field_centroid(img, centre.px, centre.py, 0)
    # the odd field a 1/60 s later: combed the way the plate moves (JPEG smooths it: about +-1.5 px)
    assert 1.2 < comb[moving.robot_id] < apart_px and abs(comb[still.robot_id]) < 0.5, comb


def test_colours_washed_out_so_the_original_thresholds_find_no_team_centre(pitch, camera):
    colors = read_original(BUNDLED, 0).colors
    clean = Renderer(pitch)
    rng = np.random.default_rng(2)
    found = {"clean": 0, "recording": 0}
    total = 0
    for k in range(6):
        truth = random_truth(rng)
        images = {"clean": clean.render(truth, rng).image, "recording": camera.shoot(truth, 1.5 * k).image()}
        for s in camera.shoot(truth, 1.5 * k).spots:
            if s.role != "team":
                continue
            total += 1
            for name, img in images.items():
                h, sat, v = hsv_at(img, s.px, s.py)
                found[name] += any(lo[0] <= h <= hi[0] and lo[1] <= sat <= hi[1] and lo[2] <= v <= hi[2]
                                   for lo, hi in colors[s.colour])
    assert found == {"clean": total, "recording": 0}


def test_exposure_varies_across_the_pitch_and_over_time(pitch, camera):
    """A dim corner, hot spots that wash a plate's yellow centre out (its corners keep some
    colour), and a global gain that hunts."""
    t = 3.0
    hx, hy, _ = camera.hot_spots_m(t)[0]
    dx, dy = camera.dim_centre_m
    washed = Robot(team="yellow", marker="green", x=hx, y=hy, heading=0.2)
    dim = Robot(team="yellow", marker="pink", x=0.85 * dx, y=0.85 * dy, heading=0.2)
    (mx, my), = clear_places(camera, t, 1)
    mid = Robot(team="yellow", marker="green", x=mx, y=my, heading=0.2)
    scenes = {}
    for r in (washed, dim, mid):
        others = [Robot(team="blue", marker="pink", x=-hx, y=-hy)] if r is not washed else []
        shot = camera.shoot(GroundTruth(ball=Ball(x=5, y=5), robots=[r, *others]), t)
        img = shot.image()
        spots = [s for s in shot.spots if s.robot_id == r.robot_id]
        scenes[id(r)] = {s.role + str(k): hsv_at(img, s.px, s.py) for k, s in enumerate(spots)}
    centre = {k: v["team0"] for k, v in scenes.items()}
    corners = {k: min(h[1] for name, h in v.items() if name != "team0") for k, v in scenes.items()}
    assert centre[id(washed)][1] < 40 and corners[id(washed)] > centre[id(washed)][1] + 5  # barely a yellow
    assert centre[id(mid)][1] > 50
    assert centre[id(dim)][2] < 0.7 * centre[id(mid)][2]  # the dim corner
    means = [camera.shoot(GroundTruth(ball=Ball(x=5, y=5)), s).image().mean() for s in np.linspace(0, 6, 7)]
    assert max(means) - min(means) > 8  # auto exposure hunting


def test_colours_drift_between_calibration_and_play(pitch):
    camera = ProfiledCamera(pitch, RecordingProfile(hot_spots=0, auto_exposure=0.0, flicker=0.0, noise_sigma=0.0))
    p = camera.profile
    truth = GroundTruth(ball=Ball(x=0.5, y=0.3), robots=[Robot(team="blue", marker="pink", x=-0.4, y=0.2)])
    hue = {}
    for t in (0.0, p.calibration_s, p.calibration_s + p.drift_s, p.calibration_s + p.drift_s + 3):
        shot = camera.shoot(truth, t)
        img = shot.image()
        hue[t] = {s.role + str(k): hsv_at(img, s.px, s.py)[0] for k, s in enumerate(shot.spots)}
    t0, t1, t2, t3 = hue
    for k in hue[t0]:
        assert abs(hue[t1][k] - hue[t0][k]) <= 1  # as at calibration
        assert hue[t2][k] == hue[t3][k]  # and settled after the drift
    turned = [((hue[t2][k] - hue[t0][k] + 90) % 180) - 90 for k in hue[t0]]
    assert all(1 <= d <= 16 for d in turned) and np.median(turned) >= 4, turned  # the colours moved on


def test_an_unknown_profile_is_refused(pitch):
    with pytest.raises(ValueError, match="clean, recording"):
        ProfiledCamera(pitch, "studio")


def test_the_sim_service_publishes_the_recording_profile(router, procs, tmp_path):
    procs.python("-m", "services.sim", "--firmware", "none", "--camera-profile", "recording",
                 "--link-dir", str(tmp_path), *router.argv(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with bus.Node("simtest", router.options(), heartbeat=False, handle_signals=False) as node:
        frames = node.latest(keys.CAMERA_FRAME, camera="cam0")
        f = wait_for(frames.poll, timeout_s=20)
        assert f.encoding == "jpeg" and (f.width_px, f.height_px) == (640, 480)
        assert sof_sampling(f.data) == [(1, 2, 2), (2, 1, 1), (3, 1, 1)]
        img = cv2.imdecode(np.frombuffer(f.data, np.uint8), cv2.IMREAD_COLOR)
        sat = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)[..., 1]
        assert img.shape == (480, 640, 3) and np.percentile(sat, 99.9) < 150  # far less saturated
