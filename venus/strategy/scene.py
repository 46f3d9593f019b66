"""One decision's view of the world, from the side of the robot an instance drives, and the
facts the state table reads (the predicates of 3.4.1 evaluated once per world update)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from schemas.messages import WorldState
from venus.strategy import predicates as pr
from venus.strategy.config import StrategyConfig
from venus.strategy.geometry import Geometry

Point = tuple[float, float]
KICK_CLEARANCE_M = 0.14  # isSafeKick: a robot's radius and the ball's from the path


@dataclass(frozen=True)
class Body:
    """A robot on the pitch, pitch frame [m, rad, m/s, rad/s]."""

    robot: str
    x: float
    y: float
    heading: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0

    @property
    def xy(self) -> Point:
        return (self.x, self.y)

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)


@dataclass(frozen=True)
class BallView:
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    visible: bool = True

    @property
    def xy(self) -> Point:
        return (self.x, self.y)

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)


@dataclass(frozen=True)
class Scene:
    me: Body
    mate: Body | None
    enemies: tuple[Body | None, Body | None]  # enemy 1, enemy 2 of Table 2 (None: not on the pitch)
    ball: BallView
    geometry: Geometry
    side: float  # the end we defend: -1 left, +1 right
    sensor: bool | None  # our light sensor's fresh reading (None: no fresh reading)

    @property
    def own_goal(self) -> Point:
        return self.geometry.goal(self.side)

    @property
    def their_goal(self) -> Point:
        return self.geometry.goal(-self.side)

    @property
    def others(self) -> list[Body]:
        """Every other robot on the pitch."""
        return [b for b in (self.mate, *self.enemies) if b is not None]

    @property
    def enemy_points(self) -> list[Point]:
        return [e.xy for e in self.enemies if e is not None]


def bodies(world: WorldState) -> dict[str, Body]:
    """The robots on the pitch by id (ghosts, lifted off the pitch, are left out)."""
    return {r.robot_id: Body(r.robot_id, r.x, r.y, r.heading, r.vx, r.vy, r.omega)
            for r in world.robots if not r.ghost}


def visible(world: WorldState, robot: str) -> bool:
    return any(r.robot_id == robot and r.visible and not r.ghost for r in world.robots)


def build(world: WorldState, cfg: StrategyConfig, geometry: Geometry, side: float,
          sensor: bool | None) -> Scene | None:
    """The scene for cfg.robot, or None if that robot is not on the pitch."""
    found = bodies(world)
    me = found.get(cfg.robot)
    if me is None:
        return None
    mate = found.get(cfg.mate) if cfg.mate else None
    e1, e2 = (found.get(e) for e in cfg.enemies)
    b = world.ball
    return Scene(me, mate, (e1, e2), BallView(b.x, b.y, b.vx, b.vy, b.visible or b.imaginary), geometry, side, sensor)


@dataclass(frozen=True)
class Facts:
    """The predicates of 3.4.1 on one scene: what the state table's triggers read."""

    venus_has_ball: bool
    mate_has_ball: bool
    enemy_has_ball: tuple[bool, bool]
    goal_safe: bool
    goal_aim: Point  # where in their goal a shot should go (the safest aim point)
    pass_safe: bool  # Venus -> team mate
    mate_pass_safe: bool  # team mate -> Venus
    venus_closer: tuple[bool, bool]  # isCloserToGoal against enemy 1, enemy 2
    ball_free: bool  # hasBallInRange false for every robot
    ball_is_yours: bool  # of the pair, Venus fetches it
    goalside: tuple[bool, bool]


def aim_points(geometry: Geometry, side: float, margin: float = 0.06, n: int = 5) -> list[Point]:
    """Aim points across the goal on `side`, `margin` inside each post, middle first."""
    half = max(0.0, geometry.goal_half - margin)
    x = side * geometry.half_length
    offsets = sorted((half * (2 * k / (n - 1) - 1) for k in range(n)), key=abs)
    return [(x, o) for o in offsets]


def possession(scene: Scene, cfg: StrategyConfig) -> tuple[bool, bool, tuple[bool, bool]]:
    """hasBallInRange for Venus, its team mate and each enemy. Several robots can have the
    ball within 15 cm at once (a scrum); the ball is then the nearest one's, and always
    Venus's when its light sensor says so."""
    me, ball, rng = scene.me, scene.ball, cfg.ball_range_m
    if pr.venus_has_ball(me.xy, ball.xy, scene.sensor, rng):
        return True, False, (False, False)
    near = [(math.hypot(b.x - ball.x, b.y - ball.y), k) for k, b in enumerate((scene.mate, *scene.enemies))
            if b is not None and pr.has_ball_in_range(b.xy, ball.xy, rng)]
    if scene.sensor is None and pr.has_ball_in_range(me.xy, ball.xy, rng):
        near.append((math.hypot(me.x - ball.x, me.y - ball.y), -1))
    holder = min(near)[1] if near else None
    return holder == -1, holder == 0, (holder == 1, holder == 2)


def facts(scene: Scene, cfg: StrategyConfig, mate_fetching: bool = False, hold_s: float = 0.0) -> Facts:
    me, mate = scene.me, scene.mate
    venus_has, mate_has, enemy_has = possession(scene, cfg)
    defenders = scene.enemy_points
    # held this long with no shot: take a riskier one, from further
    by_own_goal = abs(me.x - scene.own_goal[0]) < 0.7 and abs(me.y) < 0.6
    # by our goal only once pinned there for long: a clearance upfield beats losing the ball there
    pressed = hold_s > (3 * cfg.hold_shoot_s if by_own_goal else cfg.hold_shoot_s)
    angle = math.radians(cfg.safe_kick_deg) * (0.5 if pressed else 1.0)
    goal_safe, aim = False, scene.their_goal
    in_front = abs(me.y) <= scene.geometry.goal_half + 0.3  # a shot at a fair angle
    in_range = math.hypot(me.x - scene.their_goal[0], me.y) <= cfg.kick_range_m
    if venus_has and ((in_range and in_front) or pressed):
        for point in aim_points(scene.geometry, -scene.side):
            if pr.is_safe_kick(me.xy, point, defenders, angle, KICK_CLEARANCE_M):
                goal_safe, aim = True, point
                break
        if hold_s > 2 * cfg.hold_shoot_s:  # pinned: any kick beats none
            goal_safe = True
    pass_angle = math.radians(cfg.safe_pass_deg)
    pass_safe = venus_has and mate is not None and pr.is_safe_kick(me.xy, mate.xy, defenders, pass_angle, KICK_CLEARANCE_M) \
        and _forward_pass(scene, me, mate)
    mate_pass_safe = mate_has and pr.is_safe_kick(mate.xy, me.xy, defenders, pass_angle, KICK_CLEARANCE_M)
    closer = tuple(e is not None and pr.is_closer_to_goal(me.xy, mate.xy if mate else None, scene.own_goal, e.xy)
                   for e in scene.enemies)
    ball_free = not (venus_has or mate_has or any(enemy_has))
    return Facts(venus_has, mate_has, enemy_has, goal_safe, aim, pass_safe, mate_pass_safe, closer, ball_free,
                 ball_free and yours(scene, mate_fetching), pr.goalside_robots(me.xy, mate.xy if mate else None,
                                                                                 [e.xy if e else None for e in scene.enemies]))


def _forward_pass(scene: Scene, me: Body, mate: Body) -> bool:
    """A pass worth making: the team mate is well ahead (nearer their goal), within a kick's
    reach, and no enemy stands by it to take the ball first."""
    gx = scene.their_goal[0]
    dist = math.hypot(mate.x - me.x, mate.y - me.y)
    free = all(math.hypot(e[0] - mate.x, e[1] - mate.y) > 0.45 for e in scene.enemy_points)
    near_goal = math.hypot(mate.x - gx, mate.y) < 1.2
    return abs(mate.x - gx) + 0.4 < abs(me.x - gx) and 0.6 < dist < 1.6 and free and near_goal


def reach_time(body: Body, point: Point, speed: float = 0.6) -> float:
    """A rough time [s] for a robot to get to a point: distance at `speed`, plus turning."""
    dx, dy = point[0] - body.x, point[1] - body.y
    turn = abs(math.atan2(math.sin(math.atan2(dy, dx) - body.heading), math.cos(math.atan2(dy, dx) - body.heading)))
    return math.hypot(dx, dy) / speed + 0.15 * turn


def yours(scene: Scene, mate_fetching: bool, margin_s: float = 0.4) -> bool:
    """Whether Venus rather than its team mate fetches a free ball: the one that gets there
    first; when it is close, the one already fetching keeps it (the team mate says so in its
    status), else the lower robot id."""
    mate = scene.mate
    if mate is None:
        return True
    mine, theirs = reach_time(scene.me, scene.ball.xy), reach_time(mate, scene.ball.xy)
    if abs(mine - theirs) > margin_s:
        return mine < theirs
    if mate_fetching:
        return False
    return scene.me.robot < mate.robot
