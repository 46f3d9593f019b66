"""The ball at the pitch's edge: a red-orange patch on a wall (the wood, under a white balance
drifting warm, as in tests/vision/test_recording.py's washed scene with seed 8, where vision
reported a ball at the image's right edge while the real one was hidden under two robots) is
never taken for the ball, and a real ball against a wall, in a corner or in a goal is found."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from schemas.messages import Ball, GroundTruth, Robot
from services.sim.render import COLOURS_BGR, Renderer
from services.vision.pipeline import Vision, VisionConfig
from venus.pitch import BALL_CENTRE_HEIGHT_M, BALL_RADIUS_M, load_pitch

FRAME_NS = 33_333_333
HIDER = Robot(team="blue", marker="pink", x=-0.9, y=0.6, heading=0.3)
OTHERS = [Robot(team="yellow", marker="green", x=-0.3, y=-0.2, heading=1.0),
          Robot(team="yellow", marker="pink", x=0.4, y=0.5, heading=2.5),
          Robot(team="blue", marker="green", x=0.2, y=-0.6, heading=-1.2)]


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.fixture(scope="module")
def renderer(pitch):
    return Renderer(pitch)


def frame(renderer, ball: Ball, seed: int) -> np.ndarray:
    return renderer.render(GroundTruth(ball=ball, robots=[HIDER, *OTHERS]), np.random.default_rng(seed)).image


def paint_ball_colour(pitch, img: np.ndarray, x: float, y: float) -> np.ndarray:
    """A disc of the ball's size and colour whose centre, at the ball's height, is at (x, y)."""
    (cx, cy), = pitch.pitch_to_pixel([[x, y]], BALL_CENTRE_HEIGHT_M)
    (ex, ey), = pitch.pitch_to_pixel([[x + BALL_RADIUS_M, y]], BALL_CENTRE_HEIGHT_M)
    out = img.copy()
    cv2.circle(out, (int(round(cx)), int(round(cy))), max(2, int(round(math.hypot(ex - cx, ey - cy)))),
               COLOURS_BGR["red"], -1)
    return out


# (x, y) of the patch: on the walls' tops and inner faces, 0.5-1.5 cm beyond the outline at the
# ball's height, where the ball's centre cannot be (it is 2.5 cm inside a wall)
def _patches(pitch):
    hl, hw = pitch.length_m / 2, pitch.width_m / 2
    return {"right wall": (hl + 0.005, -0.72), "right wall far": (hl + 0.012, -0.79),
            "bottom wall": (1.2, -hw - 0.006), "top wall": (-0.6, hw + 0.01), "left wall": (-hl - 0.01, 0.7)}


@pytest.mark.parametrize("where", ["right wall", "right wall far", "bottom wall", "top wall", "left wall"])
def test_a_ball_coloured_patch_on_a_wall_is_never_the_hidden_ball(pitch, renderer, where):
    x, y = _patches(pitch)[where]
    vision = Vision(VisionConfig.from_pitch(pitch))
    for k in range(5):  # the ball in play, seen
        w = vision.process(frame(renderer, Ball(x=0.1, y=0.1), k), (k + 1) * FRAME_NS)
    assert w.ball.visible and math.hypot(w.ball.x - 0.1, w.ball.y - 0.1) < 0.01
    hidden = Ball(x=HIDER.x, y=HIDER.y)  # then under a robot, while the patch is there
    for k in range(5, 40):
        img = paint_ball_colour(pitch, frame(renderer, hidden, k), x, y)
        w = vision.process(img, (k + 1) * FRAME_NS)
        seen = w.ball.visible and not w.ball.imaginary
        assert not (seen and math.hypot(w.ball.x - x, w.ball.y - y) < 0.1), (where, k, w.ball)


def _at_edge(pitch):
    hl, hw = pitch.length_m / 2, pitch.width_m / 2
    r = BALL_RADIUS_M
    return {"against the right wall": (hl - r, -0.72), "against the bottom wall": (1.2, -hw + r),
            "against the top wall": (-0.6, hw - r), "against the left wall": (-hl + r, 0.7),
            "in a corner": (hl - r, -hw + r), "in the right goal": (hl + 0.035, 0.0),
            "in the left goal": (-hl - 0.035, 0.1)}


@pytest.mark.parametrize("where", ["against the right wall", "against the bottom wall", "against the top wall",
                                   "against the left wall", "in a corner", "in the right goal", "in the left goal"])
def test_a_ball_at_the_edge_is_found(pitch, renderer, where):
    x, y = _at_edge(pitch)[where]
    vision = Vision(VisionConfig.from_pitch(pitch))
    for k in range(6):
        w = vision.process(frame(renderer, Ball(x=x, y=y), k), (k + 1) * FRAME_NS)
        assert w.ball.visible and not w.ball.imaginary, (where, k, w.ball)
        assert math.hypot(w.ball.x - x, w.ball.y - y) < 0.01, (where, k, w.ball)


def test_a_red_thing_lying_still_is_not_the_hidden_ball_and_a_ball_put_there_is(pitch, renderer):
    """A ball-coloured thing inside the pitch (a sticker, a patch of a wall's foot) lies still
    while the ball is seen elsewhere: once the ball is hidden and lost it is not taken for it;
    a ball put down elsewhere is found at once, and one that rolls to where the thing lay is
    tracked there."""
    thing = (0.9, -0.75)
    vision = Vision(VisionConfig.from_pitch(pitch))
    t = 0

    def step(ball: Ball, patch: bool) -> Ball:
        nonlocal t
        t += 1
        img = frame(renderer, ball, t)
        if patch:
            img = paint_ball_colour(pitch, img, *thing)
        return vision.process(img, t * FRAME_NS).ball

    for k in range(15):  # the ball in play; from the 6th frame on the thing is there too
        b = step(Ball(x=0.1 + 0.01 * k, y=0.1), k >= 5)
        assert b.visible and math.hypot(b.x - (0.1 + 0.01 * k), b.y - 0.1) < 0.01, (k, b)
    for k in range(25):  # hidden under a robot for 0.8 s: lost (and gone farther than the thing could be)
        b = step(Ball(x=HIDER.x, y=HIDER.y), True)
        assert not (b.visible and not b.imaginary and math.hypot(b.x - thing[0], b.y - thing[1]) < 0.05), (k, b)
    found = []
    there = (-0.5, -0.9)  # farther from where the ball was last seen than the thing is
    for k in range(5):  # put down there: found at once (the second frame confirms it)
        b = step(Ball(x=there[0], y=there[1]), True)
        found.append(b.visible and math.hypot(b.x - there[0], b.y - there[1]) < 0.01)
    assert found[1:] == [True] * 4, found
    for k in range(60):  # hidden again for 2 s
        b = step(Ball(x=HIDER.x, y=HIDER.y), True)
        assert not (b.visible and not b.imaginary and math.hypot(b.x - thing[0], b.y - thing[1]) < 0.05), (k, b)
    for k in range(3):
        step(Ball(x=there[0], y=there[1]), True)
    n = 40
    for k in range(n + 5):  # then it rolls to where the thing lay (gone now), and stops there
        f = min(1.0, (k + 1) / n)
        x, y = there[0] + f * (thing[0] - there[0]), there[1] + f * (thing[1] - there[1])
        v = (0.0, 0.0) if f == 1.0 else ((thing[0] - there[0]) / (n * FRAME_NS * 1e-9), 0.0)
        b = step(Ball(x=x, y=y, vx=v[0], vy=v[1]), False)
        assert b.visible and math.hypot(b.x - x, b.y - y) < 0.01, (k, b, x, y)
