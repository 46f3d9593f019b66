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
