"""Seeded random scenes: four robots and a ball placed apart on the pitch, as GroundTruth.

For tests and benchmarks that render frames or check physics over many layouts. Positions in
pitch metres, headings in radians; the same seed gives the same scene.
"""
from __future__ import annotations

import math

import numpy as np

from schemas.messages import Ball, GroundTruth, Robot

PLATES = (("yellow", "green"), ("yellow", "pink"), ("blue", "green"), ("blue", "pink"))


def random_truth(rng: np.random.Generator, n: int = 4, half: tuple[float, float] = (1.2, 0.9),
                 robot_gap_m: float = 0.32, ball_gap_m: float = 0.2) -> GroundTruth:
    """n robots (plates in PLATES order) at least robot_gap_m apart within +-half, and the ball
    at least ball_gap_m from every robot centre."""
    robots: list[Robot] = []
    while len(robots) < n:
        x, y = rng.uniform(-half[0], half[0]), rng.uniform(-half[1], half[1])
        if all(math.hypot(x - r.x, y - r.y) > robot_gap_m for r in robots):
            team, marker = PLATES[len(robots)]
            robots.append(Robot(team=team, marker=marker, x=x, y=y, heading=rng.uniform(-math.pi, math.pi)))
    while True:
        bx, by = rng.uniform(-half[0], half[0]), rng.uniform(-half[1], half[1])
        if all(math.hypot(bx - r.x, by - r.y) > ball_gap_m for r in robots):
            return GroundTruth(ball=Ball(x=bx, y=by), robots=robots)
