"""The spin kick's geometry: where the ball sits in the grabber, and the heading a spin must
start from to send the ball at a target. Shared by the strategy's behaviours (the kick) and its
plans (a robot carrying the ball travels already turned for the kick)."""
from __future__ import annotations

import math

from venus.strategy.config import StrategyConfig
from venus.strategy.scene import Point, Scene

HOLD_X = 0.133  # where a held ball sits ahead of the robot's centre [m]
KICK_TURN_DEG = 29.0  # the robot's turn from the start of the spin to the ball's release


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def bearing(frm: Point, to: Point) -> float:
    return math.atan2(to[1] - frm[1], to[0] - frm[0])


def spin_for(scene: Scene, target: Point, cfg: StrategyConfig) -> tuple[str, float]:
    """The spin kick's direction and the heading to start it from, for a ball to `target`.

    The ball leaves `kick_release_deg` round from the heading the spin starts at, so it starts
    facing away from the target, and sweeps the ball through the arc in front of the robot.
    The quarter of the pitch's y decides the way round: in the top quarter that arc must stay
    below the robot (away from the wall), in the bottom quarter above it; in the middle two,
    the way that needs the smaller turn to get ready.
    """
    me, hw = scene.me, scene.geometry.half_width
    release = math.radians(cfg.kick_release_deg)
    options = []
    for kick, s in (("anticlockwise", 1.0), ("clockwise", -1.0)):
        h0 = 0.0
        for _ in range(2):  # the ball leaves from the mouth, KICK_TURN_DEG round: aim from there
            h_rel = h0 + s * math.radians(KICK_TURN_DEG)
            origin = (me.x + HOLD_X * math.cos(h_rel), me.y + HOLD_X * math.sin(h_rel))
            h0 = wrap(bearing(origin, target) - s * release)
        options.append((kick, h0))
    if me.y > hw / 2:
        return min(options, key=lambda o: math.sin(o[1]))
    if me.y < -hw / 2:
        return max(options, key=lambda o: math.sin(o[1]))
    return min(options, key=lambda o: abs(wrap(o[1] - me.heading)))
