"""Table 2 of the specification: the states, tried in priority order, each with its trigger.

A plain table: row k is Table 2's row k, its trigger a predicate over the `Facts` of one
world update (scene.py), with the table's own words beside it. `pick` returns the first row
whose trigger holds. Two readings of the table, stated here so they can be checked:
- row 6 FREE_BALL_YOURS: "hasBallInRange is false for every robot" *and the ball is Venus's
  to fetch* (of the pair, the one that gets there first, scene.yours). Without that, rows 8-11,
  where Venus finds the best place to receive while its team mate fetches a free ball, could
  never fire.
- rows 8-11 cover every case left: "goal-side" enemies are those outside the channel between
  the team mates (predicates.goalside_robots); exactly one of the four matches.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from venus.strategy.scene import Facts


@dataclass(frozen=True)
class Row:
    priority: int
    state: str
    trigger: Callable[[Facts], bool]
    table_2: str  # the trigger as Table 2 words it


TABLE: tuple[Row, ...] = (
    Row(1, "ATTACK_GOAL", lambda f: f.venus_has_ball and f.goal_safe,
        "Venus has ball and goal isSafeKick is true for Venus"),
    Row(2, "ATTACK_PASS", lambda f: f.venus_has_ball and not f.goal_safe and f.pass_safe,
        "Venus has ball and goal isSafeKick is false and pass isSafeKick is true for Venus"),
    Row(3, "ENEMY1_BALL_TAKE_GOAL", lambda f: f.enemy_has_ball[0] and f.venus_closer[0],
        "Enemy 1 has ball and Venus isCloserToGoal"),
    Row(4, "ENEMY2_BALL_TAKE_GOAL", lambda f: f.enemy_has_ball[1] and f.venus_closer[1],
        "Enemy 2 has ball and Venus isCloserToGoal"),
    Row(5, "ENEMY_BALL_TAKE_PASS", lambda f: any(h and not c for h, c in zip(f.enemy_has_ball, f.venus_closer)),
        "Enemy has ball and team mate isCloserToGoal"),
    Row(6, "FREE_BALL_YOURS", lambda f: f.ball_free and f.ball_is_yours,
        "hasBallInRange is false for every robot (and the ball is Venus's to fetch)"),
    Row(7, "RECEIVE_PASS", lambda f: f.mate_has_ball and f.mate_pass_safe,
        "Friend hasBallInRange and pass isSafeKick for team mate"),
    Row(8, "FREE_BALL_NONE_GOALSIDE", lambda f: not any(f.goalside),
        "No enemy is in goalsideRobots"),
    Row(9, "FREE_BALL_1_GOALSIDE", lambda f: f.goalside == (True, False),
        "Enemy 1 is in goalsideRobots"),
    Row(10, "FREE_BALL_2_GOALSIDE", lambda f: f.goalside == (False, True),
        "Enemy 2 is in goalsideRobots"),
    Row(11, "FREE_BALL_BOTH_GOALSIDE", lambda f: all(f.goalside),
        "Both enemies are in goalsideRobots"),
)

STATES = tuple(r.state for r in TABLE)


def pick(facts: Facts) -> Row:
    """The first row of Table 2 whose trigger holds (rows 8-11 leave no case out)."""
    for row in TABLE:
        if row.trigger(facts):
            return row
    raise AssertionError("Table 2's rows 8-11 cover every case")  # pragma: no cover
