"""The ball in the dim corner of the recording-like camera (services/sim/camera_profile.py):
rolling along the bottom wall into the bottom-right corner and up the right wall, its red
falls to V 45-80 while the calibrated red box needs 75-90, and the wall beside it is brighter
than it (so the looser "brighter than its surroundings" boxes do not take it either). Vision
lost it there (bench/vision.py's washed scene: 80 % found); the search around the ball
track's prediction with the ball's own recent colour finds it, and takes nothing else: no
ball where there is none, none on the walls."""
from __future__ import annotations

import math

import pytest

from schemas.messages import Ball, GroundTruth, Robot
from services.sim.camera_profile import ProfiledCamera
from services.vision.evaluate import BALL_M, FALSE_BALL_M, replay
from venus.pitch import BALL_RADIUS_M, load_pitch

FPS = 30.0
T0_S = 8.0  # (the camera's slow drifts at this time turn the red orange and dim: the hardest case)
ROBOTS = [Robot(team="yellow", marker="green", x=-0.8, y=0.5, heading=0.3),
          Robot(team="yellow", marker="pink", x=-0.3, y=-0.4, heading=1.7),
          Robot(team="blue", marker="green", x=0.2, y=0.6, heading=-2.0),
          Robot(team="blue", marker="pink", x=-1.0, y=-0.6, heading=2.8)]


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


def _path(pitch) -> list[tuple[float, float]]:
    """The ball's centre, a frame apart: from the middle down to the bottom wall, along it into
    the bottom-right corner at 0.45 m/s, up the right wall, then back out into the light."""
    hl, hw = pitch.length_m / 2, pitch.width_m / 2
    xe, ye = hl - BALL_RADIUS_M, -hw + BALL_RADIUS_M
    legs = [((0.3, 0.0), (0.6, ye)), ((0.6, ye), (xe, ye)), ((xe, ye), (xe, -0.3)), ((xe, -0.3), (0.6, 0.0))]
    step = 0.45 / FPS
    pts = [(0.3, 0.0)] * 10  # at rest first, in the light: seen by the frame's own pass
    for (x0, y0), (x1, y1) in legs:
        n = max(1, int(math.hypot(x1 - x0, y1 - y0) / step))
        pts += [(x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n) for k in range(1, n + 1)]
    return pts


@pytest.fixture(scope="module")
def rolled(pitch):
    camera = ProfiledCamera(pitch, "recording", seed=8)
    assert camera.dim_centre_m[0] > 0 > camera.dim_centre_m[1]  # (this seed's dim corner: bottom right)
    truths = [GroundTruth(sim_time_s=T0_S + k / FPS, ball=Ball(x=x, y=y, visible=True), robots=ROBOTS)
              for k, (x, y) in enumerate(_path(pitch))]
    shots = [camera.shoot(t, t.sim_time_s) for t in truths]
    worlds, _ = replay([s.jpeg for s in shots], [s.stamp_s for s in shots], pitch)
    return camera, truths, worlds


def _dim(camera, x: float, y: float) -> bool:
    return math.hypot(x - camera.dim_centre_m[0], y - camera.dim_centre_m[1]) < 0.45


def test_the_ball_rolling_through_the_dim_corner_is_found(rolled):
    camera, truths, worlds = rolled
    found = [w.ball.visible and not w.ball.imaginary and math.hypot(w.ball.x - t.ball.x, w.ball.y - t.ball.y) < BALL_M
             for t, w in zip(truths, worlds)]
    dim = [k for k, t in enumerate(truths) if _dim(camera, t.ball.x, t.ball.y)]
    assert len(dim) > 30
    got = sum(found[k] for k in dim)
    # (before the search: 33 of 78 of these frames, 170 of 229 in all)
    assert got >= 0.95 * len(dim), (got, len(dim), [k for k in dim if not found[k]])
    assert sum(found) >= 0.97 * len(found), (sum(found), len(found))


def test_nothing_else_is_taken_for_it(rolled):
    camera, truths, worlds = rolled
    false = [k for k, (t, w) in enumerate(zip(truths, worlds)) if w.ball.visible and not w.ball.imaginary
             and math.hypot(w.ball.x - t.ball.x, w.ball.y - t.ball.y) > FALSE_BALL_M]
    assert not false, false
