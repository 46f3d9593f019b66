"""Plates with spots hidden (a hand, a cable, glare): each robot is still found and posed by the
two-spot or the three-spot method, its identity by the filters and elimination."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from schemas.messages import Ball, GroundTruth, Robot
from services.sim.render import PLATE_BGR, RenderOptions, Renderer
from services.vision.pipeline import Vision, VisionConfig
from venus.pitch import load_pitch

ROBOTS = [Robot(team="yellow", marker="green", x=-0.7, y=0.45, heading=0.4),
          Robot(team="yellow", marker="pink", x=0.6, y=0.5, heading=2.5),
          Robot(team="blue", marker="green", x=-0.5, y=-0.5, heading=-1.2),
          Robot(team="blue", marker="pink", x=0.7, y=-0.4, heading=-2.8)]


@pytest.fixture(scope="module")
def pitch():
    return load_pitch(0)


@pytest.fixture(scope="module")
def renderer(pitch):
    return Renderer(pitch, options=RenderOptions(noise_sigma=4.0))


def hide(img: np.ndarray, frame_spots, robot: Robot, roles: list[str], which: int = 0) -> np.ndarray:
    """Paint the plate's colour over the spots of `robot` with those roles (for "marker", the
    `which`-th and following ones as many times as listed)."""
    out = img.copy()
    rid = robot.robot_id
    markers = [s for s in frame_spots if s.robot_id == rid and s.role == "marker"]
    k = which
    for role in roles:
        if role == "marker":
            s = markers[k % len(markers)]
            k += 1
        else:
            s = next(s for s in frame_spots if s.robot_id == rid and s.role == role)
        cv2.circle(out, (int(round(s.px)), int(round(s.py))), 7, PLATE_BGR, -1)
    return out


CASES = {
    "centre": ["team"],  # three-spot method; the team by elimination (filter 3)
    "lone": ["lone"],  # centre and three marker corners: three-spot method
    "one marker": ["marker"],
    "two markers": ["marker", "marker"],  # centre, lone and one marker: two-spot method
    "centre and lone": ["team", "lone"],  # three markers only
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("victim", range(4))
def test_robot_with_hidden_spots_is_still_found(pitch, renderer, case, victim):
    robots = ROBOTS
    truth = GroundTruth(ball=Ball(x=0.0, y=0.0), robots=robots)
    rng = np.random.default_rng(victim)
    frame = renderer.render(truth, rng)
    img = hide(frame.image, frame.spots, robots[victim], CASES[case], which=victim)
    world = Vision(VisionConfig.from_pitch(pitch)).process(img, 1)
    found = {(r.team, r.marker): r for r in world.robots}
    for g in robots:
        r = found[(g.team, g.marker)]
        assert r.visible, (case, g.team, g.marker)
        assert math.hypot(r.x - g.x, r.y - g.y) < 0.01, (case, g.team, g.marker)
        dh = math.atan2(math.sin(r.heading - g.heading), math.cos(r.heading - g.heading))
        assert abs(math.degrees(dh)) < 3.0, (case, g.team, g.marker)
    assert world.ball.visible
