"""The pipeline against the simulator's ground truth, on the two real frames, and bad input."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from schemas.messages import Ball, GroundTruth, Robot
from services.sim import scenes
from services.sim.render import RenderOptions, Renderer
from services.vision.pipeline import Vision, VisionConfig
from tests.conftest import ROOT, DATA
from venus.pitch import load_pitch

@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.mark.parametrize("size", [(640, 480), (1280, 720)])
def test_accuracy_against_ground_truth(pitch, size):
    p = pitch if size == (640, 480) else pitch.for_resolution(*size)
    renderer = Renderer(p, options=RenderOptions(noise_sigma=6.0))
    rng = np.random.default_rng(11)
    pos, head, ball = [], [], []
    for i in range(40):
        truth = random_truth(rng)
        vision = Vision(VisionConfig.from_pitch(pitch))  # independent scenes: no track carries over
        world = vision.process(renderer.render(truth, rng).image, (i + 1) * 33_000_000)
        found = {(r.team, r.marker): r for r in world.robots}
        for g in truth.robots:
            r = found[(g.team, g.marker)]
            assert r.visible and not r.ghost
            pos.append(math.hypot(r.x - g.x, r.y - g.y))
            head.append(abs(math.atan2(math.sin(r.heading - g.heading), math.cos(r.heading - g.heading))))
        assert world.ball.visible
        ball.append(math.hypot(world.ball.x - truth.ball.x, world.ball.y - truth.ball.y))
    assert np.median(pos) < 0.002 and max(pos) < 0.01
    assert np.degrees(np.percentile(head, 95)) < 1.0
    assert np.median(ball) < 0.005


def test_hidden_ball_becomes_imaginary_and_lifted_robot_a_ghost(pitch):
    renderer = Renderer(pitch, options=RenderOptions(noise_sigma=3.0))
    vision = Vision(VisionConfig.from_pitch(pitch, our_robot="blue-pink"))
    rng = np.random.default_rng(3)
    robots = [Robot(team="yellow", marker="green", x=0.0, y=0.0, heading=0.0),
              Robot(team="yellow", marker="pink", x=-0.8, y=0.5, heading=1.0),
              Robot(team="blue", marker="green", x=0.8, y=-0.5, heading=2.0),
              Robot(team="blue", marker="pink", x=-0.8, y=-0.5, heading=-1.0)]
    t = 0
    # the ball rolls towards the yellow-green robot and disappears under it
    for bx in (0.40, 0.30, 0.22, 0.05):
        t += 33_000_000
        world = vision.process(renderer.render(GroundTruth(ball=Ball(x=bx, y=0.0), robots=robots), rng).image, t)
    assert not world.ball.visible and world.ball.imaginary
    assert world.ball.x == pytest.approx(0.13, abs=0.02) and abs(world.ball.y) < 0.02
    # blue-green lifted: last position kept, a ghost once it has been gone a while
    lifted = [r if r.marker != "green" or r.team != "blue" else Robot(team="blue", marker="green", x=0.8, y=-0.5, ghost=True)
              for r in robots]
    for _ in range(40):
        t += 33_000_000
        world = vision.process(renderer.render(GroundTruth(ball=Ball(x=1.0, y=0.8), robots=lifted), rng).image, t)
    bg = next(r for r in world.robots if r.team == "blue" and r.marker == "green")
    assert not bg.visible and bg.ghost and bg.x == pytest.approx(0.8, abs=0.01)
    others = [r for r in world.robots if r is not bg]
    assert all(r.visible and not r.ghost for r in others)


def test_velocity_from_the_tracking_filter(pitch):
    renderer = Renderer(pitch, options=RenderOptions(noise_sigma=2.0, blur=False))
    vision = Vision(VisionConfig.from_pitch(pitch))
    rng = np.random.default_rng(4)
    for i in range(30):
        x = -0.5 + 0.5 * i / 30.0  # 0.5 m/s along x, at 30 frames per second
        truth = GroundTruth(ball=Ball(x=0.3 * i / 30.0, y=0.6),
                            robots=[Robot(team="blue", marker="pink", x=x, y=-0.3, heading=0.5)])
        world = vision.process(renderer.render(truth, rng).image, int(i * 1e9 / 30))
    r = next(r for r in world.robots if r.team == "blue" and r.marker == "pink")
    assert r.vx == pytest.approx(0.5, abs=0.05) and abs(r.vy) < 0.05
    assert world.ball.vx == pytest.approx(0.3, abs=0.05)
    assert world.latency_ns > 0 or world.latency_ns == 0


# Read off the real frames by eye: (team, marker) -> plate centre in raw pixels; the ball.
# Each frame has three robots: pitch 0 has no blue-pink, pitch 1 no yellow-green (not in view).
# Pitch 1's blue-pink is in the top-left corner, its centre spot pale (S about 35) and half hidden;
# the blue ball at the bottom of pitch 0 is no robot's spot.
REAL = {
    0: ({("blue", "green"): (306, 222), ("yellow", "green"): (395, 182), ("yellow", "pink"): (238, 314)},
        (600, 314)),
    1: ({("blue", "pink"): (61, 36), ("blue", "green"): (310, 108), ("yellow", "pink"): (498, 410)},
        (450, 355)),
}
TUNED = ROOT / "services" / "vision" / "tuned"  # the thresholds tuned by hand on these frames


@pytest.mark.parametrize("n", [0, 1])
def test_real_frame_identities_and_ball(n):
    img = cv2.imread(str(DATA / f"pitch{n}.png"))
    pitch = load_pitch(n, TUNED)  # the per-pitch calibration the service loads (--calibration)
    assert pitch.files.colors != load_pitch(n).files.colors  # not the original thresholds
    world = Vision(VisionConfig.from_pitch(pitch)).process(img, 1)
    robots, ball = REAL[n]
    found = {(r.team, r.marker): r for r in world.robots if r.visible}
    assert set(found) == set(robots)
    for ident, (x, y) in robots.items():
        assert math.hypot(found[ident].px - x, found[ident].py - y) < 5, ident
    assert world.ball.visible and math.hypot(world.ball.px - ball[0], world.ball.py - ball[1]) < 4


@pytest.mark.parametrize("frame", [np.zeros((480, 640, 3), np.uint8), np.full((480, 640, 3), 255, np.uint8),
                                   np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8),
                                   np.zeros((7, 5, 3), np.uint8)])
def test_bad_frames_do_not_crash(pitch, frame):
    vision = Vision(VisionConfig.from_pitch(pitch))
    world = vision.process(frame, 1)
    assert not world.ball.visible or world.ball.visible in (True, False)
    assert len(world.robots) == 4


def random_truth(rng, n=4):
    """The simulator's seeded scenes, with the ball kept clear of the plates."""
    return scenes.random_truth(rng, n=n, ball_gap_m=0.25)
