"""The four predicates of the specification's section 3.4.1, on plain pitch coordinates [m].

Points are (x, y) tuples in the pitch frame. "Venus" is the robot an instance drives, "team
mate" its partner, and the enemies the other team's two robots.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

Point = tuple[float, float]

BALL_RANGE_M = 0.15  # hasBallInRange: the ball within 15 cm of a robot's centre


def is_safe_kick(source: Point, target: Point, defenders: Iterable[Point], angle: float,
                 clearance: float = 0.0) -> bool:
    """isSafeKick: the intended trajectory source -> target, and for each defending robot the
    vector source -> defender; the angle between the two comes from their dot product. The kick
    is safe when that angle is at least `angle` [rad] for every defender that can meet the ball
    (in front of the source and not beyond the target), i.e. none stands within `angle` of the
    path. (The section says "less than a certain angle"; taken literally a kick would be safe
    only straight at a defender, so the comparison is the one that makes the method useful.)
    A target at the source is never a safe kick.

    `clearance` [m] (0: the section's test alone) also rules out a defender whose centre is
    nearer than that to the path: a fixed angle lets a ball through a robot close by (12
    degrees is only 6 cm at 30 cm), so the strategy passes a robot's radius plus the ball's.
    """
    tx, ty = target[0] - source[0], target[1] - source[1]
    reach = math.hypot(tx, ty)
    if reach < 1e-9:
        return False
    cos_limit = math.cos(angle)
    for dx, dy in ((d[0] - source[0], d[1] - source[1]) for d in defenders):
        dist = math.hypot(dx, dy)
        if dist < 1e-9:
            return False  # a defender on the ball
        along = (dx * tx + dy * ty) / reach
        if along <= 0.0 or along > reach:
            continue  # behind the kicker, or past the target: it cannot meet the ball
        if along / dist > cos_limit:  # cos(angle to the path) > cos(limit): inside the cone
            return False
        if clearance > 0.0 and abs(dx * ty - dy * tx) / reach < clearance:  # in the ball's way
            return False
    return True


def distance_to_line(robot: Point, goal: Point, attacker: Point) -> float:
    """isCloserToGoal's distance: from `robot` to the line goal centre -> attacker,
    perpendicular when the robot is alongside the segment, else the distance to the attacker."""
    lx, ly = attacker[0] - goal[0], attacker[1] - goal[1]
    rx, ry = robot[0] - goal[0], robot[1] - goal[1]
    den = lx * lx + ly * ly
    t = (rx * lx + ry * ly) / den if den > 0 else -1.0
    if 0.0 <= t <= 1.0:
        return abs(rx * ly - ry * lx) / math.sqrt(den)
    return math.hypot(robot[0] - attacker[0], robot[1] - attacker[1])


def is_closer_to_goal(venus: Point, mate: Point | None, goal: Point, attacker: Point) -> bool:
    """isCloserToGoal: True if Venus is better placed than its team mate to defend `goal` (the
    centre of the goal it defends) against `attacker`, the enemy in possession. With no team
    mate on the pitch Venus is the one."""
    if mate is None:
        return True
    return distance_to_line(venus, goal, attacker) <= distance_to_line(mate, goal, attacker)


def has_ball_in_range(robot: Point, ball: Point, range_m: float = BALL_RANGE_M) -> bool:
    """hasBallInRange: the ball's centre within `range_m` (15 cm) of the robot's centre."""
    return math.hypot(ball[0] - robot[0], ball[1] - robot[1]) <= range_m


def venus_has_ball(robot: Point, ball: Point, sensor: bool | None, range_m: float = BALL_RANGE_M) -> bool:
    """hasBallInRange for the robot an instance drives: its light sensor's reading overrides
    the distance when there is a fresh one (`sensor` None: no fresh reading)."""
    return sensor if sensor is not None else has_ball_in_range(robot, ball, range_m)


def in_channel(venus: Point, mate: Point, robot: Point) -> bool:
    """Whether `robot` lies in the channel between Venus and its team mate: between the two
    lines perpendicular to mate -> Venus through each of them."""
    cx, cy = venus[0] - mate[0], venus[1] - mate[1]
    den = cx * cx + cy * cy
    if den < 1e-12:
        return False
    t = ((robot[0] - mate[0]) * cx + (robot[1] - mate[1]) * cy) / den
    return 0.0 <= t <= 1.0


def goalside_robots(venus: Point, mate: Point | None, enemies: Sequence[Point | None]) -> tuple[bool, ...]:
    """goalsideRobots: for each enemy (None: off the pitch), whether it is goal-side, i.e. not
    in the channel between Venus and its team mate (an enemy in the channel can cut the pass;
    one outside it cannot, and guards the goal instead). With no team mate there is no channel
    and every enemy on the pitch is goal-side; an enemy off the pitch is not."""
    return tuple(e is not None and (mate is None or not in_channel(venus, mate, e)) for e in enemies)
