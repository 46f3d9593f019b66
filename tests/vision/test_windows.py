"""Tracking windows (#13): between whole-frame searches the spots are looked for only in windows
around the targets the tracks expect (services/vision/pipeline.py `Vision._windows`, spots.py
`SpotFinder._find_windows`), as a tracker does; the whole frame every FULL_EVERY frames and
whenever a target seen a moment ago was not. The claim is "the same world": a Vision with its
windows and one that searches every frame whole, fed the same frames (rendered play through the
service's JPEG path, the lab-recording camera profile, and the real frames in data/, moved a
little each frame), give the same world state frame by frame; the windows were in use on most
of those frames (else this would prove nothing); a window that cuts a spot sends the frame to
the whole search; and a robot put back on the pitch is found by the next whole-frame search."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from services.sim.camera_profile import ProfiledCamera
from services.sim.render import Renderer, RenderOptions
from services.sim.scenes import Role, play_sequence, random_truth
from services.vision.pipeline import FULL_EVERY, Vision, VisionConfig
from services.vision.sources import shrink
from venus.pitch import load_pitch

from tests.conftest import DATA

TOL = 1e-6  # metres, radians, m/s: the windows' centroids are the whole frame's to the last bits


def pair(pitch) -> tuple[Vision, Vision]:
    whole, tracked = Vision(VisionConfig.from_pitch(pitch)), Vision(VisionConfig.from_pitch(pitch))
    whole.track_windows = False
    return whole, tracked


def state(world) -> list[tuple]:
    b = world.ball
    return [(r.visible, r.ghost, r.x, r.y, r.heading, r.vx, r.vy, r.omega, r.px, r.py) for r in world.robots] + \
        [(b.visible, b.imaginary, b.x, b.y, 0.0, b.vx, b.vy, 0.0, b.px, b.py)]


def differences(a, b) -> list[str]:
    out = []
    for k, (x, y) in enumerate(zip(state(a), state(b))):
        if x[:2] != y[:2] or any(abs(p - q) > (1e-3 if i >= 6 else TOL) for i, (p, q) in enumerate(zip(x[2:], y[2:]), 2)):
            out.append(f"{'ball' if k == 4 else a.robots[k].team + '-' + a.robots[k].marker}: {x} != {y}")
    return out


def run(frames, pitch, scale: int = 2) -> tuple[list, int]:
    """Both pipelines over `frames` (BGR at 1/scale): the frames where they differ, and how many
    the tracked one searched in windows."""
    whole, tracked = pair(pitch)
    bad, windowed = [], 0
    for i, frame in enumerate(frames):
        stamp = 1 + i * 33_333_333
        a, b = whole.process(frame, stamp, scale), tracked.process(frame, stamp, scale)
        whole.settle()
        tracked.settle()
        windowed += tracked.windowed
        if d := differences(a, b):
            bad.append((i, d))
    return bad, windowed


def jpeg_half(image: np.ndarray) -> np.ndarray:
    """What the service does with a frame: JPEG 80 (the simulator's), decoded at half size."""
    data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 80])[1]
    return cv2.imdecode(data, cv2.IMREAD_REDUCED_COLOR_2)


@pytest.mark.parametrize("seed", [3, 7])
def test_rendered_play_gives_the_same_world_with_windows_as_searched_whole(seed):
    pitch = load_pitch(0)
    truths = play_sequence(seed, 6.0, {"yellow-green": Role("chase"), "blue-pink": Role("chase"),
                                       "yellow-pink": Role("roam"), "blue-green": Role("roam")}, pitch=pitch)
    ren, rng = Renderer(pitch, options=RenderOptions(seed=7)), np.random.default_rng(seed)
    bad, windowed = run([jpeg_half(ren.render(t, rng).image) for t in truths], pitch)
    assert not bad, bad[:3]
    assert windowed >= 0.5 * len(truths)  # the windows did the searching on most frames


def test_the_lab_recording_profile_gives_the_same_world_with_windows():
    pitch = load_pitch(0)
    truths = play_sequence(5, 4.0, {"yellow-green": Role("roam"), "blue-pink": Role("chase")}, pitch=pitch)
    cam = ProfiledCamera(pitch, "recording", seed=5)
    frames = [cv2.imdecode(np.frombuffer(cam.shoot(t, t.sim_time_s).jpeg, np.uint8), cv2.IMREAD_REDUCED_COLOR_2)
              for t in truths]
    bad, windowed = run(frames, pitch)
    assert not bad, bad[:3]
    assert windowed >= 0.3 * len(truths)


@pytest.mark.parametrize("number", [0, 1])
def test_the_real_frames_give_the_same_world_with_windows(number):
    """The lab's frames (two robots and the ball on pitch 0, three robots on pitch 1), moved by
    up to two pixels from frame to frame, sub-pixel (the spots' edges change, not only their place)."""
    img = cv2.imread(str(DATA / f"pitch{number}.png"))
    pitch = load_pitch(number, DATA)
    frames = []
    for i in range(60):
        m = np.float32([[1, 0, 2 * math.sin(i / 5)], [0, 1, 1.5 * math.cos(i / 7)]])
        frames.append(shrink(cv2.warpAffine(img, m, img.shape[1::-1], borderMode=cv2.BORDER_REPLICATE), 2))
    bad, windowed = run(frames, pitch)
    assert not bad, bad[:3]
    assert windowed >= 15


def test_a_window_that_cuts_a_spot_sends_the_frame_to_the_whole_search():
    pitch = load_pitch(0)
    truth = random_truth(np.random.default_rng(11))
    frame = jpeg_half(Renderer(pitch).render(truth, np.random.default_rng(1)).image)
    vision = Vision(VisionConfig.from_pitch(pitch))
    region = vision._region_for(vision.pitch_for(frame))
    whole = vision.finder.find(frame, region)
    r = truth.robots[0]
    (cx, cy), = vision.pitch_for(frame).pitch_to_pixel([[r.x, r.y]], vision.config.plate_height_m)
    cx, cy = int(round(cx)), int(round(cy))
    # a window around the whole plate: exactly the whole frame's spots inside it
    box = (cx - 25, cy - 25, cx + 26, cy + 26)
    got = vision.finder.find(frame, region, [box])
    inside = [k for k in range(len(whole)) if box[0] - 0.5 <= whole.x[k] < box[2] - 0.5
              and box[1] - 0.5 <= whole.y[k] < box[3] - 0.5]
    assert len(got) == len(inside) >= 4
    assert np.array_equal(got.colour, whole.colour[inside]) and np.array_equal(got.area, whole.area[inside])
    assert np.allclose(got.x, whole.x[inside], atol=1e-9) and np.allclose(got.y, whole.y[inside], atol=1e-9)
    # a window whose edge runs through the plate's centre spot: it cannot tell, the whole search must
    assert vision.finder.find(frame, region, [(cx - 25, cy - 25, cx, cy + 26)]) is None


def test_a_robot_put_back_on_the_pitch_is_found_by_the_next_whole_frame_search():
    pitch = load_pitch(0)
    truths = play_sequence(4, 5.0, {"yellow-green": Role("roam"), "blue-pink": Role("roam")}, pitch=pitch)
    back = 65  # blue-green off the pitch for the first 2.2 s (not drawn), then on it (between two whole searches)
    for t in truths[:back]:
        next(r for r in t.robots if (r.team, r.marker) == ("blue", "green")).ghost = True
    ren, rng = Renderer(pitch), np.random.default_rng(4)
    frames = [jpeg_half(ren.render(t, rng).image) for t in truths]
    whole, tracked = pair(pitch)
    seen = {"whole": None, "tracked": None}
    windowed = 0
    for i, frame in enumerate(frames):
        for name, v in (("whole", whole), ("tracked", tracked)):
            w = v.process(frame, 1 + i * 33_333_333, 2)
            v.settle()
            r = next(r for r in w.robots if (r.team, r.marker) == ("blue", "green"))
            if i >= back and r.visible and seen[name] is None:
                seen[name] = i
        windowed += i < back and tracked.windowed
    assert windowed >= back // 2  # while it was away, the others were looked for in windows
    assert seen["whole"] == back and seen["tracked"] is not None
    assert seen["tracked"] - seen["whole"] < FULL_EVERY  # found by the next whole-frame search
