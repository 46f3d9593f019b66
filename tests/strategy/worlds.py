"""Hand-built worlds for the strategy's tests: four robots and the ball where a test puts them."""
from __future__ import annotations

import math

from schemas.messages import Ball, Referee, Robot, RobotStatus, WorldState
from venus.strategy import scene as S
from venus.strategy.config import StrategyConfig
from services.strategy.core import Inputs
from venus.strategy.geometry import Geometry

STAMP = 1_700_000_000 * 10**9
FAR = {"yellow-pink": (-1.0, 0.8, 0.0), "blue-green": (1.1, -0.85, math.pi), "blue-pink": (1.1, 0.85, math.pi)}
GEOMETRY = Geometry()


def world(ball=(0.0, 0.0), ball_v=(0.0, 0.0), stamp_ns: int = STAMP, valid: bool = True, hidden=(), ghosts=(),
          **poses) -> WorldState:
    """A world with each robot at poses[id] = (x, y, heading) (ids with _ for -), else out of
    the way; `hidden` robots not found in this frame, `ghosts` lifted off the pitch."""
    robots = []
    for rid in ("yellow-green", "yellow-pink", "blue-green", "blue-pink"):
        x, y, h = poses.get(rid.replace("-", "_"), FAR.get(rid, (-0.5, 0.0, 0.0)))
        team, marker = rid.split("-")
        robots.append(Robot(team=team, marker=marker, x=x, y=y, heading=h, visible=rid not in hidden,
                            ghost=rid in ghosts))
    return WorldState(stamp_ns=stamp_ns, valid=valid, ball=Ball(x=ball[0], y=ball[1], vx=ball_v[0], vy=ball_v[1],
                                                                 visible=True), robots=robots)


def in_mouth(x: float, y: float, heading: float = 0.0) -> tuple[float, float]:
    """Where a held ball sits in front of a robot at (x, y, heading)."""
    return (x + 0.133 * math.cos(heading), y + 0.133 * math.sin(heading))


def sensor(ball: bool, stamp_ns: int = STAMP) -> RobotStatus:
    return RobotStatus(stamp_ns=stamp_ns, robot="yellow-green", link_up=True, ball_sensor=ball,
                       ball_sensor_stamp_ns=stamp_ns)


def facts_of(w: WorldState, cfg: StrategyConfig | None = None, sensor_reading: bool | None = None, side: float = -1.0,
             mate_fetching: bool = False, hold_s: float = 0.0):
    cfg = cfg or StrategyConfig()
    scene = S.build(w, cfg, GEOMETRY, side, sensor_reading)
    return scene, S.facts(scene, cfg, mate_fetching, hold_s)


def inputs(w: WorldState | None, now_ns: int | None = None, phase: str = "play", status: RobotStatus | None = None,
           **kw) -> Inputs:
    now = (w.stamp_ns if w is not None else STAMP) + 10_000_000 if now_ns is None else now_ns
    return Inputs(now_ns=now, world=w, referee=Referee(stamp_ns=now, phase=phase), robot_status=status, **kw)
